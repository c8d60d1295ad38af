#include "vtkMRMLImageGeometry.h"

#include "vtkMRMLXMLHelpers.h"

#include <vtkAbstractTransform.h>
#include <vtkGeneralTransform.h>
#include <vtkImageData.h>
#include <vtkImageReslice.h>
#include <vtkLinearTransform.h>
#include <vtkMatrix4x4.h>
#include <vtkNew.h>
#include <vtkTransform.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <ostream>
#include <stdexcept>
#include <vector>

vtkMRMLImageGeometry::vtkMRMLImageGeometry()
{
  for (int i = 0; i < 3; ++i)
  {
    this->Origin[i] = 0.0;
    this->Spacing[i] = 1.0;
    for (int j = 0; j < 3; ++j)
    {
      this->Directions[i][j] = i == j ? 1.0 : 0.0;
    }
  }
}

void vtkMRMLImageGeometry::SetOrigin(const double origin[3])
{
  std::copy(origin, origin + 3, this->Origin);
}

void vtkMRMLImageGeometry::SetSpacing(const double spacing[3])
{
  std::copy(spacing, spacing + 3, this->Spacing);
}

void vtkMRMLImageGeometry::GetIJKToRASDirections(double dirs[3][3]) const
{
  for (int i = 0; i < 3; ++i)
  {
    for (int j = 0; j < 3; ++j)
    {
      dirs[i][j] = this->Directions[i][j];
    }
  }
}

void vtkMRMLImageGeometry::SetIJKToRASDirections(const double dirs[3][3])
{
  for (int i = 0; i < 3; ++i)
  {
    for (int j = 0; j < 3; ++j)
    {
      this->Directions[i][j] = dirs[i][j];
    }
  }
}

void vtkMRMLImageGeometry::GetIJKToRASMatrix(vtkMatrix4x4* matrix) const
{
  matrix->Identity();
  for (int row = 0; row < 3; ++row)
  {
    for (int col = 0; col < 3; ++col)
    {
      matrix->SetElement(row, col, this->Directions[row][col] * this->Spacing[col]);
    }
    matrix->SetElement(row, 3, this->Origin[row]);
  }
}

bool vtkMRMLImageGeometry::SetIJKToRASMatrix(vtkMatrix4x4* matrix)
{
  if (!matrix)
  {
    return false;
  }
  for (int i = 0; i < 4; ++i)
  {
    for (int j = 0; j < 4; ++j)
    {
      if (!std::isfinite(matrix->GetElement(i, j)))
      {
        return false;
      }
    }
  }
  if (matrix->GetElement(3, 0) != 0 || matrix->GetElement(3, 1) != 0 || matrix->GetElement(3, 2) != 0 ||
    matrix->GetElement(3, 3) != 1 || matrix->Determinant() == 0)
  {
    return false;
  }
  double spacing[3];
  double dirs[3][3];
  for (int col = 0; col < 3; ++col)
  {
    double len = 0;
    for (int row = 0; row < 3; ++row)
    {
      len += matrix->GetElement(row, col) * matrix->GetElement(row, col);
    }
    len = std::sqrt(len);
    if (!(len > 0) || !std::isfinite(len))
    {
      return false;
    }
    spacing[col] = len;
    for (int row = 0; row < 3; ++row)
    {
      dirs[row][col] = matrix->GetElement(row, col) / len;
    }
  }
  this->SetSpacing(spacing);
  this->SetIJKToRASDirections(dirs);
  for (int row = 0; row < 3; ++row)
  {
    this->Origin[row] = matrix->GetElement(row, 3);
  }
  return true;
}

void vtkMRMLImageGeometry::GetRASToIJKMatrix(vtkMatrix4x4* matrix) const
{
  vtkNew<vtkMatrix4x4> ijkToRAS;
  this->GetIJKToRASMatrix(ijkToRAS);
  vtkMatrix4x4::Invert(ijkToRAS, matrix);
}

std::string vtkMRMLImageGeometry::Validate() const
{
  for (int i = 0; i < 3; ++i)
  {
    if (!std::isfinite(this->Origin[i]))
    {
      return "origin is not finite";
    }
    if (!std::isfinite(this->Spacing[i]) || !(this->Spacing[i] > 0))
    {
      return "spacing must be positive and finite";
    }
    for (int j = 0; j < 3; ++j)
    {
      if (!std::isfinite(this->Directions[i][j]))
      {
        return "axis directions are not finite";
      }
    }
  }
  // Axes (nearly) in one plane: judged on unit-length axes, whatever the spacing.
  vtkNew<vtkMatrix4x4> m;
  for (int c = 0; c < 3; ++c)
  {
    double norm = std::sqrt(this->Directions[0][c] * this->Directions[0][c] +
      this->Directions[1][c] * this->Directions[1][c] + this->Directions[2][c] * this->Directions[2][c]);
    if (!(norm > 0) || !std::isfinite(norm))
    {
      return "axis directions are singular";
    }
    for (int r = 0; r < 3; ++r)
    {
      m->SetElement(r, c, this->Directions[r][c] / norm);
    }
  }
  if (!(std::abs(m->Determinant()) > 1e-9))
  {
    return "axis directions are singular";
  }
  return "";
}

