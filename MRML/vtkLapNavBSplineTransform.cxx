#include "vtkLapNavBSplineTransform.h"

#include <vtkMath.h>
#include <vtkMatrix4x4.h>
#include <vtkObjectFactory.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

vtkStandardNewMacro(vtkLapNavBSplineTransform);

namespace
{
// Cubic B-spline weights of the four control points of one axis, with t the
// fractional position in [0, 1) after the first of them (BSplineKernelFunction<3>
// evaluated at t+1, t, t-1, t-2).
void CubicWeights(double t, double w[4])
{
  const double t2 = t * t;
  const double t3 = t2 * t;
  const double u = 1.0 - t;
  w[0] = u * u * u / 6.0;
  w[1] = (4.0 - 6.0 * t2 + 3.0 * t3) / 6.0;
  w[2] = (1.0 + 3.0 * t + 3.0 * t2 - 3.0 * t3) / 6.0;
  w[3] = t3 / 6.0;
}

void CubicWeightDerivatives(double t, double dw[4])
{
  const double u = 1.0 - t;
  dw[0] = -0.5 * u * u;
  dw[1] = -2.0 * t + 1.5 * t * t;
  dw[2] = 0.5 + t - 1.5 * t * t;
  dw[3] = 0.5 * t * t;
}

double Determinant3(const double m[3][3])
{
  return m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1]) - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0]) +
    m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]);
}

// ITK's InsideValidRegion moves an index within 4 ULPs of the upper limit to
// 6 ULPs below it, so points on the last support boundary still count.
bool AlmostEqualUlps(double a, double b, int ulps)
{
  double lo = b;
  double hi = b;
  for (int i = 0; i < ulps; ++i)
  {
    lo = std::nextafter(lo, -std::numeric_limits<double>::infinity());
    hi = std::nextafter(hi, std::numeric_limits<double>::infinity());
  }
  return a >= lo && a <= hi;
}

double StepDownUlps(double v, int ulps)
{
  for (int i = 0; i < ulps; ++i)
  {
    v = std::nextafter(v, -std::numeric_limits<double>::infinity());
  }
  return v;
}
} // namespace

vtkLapNavBSplineTransform::vtkLapNavBSplineTransform()
{
  // Newton's method reaches this in a few steps for smooth grids; VTK's 1e-3
  // default would leave round trips a micrometre off.
  this->InverseTolerance = 1e-9;
}

vtkAbstractTransform* vtkLapNavBSplineTransform::MakeTransform()
{
  return vtkLapNavBSplineTransform::New();
}

std::string vtkLapNavBSplineTransform::CheckGrid(
  const double origin[3], const double spacing[3], const double direction[3][3], const double size[3])
{
  std::ostringstream why;
  double count = 1;
  for (int a = 0; a < 3; ++a)
  {
    if (!std::isfinite(size[a]) || size[a] != std::floor(size[a]))
    {
      why << "grid size along axis " << a << " is not a whole number (" << size[a] << ")";
      return why.str();
    }
    if (size[a] < SplineOrder + 1)
    {
      why << "grid size along axis " << a << " is " << size[a] << "; a cubic B-spline grid needs at least "
          << SplineOrder + 1 << " control points per axis";
      return why.str();
    }
    count *= size[a];
  }
  if (count > MaximumNumberOfControlPoints)
  {
    why << "grid of " << size[0] << " x " << size[1] << " x " << size[2] << " control points is too large (limit "
        << static_cast<long long>(MaximumNumberOfControlPoints) << " control points)";
    return why.str();
  }
  for (int a = 0; a < 3; ++a)
  {
    if (!std::isfinite(origin[a]))
    {
      return "grid origin is not finite";
    }
    if (!std::isfinite(spacing[a]) || spacing[a] <= 0)
    {
      why << "grid spacing along axis " << a << " is not a positive number (" << spacing[a] << ")";
      return why.str();
    }
    for (int b = 0; b < 3; ++b)
    {
      if (!std::isfinite(direction[a][b]))
      {
        return "grid direction is not finite";
      }
    }
  }
  double scale = 0;
  for (int a = 0; a < 3; ++a)
  {
    for (int b = 0; b < 3; ++b)
    {
      scale = std::max(scale, std::fabs(direction[a][b]));
    }
  }
  if (scale == 0 || std::fabs(Determinant3(direction)) <= 1e-12 * scale * scale * scale)
  {
    return "grid direction matrix is singular";
  }
  // Spacings far apart (or tiny) make the index map numerically singular.
  double indexToPhysical[3][3];
  double extent = 0;
  for (int a = 0; a < 3; ++a)
  {
    for (int b = 0; b < 3; ++b)
    {
      indexToPhysical[a][b] = direction[a][b] * spacing[b];
      extent = std::max(extent, std::fabs(indexToPhysical[a][b]));
    }
  }
  const double det = Determinant3(indexToPhysical);
  if (!std::isfinite(det) || !std::isfinite(extent) || std::fabs(det) <= 1e-12 * extent * extent * extent ||
    std::fabs(det) < std::numeric_limits<double>::min())
  {
    return "grid spacing and direction give a degenerate grid";
  }
  return std::string();
}

