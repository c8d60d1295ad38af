#include "vtkMRMLBSplineTransformNode.h"

#include "vtkLapNavBSplineTransform.h"

#include <vtkGeneralTransform.h>
#include <vtkLinearTransform.h>
#include <vtkMatrix4x4.h>
#include <vtkObjectFactory.h>
#include <vtkTransform.h>

#include <cmath>
#include <sstream>
#include <stdexcept>

vtkStandardNewMacro(vtkMRMLBSplineTransformNode);

vtkMRMLBSplineTransformNode::vtkMRMLBSplineTransformNode() = default;

vtkMRMLNode* vtkMRMLBSplineTransformNode::CreateNodeInstance()
{
  return vtkMRMLBSplineTransformNode::New();
}

vtkAbstractTransform* vtkMRMLBSplineTransformNode::GetTransformToParent()
{
  return this->GridIsTransformFromParent ? this->Grid->GetInverse() : this->Grid.GetPointer();
}

vtkAbstractTransform* vtkMRMLBSplineTransformNode::GetTransformFromParent()
{
  return this->GridIsTransformFromParent ? this->Grid.GetPointer() : this->Grid->GetInverse();
}

void vtkMRMLBSplineTransformNode::SetGrid(
  const double origin[3], const double spacing[3], const double direction[3][3], const int size[3])
{
  const double sizes[3] = { static_cast<double>(size[0]), static_cast<double>(size[1]), static_cast<double>(size[2]) };
  std::string why = vtkLapNavBSplineTransform::CheckGrid(origin, spacing, direction, sizes);
  if (!why.empty())
  {
    throw std::invalid_argument("B-spline grid: " + why);
  }
  this->Grid->SetGrid(origin, spacing, direction, size);
  this->TransformChanged();
}

void vtkMRMLBSplineTransformNode::GetGridOrigin(double origin[3]) const
{
  this->Grid->GetGridOrigin(origin);
}

void vtkMRMLBSplineTransformNode::GetGridSpacing(double spacing[3]) const
{
  this->Grid->GetGridSpacing(spacing);
}

void vtkMRMLBSplineTransformNode::GetGridDirection(double direction[3][3]) const
{
  this->Grid->GetGridDirection(direction);
}

void vtkMRMLBSplineTransformNode::GetGridSize(int size[3]) const
{
  this->Grid->GetGridSize(size);
}

long long vtkMRMLBSplineTransformNode::GetNumberOfControlPoints() const
{
  return this->Grid->GetNumberOfControlPoints();
}

const std::vector<double>& vtkMRMLBSplineTransformNode::GetCoefficients() const
{
  return this->Grid->GetCoefficients();
}

void vtkMRMLBSplineTransformNode::SetCoefficients(const std::vector<double>& coefficients)
{
  if (coefficients.size() != this->Grid->GetCoefficients().size())
  {
    throw std::invalid_argument("B-spline coefficients: expected " + std::to_string(this->Grid->GetCoefficients().size()) +
      " values (3 per control point), got " + std::to_string(coefficients.size()));
  }
  for (double v : coefficients)
  {
    if (!std::isfinite(v))
    {
      throw std::invalid_argument("B-spline coefficients: a displacement is not finite");
    }
  }
  this->Grid->SetCoefficients(coefficients);
  this->TransformChanged();
}

void vtkMRMLBSplineTransformNode::SetDisplacementAt(int i, int j, int k, double dx, double dy, double dz)
{
  int size[3];
  this->Grid->GetGridSize(size);
  if (i < 0 || j < 0 || k < 0 || i >= size[0] || j >= size[1] || k >= size[2])
  {
    throw std::invalid_argument("B-spline control point (" + std::to_string(i) + ", " + std::to_string(j) + ", " +
      std::to_string(k) + ") is outside the grid");
  }
  if (!std::isfinite(dx) || !std::isfinite(dy) || !std::isfinite(dz))
  {
    throw std::invalid_argument("B-spline displacement is not finite");
  }
  this->Grid->SetDisplacementAt(i, j, k, dx, dy, dz);
  this->TransformChanged();
}

bool vtkMRMLBSplineTransformNode::GetDisplacementAt(int i, int j, int k, double d[3]) const
{
  return this->Grid->GetDisplacementAt(i, j, k, d);
}

void vtkMRMLBSplineTransformNode::SetGridIsTransformFromParent(bool fromParent)
{
  if (this->GridIsTransformFromParent == fromParent)
  {
    return;
  }
  this->GridIsTransformFromParent = fromParent;
  this->TransformChanged();
}