bool vtkMRMLImageGeometry::operator==(const vtkMRMLImageGeometry& other) const
{
  for (int i = 0; i < 3; ++i)
  {
    if (this->Origin[i] != other.Origin[i] || this->Spacing[i] != other.Spacing[i])
    {
      return false;
    }
    for (int j = 0; j < 3; ++j)
    {
      if (this->Directions[i][j] != other.Directions[i][j])
      {
        return false;
      }
    }
  }
  return true;
}

void vtkMRMLImageGeometry::GetRASBounds(const int extent[6], double bounds[6]) const
{
  // Slicer's convention: a voxel covers +-0.5 around its centre.
  vtkNew<vtkMatrix4x4> m;
  this->GetIJKToRASMatrix(m);
  for (int i = 0; i < 3; ++i)
  {
    bounds[2 * i] = VTK_DOUBLE_MAX;
    bounds[2 * i + 1] = VTK_DOUBLE_MIN;
  }
  for (int corner = 0; corner < 8; ++corner)
  {
    double ijk[4] = { extent[(corner & 1) ? 1 : 0] + ((corner & 1) ? 0.5 : -0.5),
      extent[(corner & 2) ? 3 : 2] + ((corner & 2) ? 0.5 : -0.5), extent[(corner & 4) ? 5 : 4] + ((corner & 4) ? 0.5 : -0.5),
      1.0 };
    double ras[4];
    m->MultiplyPoint(ijk, ras);
    for (int i = 0; i < 3; ++i)
    {
      bounds[2 * i] = std::min(bounds[2 * i], ras[i]);
      bounds[2 * i + 1] = std::max(bounds[2 * i + 1], ras[i]);
    }
  }
}

void vtkMRMLImageGeometry::WriteXML(std::ostream& of, int indent) const
{
  // Row by row, as Slicer's vtkMRMLVolumeNode writes IJKToRASDirections[i][j].
  double dirs[9];
  for (int i = 0; i < 3; ++i)
  {
    for (int j = 0; j < 3; ++j)
    {
      dirs[3 * i + j] = this->Directions[i][j];
    }
  }
  mrmlxml::WriteAttribute(of, indent, "ijkToRASDirections", mrmlxml::FormatDoubles(dirs, 9));
  mrmlxml::WriteAttribute(of, indent, "spacing", mrmlxml::FormatDoubles(this->Spacing, 3));
  mrmlxml::WriteAttribute(of, indent, "origin", mrmlxml::FormatDoubles(this->Origin, 3));
}

bool vtkMRMLImageGeometry::ReadXMLAttribute(const char* name, const char* value)
{
  if (!std::strcmp(name, "ijkToRASDirections"))
  {
    std::vector<double> d = mrmlxml::ParseDoubles(name, value, 9);
    double dirs[3][3];
    for (int i = 0; i < 3; ++i)
    {
      for (int j = 0; j < 3; ++j)
      {
        dirs[i][j] = d[static_cast<size_t>(3 * i + j)];
      }
    }
    vtkNew<vtkMatrix4x4> m;
    for (int i = 0; i < 3; ++i)
    {
      for (int j = 0; j < 3; ++j)
      {
        m->SetElement(i, j, dirs[i][j]);
      }
    }
    if (m->Determinant() == 0)
    {
      throw std::runtime_error("attribute 'ijkToRASDirections': the directions are singular");
    }
    this->SetIJKToRASDirections(dirs);
    return true;
  }
  if (!std::strcmp(name, "spacing"))
  {
    std::vector<double> s = mrmlxml::ParseDoubles(name, value, 3);
    for (double v : s)
    {
      if (!(v > 0))
      {
        throw std::runtime_error(std::string("attribute 'spacing': \"") + value + "\": every value must be positive");
      }
    }
    this->SetSpacing(s.data());
    return true;
  }
  if (!std::strcmp(name, "origin"))
  {
    std::vector<double> o = mrmlxml::ParseDoubles(name, value, 3);
    this->SetOrigin(o.data());
    return true;
  }
  return false;
}