bool vtkLapNavBSplineTransform::SetGrid(
  const double origin[3], const double spacing[3], const double direction[3][3], const int size[3])
{
  const double sizes[3] = { static_cast<double>(size[0]), static_cast<double>(size[1]), static_cast<double>(size[2]) };
  std::string why = CheckGrid(origin, spacing, direction, sizes);
  if (!why.empty())
  {
    vtkErrorMacro("SetGrid: " << why);
    return false;
  }
  double indexToPhysical[3][3];
  for (int r = 0; r < 3; ++r)
  {
    for (int c = 0; c < 3; ++c)
    {
      indexToPhysical[r][c] = direction[r][c] * spacing[c];
    }
  }
  double physicalToIndex[3][3];
  vtkMath::Invert3x3(indexToPhysical, physicalToIndex);
  const long long count = static_cast<long long>(size[0]) * size[1] * size[2];
  std::vector<double> coefficients(static_cast<size_t>(3 * count), 0.0);

  for (int a = 0; a < 3; ++a)
  {
    this->Origin[a] = origin[a];
    this->Spacing[a] = spacing[a];
    this->Size[a] = size[a];
    for (int b = 0; b < 3; ++b)
    {
      this->Direction[a][b] = direction[a][b];
      this->PhysicalToIndex[a][b] = physicalToIndex[a][b];
    }
  }
  this->NumberOfControlPoints = count;
  this->Coefficients.swap(coefficients);
  this->Modified();
  return true;
}

void vtkLapNavBSplineTransform::GetGridOrigin(double origin[3]) const
{
  for (int a = 0; a < 3; ++a)
  {
    origin[a] = this->Origin[a];
  }
}

void vtkLapNavBSplineTransform::GetGridSpacing(double spacing[3]) const
{
  for (int a = 0; a < 3; ++a)
  {
    spacing[a] = this->Spacing[a];
  }
}

void vtkLapNavBSplineTransform::GetGridDirection(double direction[3][3]) const
{
  for (int a = 0; a < 3; ++a)
  {
    for (int b = 0; b < 3; ++b)
    {
      direction[a][b] = this->Direction[a][b];
    }
  }
}

void vtkLapNavBSplineTransform::GetGridSize(int size[3]) const
{
  for (int a = 0; a < 3; ++a)
  {
    size[a] = this->Size[a];
  }
}

bool vtkLapNavBSplineTransform::SetCoefficients(const std::vector<double>& coefficients)
{
  if (coefficients.size() != this->Coefficients.size())
  {
    vtkErrorMacro("SetCoefficients: expected " << this->Coefficients.size() << " values (3 per control point), got "
                                               << coefficients.size());
    return false;
  }
  for (double v : coefficients)
  {
    if (!std::isfinite(v))
    {
      vtkErrorMacro("SetCoefficients: a displacement is not finite");
      return false;
    }
  }
  this->Coefficients = coefficients;
  this->Modified();
  return true;
}