void vtkMRMLBSplineTransformNode::SetGridTransform(vtkLapNavBSplineTransform* grid, bool isTransformFromParent)
{
  if (!grid)
  {
    return;
  }
  int wasModifying = this->StartModify();
  if (grid != this->Grid.GetPointer())
  {
    this->Grid->DeepCopy(grid);
  }
  if (this->Grid->GetInverseFlag())
  {
    this->Grid->Inverse();
  }
  this->GridIsTransformFromParent = isTransformFromParent;
  this->TransformChanged();
  this->EndModify(wasModifying);
}

namespace
{
// A concatenation of linear pieces is linear, whatever its nesting.
bool IsLinearChain(vtkAbstractTransform* transform)
{
  if (vtkLinearTransform::SafeDownCast(transform))
  {
    return true;
  }
  auto* general = vtkGeneralTransform::SafeDownCast(transform);
  if (!general)
  {
    return false;
  }
  general->Update();
  for (int i = 0; i < general->GetNumberOfConcatenatedTransforms(); ++i)
  {
    if (!IsLinearChain(general->GetConcatenatedTransform(i)))
    {
      return false;
    }
  }
  return true;
}
} // namespace

bool vtkMRMLBSplineTransformNode::IsIdentityLinear(vtkAbstractTransform* transform, std::string& why)
{
  if (!transform)
  {
    return true;
  }
  if (!IsLinearChain(transform))
  {
    why = "the transform above is non-linear";
    return false;
  }
  // The transform is affine, so the origin and the unit points give its matrix.
  const double o[3] = { 0, 0, 0 };
  double to[3];
  transform->TransformPoint(o, to);
  for (int r = 0; r < 3; ++r)
  {
    if (std::fabs(to[r]) > 1e-12)
    {
      why = "the linear transform above is not the identity";
      return false;
    }
  }
  for (int c = 0; c < 3; ++c)
  {
    double e[3] = { 0, 0, 0 };
    e[c] = 1;
    double te[3];
    transform->TransformPoint(e, te);
    for (int r = 0; r < 3; ++r)
    {
      if (std::fabs(te[r] - to[r] - e[r]) > 1e-12)
      {
        why = "the linear transform above is not the identity";
        return false;
      }
    }
  }
  return true;
}

bool vtkMRMLBSplineTransformNode::ApplyTransform(vtkAbstractTransform* transform)
{
  std::string why;
  if (IsIdentityLinear(transform, why))
  {
    return true;
  }
  vtkErrorMacro("ApplyTransform: cannot harden into B-spline transform '"
    << (this->Name ? this->Name : "") << "': " << why
    << "; a displacement grid has no linear part (no bulk transform), so only the identity can be folded in exactly");
  return false;
}

bool vtkMRMLBSplineTransformNode::HasDataToStore() const
{
  return this->Grid->HasGrid();
}

void vtkMRMLBSplineTransformNode::ReadXMLAttributes(const char** atts)
{
  // Grid and sense come from the storage file (the ITK class name says the
  // sense), as in Slicer; the element carries only the common attributes.
  int wasModifying = this->StartModify();
  this->Superclass::ReadXMLAttributes(atts);
  this->EndModify(wasModifying);
}

void vtkMRMLBSplineTransformNode::WriteXML(ostream& of, int indent)
{
  this->Superclass::WriteXML(of, indent);
}

void vtkMRMLBSplineTransformNode::Copy(vtkMRMLNode* node)
{
  int wasModifying = this->StartModify();
  this->Superclass::Copy(node);
  if (auto* other = vtkMRMLBSplineTransformNode::SafeDownCast(node))
  {
    this->SetGridTransform(other->Grid, other->GridIsTransformFromParent);
  }
  this->EndModify(wasModifying);
}

std::string vtkMRMLBSplineTransformNode::GetContentSummary()
{
  if (!this->Grid->HasGrid())
  {
    return "no grid";
  }
  int size[3];
  this->Grid->GetGridSize(size);
  std::ostringstream s;
  s << size[0] << "x" << size[1] << "x" << size[2] << " control points, grid is transform "
    << (this->GridIsTransformFromParent ? "from" : "to") << " parent";
  return s.str();
}

void vtkMRMLBSplineTransformNode::PrintSelf(ostream& os, vtkIndent indent)
{
  this->Superclass::PrintSelf(os, indent);
  os << indent << "GridIsTransformFromParent: " << this->GridIsTransformFromParent << "\n";
  os << indent << "Grid:\n";
  this->Grid->PrintSelf(os, indent.GetNextIndent());
}
