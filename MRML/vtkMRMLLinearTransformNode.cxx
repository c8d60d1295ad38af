#include "vtkMRMLLinearTransformNode.h"

#include "vtkMRMLXMLHelpers.h"

#include <iomanip>
#include <sstream>
#include <vtkLinearTransform.h>
#include <vtkMatrix4x4.h>
#include <vtkObjectFactory.h>
#include <vtkTransform.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <stdexcept>

vtkStandardNewMacro(vtkMRMLLinearTransformNode);

vtkMRMLLinearTransformNode::vtkMRMLLinearTransformNode()
{
  this->Transform->SetMatrix(this->Matrix);
}

vtkMRMLNode* vtkMRMLLinearTransformNode::CreateNodeInstance()
{
  return vtkMRMLLinearTransformNode::New();
}

vtkAbstractTransform* vtkMRMLLinearTransformNode::GetTransformToParent()
{
  return this->Transform;
}

void vtkMRMLLinearTransformNode::SetMatrixTransformToParent(vtkMatrix4x4* matrix)
{
  if (!matrix)
  {
    return;
  }
  bool same = true;
  for (int i = 0; i < 4 && same; ++i)
  {
    for (int j = 0; j < 4; ++j)
    {
      if (this->Matrix->GetElement(i, j) != matrix->GetElement(i, j))
      {
        same = false;
        break;
      }
    }
  }
  if (same)
  {
    return;
  }
  this->Matrix->DeepCopy(matrix);
  this->Transform->SetMatrix(this->Matrix);
  this->TransformChanged();
}

void vtkMRMLLinearTransformNode::GetMatrixTransformToParent(vtkMatrix4x4* matrix) const
{
  matrix->DeepCopy(this->Matrix);
}

void vtkMRMLLinearTransformNode::SetMatrixTransformFromParent(vtkMatrix4x4* matrix)
{
  vtkNew<vtkMatrix4x4> inverse;
  vtkMatrix4x4::Invert(matrix, inverse);
  this->SetMatrixTransformToParent(inverse);
}

void vtkMRMLLinearTransformNode::GetMatrixTransformFromParent(vtkMatrix4x4* matrix) const
{
  vtkMatrix4x4::Invert(this->Matrix, matrix);
}

bool vtkMRMLLinearTransformNode::ApplyTransform(vtkAbstractTransform* transform)
{
  auto* linear = vtkLinearTransform::SafeDownCast(transform);
  if (!linear)
  {
    vtkErrorMacro("ApplyTransform: a linear transform node cannot take a non-linear transform");
    return false;
  }
  vtkNew<vtkMatrix4x4> result;
  vtkMatrix4x4::Multiply4x4(linear->GetMatrix(), this->Matrix, result);
  this->SetMatrixTransformToParent(result);
  return true;
}

void vtkMRMLLinearTransformNode::ReadXMLAttributes(const char** atts)
{
  int wasModifying = this->StartModify();
  this->Superclass::ReadXMLAttributes(atts);
  for (const char** a = atts; a && a[0] && a[1]; a += 2)
  {
    if (!std::strcmp(a[0], "matrixTransformToParent"))
    {
      vtkNew<vtkMatrix4x4> m;
      mrmlxml::ParseMatrix(a[0], a[1], m);
      if (m->GetElement(3, 0) != 0 || m->GetElement(3, 1) != 0 || m->GetElement(3, 2) != 0 || m->GetElement(3, 3) != 1)
      {
        throw std::runtime_error("attribute 'matrixTransformToParent': last row must be 0 0 0 1");
      }
      if (m->Determinant() == 0)
      {
        throw std::runtime_error("attribute 'matrixTransformToParent': the matrix is singular");
      }
      this->SetMatrixTransformToParent(m);
    }
    else if (!std::strcmp(a[0], "matrixTransformFromParent"))
    {
      vtkNew<vtkMatrix4x4> m;
      mrmlxml::ParseMatrix(a[0], a[1], m);
      if (m->GetElement(3, 0) != 0 || m->GetElement(3, 1) != 0 || m->GetElement(3, 2) != 0 || m->GetElement(3, 3) != 1)
      {
        throw std::runtime_error("attribute 'matrixTransformFromParent': last row must be 0 0 0 1");
      }
      if (m->Determinant() == 0)
      {
        throw std::runtime_error("attribute 'matrixTransformFromParent': the matrix is singular");
      }
      this->SetMatrixTransformFromParent(m);
    }
  }
  this->EndModify(wasModifying);
}

void vtkMRMLLinearTransformNode::WriteXML(ostream& of, int indent)
{
  this->Superclass::WriteXML(of, indent);
  mrmlxml::WriteAttribute(of, indent, "matrixTransformToParent", mrmlxml::FormatMatrix(this->Matrix));
}

void vtkMRMLLinearTransformNode::Copy(vtkMRMLNode* node)
{
  int wasModifying = this->StartModify();
  this->Superclass::Copy(node);
  if (auto* other = vtkMRMLLinearTransformNode::SafeDownCast(node))
  {
    this->SetMatrixTransformToParent(other->Matrix);
  }
  this->EndModify(wasModifying);
}

void vtkMRMLLinearTransformNode::PrintSelf(ostream& os, vtkIndent indent)
{
  this->Superclass::PrintSelf(os, indent);
  os << indent << "MatrixTransformToParent: " << mrmlxml::FormatMatrix(this->Matrix) << "\n";
}

std::string vtkMRMLLinearTransformNode::GetContentSummary()
{
  // Rotation angle from the trace of the upper 3x3 (exact for rigid matrices).
  double trace = this->Matrix->GetElement(0, 0) + this->Matrix->GetElement(1, 1) + this->Matrix->GetElement(2, 2);
  double c = std::max(-1.0, std::min(1.0, (trace - 1.0) / 2.0));
  double angle = std::acos(c) * 180.0 / 3.14159265358979323846;
  double t = std::sqrt(this->Matrix->GetElement(0, 3) * this->Matrix->GetElement(0, 3) +
    this->Matrix->GetElement(1, 3) * this->Matrix->GetElement(1, 3) +
    this->Matrix->GetElement(2, 3) * this->Matrix->GetElement(2, 3));
  std::ostringstream s;
  s << std::fixed << std::setprecision(1) << "rotation " << angle << " deg, translation " << t << " mm";
  return s.str();
}