bool vtkLapNavBSplineTransform::SetDisplacementAt(int i, int j, int k, double dx, double dy, double dz)
{
  if (i < 0 || j < 0 || k < 0 || i >= this->Size[0] || j >= this->Size[1] || k >= this->Size[2])
  {
    vtkErrorMacro("SetDisplacementAt: control point (" << i << ", " << j << ", " << k << ") is outside the grid");
    return false;
  }
  if (!std::isfinite(dx) || !std::isfinite(dy) || !std::isfinite(dz))
  {
    vtkErrorMacro("SetDisplacementAt: displacement is not finite");
    return false;
  }
  const size_t n = static_cast<size_t>(this->NumberOfControlPoints);
  const size_t index = static_cast<size_t>(i) + static_cast<size_t>(this->Size[0]) *
    (static_cast<size_t>(j) + static_cast<size_t>(this->Size[1]) * static_cast<size_t>(k));
  this->Coefficients[index] = dx;
  this->Coefficients[n + index] = dy;
  this->Coefficients[2 * n + index] = dz;
  this->Modified();
  return true;
}

bool vtkLapNavBSplineTransform::GetDisplacementAt(int i, int j, int k, double d[3]) const
{
  if (i < 0 || j < 0 || k < 0 || i >= this->Size[0] || j >= this->Size[1] || k >= this->Size[2])
  {
    return false;
  }
  const size_t n = static_cast<size_t>(this->NumberOfControlPoints);
  const size_t index = static_cast<size_t>(i) + static_cast<size_t>(this->Size[0]) *
    (static_cast<size_t>(j) + static_cast<size_t>(this->Size[1]) * static_cast<size_t>(k));
  d[0] = this->Coefficients[index];
  d[1] = this->Coefficients[n + index];
  d[2] = this->Coefficients[2 * n + index];
  return true;
}

bool vtkLapNavBSplineTransform::Conjugate(vtkMatrix4x4* matrix)
{
  if (!matrix || matrix->GetElement(3, 0) != 0 || matrix->GetElement(3, 1) != 0 || matrix->GetElement(3, 2) != 0 ||
    matrix->GetElement(3, 3) != 1)
  {
    vtkErrorMacro("Conjugate: the matrix is not affine (last row must be 0 0 0 1)");
    return false;
  }
  double linear[3][3];
  for (int r = 0; r < 3; ++r)
  {
    for (int c = 0; c < 3; ++c)
    {
      linear[r][c] = matrix->GetElement(r, c);
    }
  }
  if (!this->HasGrid())
  {
    return true;
  }
  // T'(q) = A T(A^-1 q) = q + L d(A^-1 q); the index of A^-1 q in the old grid
  // is (L D S)^-1 (q - A o), so the new grid has origin A o, direction L D and
  // the same spacing, and every coefficient vector is multiplied by L.
  double origin[3];
  double direction[3][3];
  for (int r = 0; r < 3; ++r)
  {
    origin[r] = matrix->GetElement(r, 3);
    for (int c = 0; c < 3; ++c)
    {
      origin[r] += linear[r][c] * this->Origin[c];
      direction[r][c] = 0;
      for (int m = 0; m < 3; ++m)
      {
        direction[r][c] += linear[r][m] * this->Direction[m][c];
      }
    }
  }
  const double sizes[3] = { static_cast<double>(this->Size[0]), static_cast<double>(this->Size[1]),
    static_cast<double>(this->Size[2]) };
  std::string why = CheckGrid(origin, this->Spacing, direction, sizes);
  if (!why.empty())
  {
    vtkErrorMacro("Conjugate: the matrix gives an unusable grid: " << why);
    return false;
  }
  std::vector<double> coefficients(this->Coefficients.size());
  const size_t n = static_cast<size_t>(this->NumberOfControlPoints);
  for (size_t p = 0; p < n; ++p)
  {
    const double d[3] = { this->Coefficients[p], this->Coefficients[n + p], this->Coefficients[2 * n + p] };
    for (int r = 0; r < 3; ++r)
    {
      double v = linear[r][0] * d[0] + linear[r][1] * d[1] + linear[r][2] * d[2];
      if (!std::isfinite(v))
      {
        vtkErrorMacro("Conjugate: a transformed displacement is not finite");
        return false;
      }
      coefficients[r * n + p] = v;
    }
  }
  const int size[3] = { this->Size[0], this->Size[1], this->Size[2] };
  const double spacing[3] = { this->Spacing[0], this->Spacing[1], this->Spacing[2] };
  if (!this->SetGrid(origin, spacing, direction, size))
  {
    return false;
  }
  this->Coefficients.swap(coefficients);
  this->Modified();
  return true;
}