void vtkMRMLImageGeometry::PrintSelf(std::ostream& os, vtkIndent indent) const
{
  os << indent << "Origin: " << mrmlxml::FormatDoubles(this->Origin, 3) << "\n";
  os << indent << "Spacing: " << mrmlxml::FormatDoubles(this->Spacing, 3) << "\n";
  os << indent << "IJKToRASDirections:";
  for (int i = 0; i < 3; ++i)
  {
    os << " " << mrmlxml::FormatDoubles(this->Directions[i], 3) << (i < 2 ? " |" : "");
  }
  os << "\n";
}

bool vtkMRMLImageGeometry::IsLinear(vtkAbstractTransform* transform)
{
  if (!transform)
  {
    return false;
  }
  if (vtkLinearTransform::SafeDownCast(transform))
  {
    return true;
  }
  auto* general = vtkGeneralTransform::SafeDownCast(transform);
  if (!general)
  {
    return false;
  }
  for (int i = 0; i < general->GetNumberOfConcatenatedTransforms(); ++i)
  {
    if (!IsLinear(general->GetConcatenatedTransform(i)))
    {
      return false;
    }
  }
  return true;
}

void vtkMRMLImageGeometry::GetLinearMatrix(vtkAbstractTransform* transform, vtkMatrix4x4* matrix)
{
  if (auto* linear = vtkLinearTransform::SafeDownCast(transform))
  {
    matrix->DeepCopy(linear->GetMatrix());
    return;
  }
  // A concatenation of linear pieces: its columns are the images of the unit vectors.
  double o[3] = { 0, 0, 0 };
  double to[3];
  transform->TransformPoint(o, to);
  matrix->Identity();
  for (int c = 0; c < 3; ++c)
  {
    double e[3] = { 0, 0, 0 };
    e[c] = 1;
    double te[3];
    transform->TransformPoint(e, te);
    for (int r = 0; r < 3; ++r)
    {
      matrix->SetElement(r, c, te[r] - to[r]);
    }
  }
  for (int r = 0; r < 3; ++r)
  {
    matrix->SetElement(r, 3, to[r]);
  }
}

bool vtkMRMLImageGeometry::HardenTransform(vtkAbstractTransform* transform, bool nearestNeighbour,
  vtkMRMLImageGeometry& geometry, vtkSmartPointer<vtkImageData>& image)
{
  if (!transform)
  {
    return false;
  }
  vtkNew<vtkMatrix4x4> ijkToRAS;
  geometry.GetIJKToRASMatrix(ijkToRAS);
  if (IsLinear(transform))
  {
    vtkNew<vtkMatrix4x4> m;
    GetLinearMatrix(transform, m);
    vtkNew<vtkMatrix4x4> result;
    vtkMatrix4x4::Multiply4x4(m, ijkToRAS, result);
    vtkMRMLImageGeometry updated = geometry;
    if (!updated.SetIJKToRASMatrix(result))
    {
      return false;
    }
    geometry = updated;
    return true;
  }
  if (!image)
  {
    return true;
  }
  // Output voxel -> RAS -> back through the transform -> input voxel. The
  // images keep origin 0 and spacing 1, so VTK's data coordinates are IJK.
  vtkNew<vtkMatrix4x4> rasToIJK;
  vtkMatrix4x4::Invert(ijkToRAS, rasToIJK);
  vtkNew<vtkTransform> toRAS;
  toRAS->SetMatrix(ijkToRAS);
  vtkNew<vtkTransform> toIJK;
  toIJK->SetMatrix(rasToIJK);
  vtkNew<vtkGeneralTransform> outputToInput;
  outputToInput->PostMultiply();
  outputToInput->Concatenate(toRAS);
  outputToInput->Concatenate(transform->GetInverse());
  outputToInput->Concatenate(toIJK);

  vtkNew<vtkImageData> input;
  input->ShallowCopy(image);
  input->SetOrigin(0, 0, 0);
  input->SetSpacing(1, 1, 1);
  vtkNew<vtkImageReslice> reslice;
  reslice->SetInputData(input);
  reslice->SetResliceTransform(outputToInput);
  if (nearestNeighbour)
  {
    reslice->SetInterpolationModeToNearestNeighbor();
  }
  else
  {
    reslice->SetInterpolationModeToLinear();
  }
  reslice->SetOutputExtent(image->GetExtent());
  reslice->SetOutputOrigin(0, 0, 0);
  reslice->SetOutputSpacing(1, 1, 1);
  reslice->SetBackgroundLevel(0);
  reslice->Update();
  vtkSmartPointer<vtkImageData> resampled = vtkSmartPointer<vtkImageData>::New();
  resampled->DeepCopy(reslice->GetOutput());
  image = resampled;
  return true;
}