bool vtkLapNavBSplineTransform::Displacement(const double p[3], double displacement[3], double jacobian[3][3]) const
{
  displacement[0] = displacement[1] = displacement[2] = 0;
  if (jacobian)
  {
    for (int r = 0; r < 3; ++r)
    {
      jacobian[r][0] = jacobian[r][1] = jacobian[r][2] = 0;
    }
  }
  if (this->NumberOfControlPoints == 0)
  {
    return false;
  }
  const double rel[3] = { p[0] - this->Origin[0], p[1] - this->Origin[1], p[2] - this->Origin[2] };
  double index[3];
  int start[3];
  double w[3][4];
  double dw[3][4];
  for (int a = 0; a < 3; ++a)
  {
    index[a] = this->PhysicalToIndex[a][0] * rel[0] + this->PhysicalToIndex[a][1] * rel[1] +
      this->PhysicalToIndex[a][2] * rel[2];
    if (!std::isfinite(index[a]))
    {
      return false;
    }
    // Support of 4 control points: the valid continuous index is [1, size - 2).
    const double minLimit = 0.5 * (SplineOrder - 1);
    const double maxLimit = this->Size[a] - 0.5 * (SplineOrder - 1) - 1.0;
    if (AlmostEqualUlps(index[a], maxLimit, 4))
    {
      index[a] = StepDownUlps(maxLimit, 6);
    }
    else if (index[a] >= maxLimit || index[a] < minLimit)
    {
      return false;
    }
    start[a] = static_cast<int>(std::floor(index[a] + 0.5 - SplineOrder / 2.0));
    // Rounding right at the limits must not step outside the grid.
    start[a] = std::max(0, std::min(start[a], this->Size[a] - (SplineOrder + 1)));
    const double t = index[a] - start[a] - 1.0;
    CubicWeights(t, w[a]);
    if (jacobian)
    {
      CubicWeightDerivatives(t, dw[a]);
    }
  }

  const size_t n = static_cast<size_t>(this->NumberOfControlPoints);
  const size_t nx = static_cast<size_t>(this->Size[0]);
  const size_t nxy = nx * static_cast<size_t>(this->Size[1]);
  const double* cx = this->Coefficients.data();
  const double* cy = cx + n;
  const double* cz = cy + n;
  double dIndex[3][3] = { { 0, 0, 0 }, { 0, 0, 0 }, { 0, 0, 0 } }; // d(disp_m)/d(index_a)
  for (int k = 0; k < 4; ++k)
  {
    const size_t zOffset = static_cast<size_t>(start[2] + k) * nxy;
    for (int j = 0; j < 4; ++j)
    {
      const size_t yzOffset = zOffset + static_cast<size_t>(start[1] + j) * nx;
      const double wyz = w[1][j] * w[2][k];
      for (int i = 0; i < 4; ++i)
      {
        const size_t q = yzOffset + static_cast<size_t>(start[0] + i);
        const double weight = w[0][i] * wyz;
        displacement[0] += weight * cx[q];
        displacement[1] += weight * cy[q];
        displacement[2] += weight * cz[q];
        if (jacobian)
        {
          const double g[3] = { dw[0][i] * w[1][j] * w[2][k], w[0][i] * dw[1][j] * w[2][k],
            w[0][i] * w[1][j] * dw[2][k] };
          for (int a = 0; a < 3; ++a)
          {
            dIndex[0][a] += g[a] * cx[q];
            dIndex[1][a] += g[a] * cy[q];
            dIndex[2][a] += g[a] * cz[q];
          }
        }
      }
    }
  }
  if (jacobian)
  {
    for (int m = 0; m < 3; ++m)
    {
      for (int c = 0; c < 3; ++c)
      {
        jacobian[m][c] = dIndex[m][0] * this->PhysicalToIndex[0][c] + dIndex[m][1] * this->PhysicalToIndex[1][c] +
          dIndex[m][2] * this->PhysicalToIndex[2][c];
      }
    }
  }
  return true;
}

void vtkLapNavBSplineTransform::ForwardTransformPoint(const double in[3], double out[3])
{
  double d[3];
  this->Displacement(in, d, nullptr);
  const double p[3] = { in[0], in[1], in[2] };
  out[0] = p[0] + d[0];
  out[1] = p[1] + d[1];
  out[2] = p[2] + d[2];
}

void vtkLapNavBSplineTransform::ForwardTransformPoint(const float in[3], float out[3])
{
  const double p[3] = { in[0], in[1], in[2] };
  double q[3];
  this->ForwardTransformPoint(p, q);
  out[0] = static_cast<float>(q[0]);
  out[1] = static_cast<float>(q[1]);
  out[2] = static_cast<float>(q[2]);
}

void vtkLapNavBSplineTransform::ForwardTransformDerivative(const double in[3], double out[3], double derivative[3][3])
{
  double d[3];
  double jacobian[3][3];
  this->Displacement(in, d, jacobian);
  const double p[3] = { in[0], in[1], in[2] };
  for (int r = 0; r < 3; ++r)
  {
    out[r] = p[r] + d[r];
    for (int c = 0; c < 3; ++c)
    {
      derivative[r][c] = jacobian[r][c] + (r == c ? 1.0 : 0.0);
    }
  }
}

void vtkLapNavBSplineTransform::ForwardTransformDerivative(const float in[3], float out[3], float derivative[3][3])
{
  const double p[3] = { in[0], in[1], in[2] };
  double q[3];
  double j[3][3];
  this->ForwardTransformDerivative(p, q, j);
  for (int r = 0; r < 3; ++r)
  {
    out[r] = static_cast<float>(q[r]);
    for (int c = 0; c < 3; ++c)
    {
      derivative[r][c] = static_cast<float>(j[r][c]);
    }
  }
}

void vtkLapNavBSplineTransform::InverseTransformPoint(const float in[3], float out[3])
{
  const double p[3] = { in[0], in[1], in[2] };
  double q[3];
  this->InverseTransformPoint(p, q);
  out[0] = static_cast<float>(q[0]);
  out[1] = static_cast<float>(q[1]);
  out[2] = static_cast<float>(q[2]);
}

void vtkLapNavBSplineTransform::InverseTransformDerivative(const float in[3], float out[3], float derivative[3][3])
{
  const double p[3] = { in[0], in[1], in[2] };
  double q[3];
  double j[3][3];
  this->InverseTransformDerivative(p, q, j);
  for (int r = 0; r < 3; ++r)
  {
    out[r] = static_cast<float>(q[r]);
    for (int c = 0; c < 3; ++c)
    {
      derivative[r][c] = static_cast<float>(j[r][c]);
    }
  }
}

void vtkLapNavBSplineTransform::InternalDeepCopy(vtkAbstractTransform* transform)
{
  auto* other = vtkLapNavBSplineTransform::SafeDownCast(transform);
  if (!other)
  {
    vtkErrorMacro("DeepCopy: " << (transform ? transform->GetClassName() : "null") << " is not a "
                               << this->GetClassName());
    return;
  }
  for (int a = 0; a < 3; ++a)
  {
    this->Origin[a] = other->Origin[a];
    this->Spacing[a] = other->Spacing[a];
    this->Size[a] = other->Size[a];
    for (int b = 0; b < 3; ++b)
    {
      this->Direction[a][b] = other->Direction[a][b];
      this->PhysicalToIndex[a][b] = other->PhysicalToIndex[a][b];
    }
  }
  this->NumberOfControlPoints = other->NumberOfControlPoints;
  this->Coefficients = other->Coefficients;
  this->InverseFlag = other->InverseFlag;
  this->InverseTolerance = other->InverseTolerance;
  this->InverseIterations = other->InverseIterations;
  this->Modified();
}

void vtkLapNavBSplineTransform::PrintSelf(ostream& os, vtkIndent indent)
{
  this->Superclass::PrintSelf(os, indent);
  os << indent << "GridSize: " << this->Size[0] << " " << this->Size[1] << " " << this->Size[2] << "\n";
  os << indent << "GridOrigin: " << this->Origin[0] << " " << this->Origin[1] << " " << this->Origin[2] << "\n";
  os << indent << "GridSpacing: " << this->Spacing[0] << " " << this->Spacing[1] << " " << this->Spacing[2] << "\n";
  os << indent << "GridDirection:";
  for (int a = 0; a < 3; ++a)
  {
    for (int b = 0; b < 3; ++b)
    {
      os << " " << this->Direction[a][b];
    }
  }
  os << "\n";
}
