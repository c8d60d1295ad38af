// vtkLapNavBSplineTransform: a uniform cubic B-spline displacement field,
// T(p) = p + sum_ijk B3(cx - i) B3(cy - j) B3(cz - k) d_ijk, with c the
// continuous index of p in the control point grid. It evaluates exactly what
// itk::BSplineTransform<double,3,3> evaluates (ITK 5.2 itkBSplineTransform.hxx:
// support check, BSplineInterpolationWeightFunction, BSplineKernelFunction<3>),
// so grids move between ITK transform files and LapNav unchanged; the model is
// the free-form deformation of Rueckert et al., IEEE TMI 18(8), 1999.
//
// The grid is ITK's "fixed parameters": grid size (control points per axis,
// the 3 boundary nodes included), grid origin (position of control point
// 0,0,0), spacing and direction (columns are the grid axes), so that
// physical = origin + direction * diag(spacing) * index. The coefficients are
// ITK's "parameters": all x displacements, then all y, then all z, each block
// in grid order with i fastest. Points whose support leaves the grid get zero
// displacement, as in ITK. vtkWarpTransform supplies the inverse by Newton's
// method; the float entry points are computed in double so that the tight
// default inverse tolerance is reachable.
#ifndef vtkLapNavBSplineTransform_h
#define vtkLapNavBSplineTransform_h

#include <vtkWarpTransform.h>

#include <string>
#include <vector>

class vtkMatrix4x4;

class vtkLapNavBSplineTransform : public vtkWarpTransform
{
public:
  static vtkLapNavBSplineTransform* New();
  vtkTypeMacro(vtkLapNavBSplineTransform, vtkWarpTransform);
  void PrintSelf(ostream& os, vtkIndent indent) override;

  static constexpr int SplineOrder = 3;
  /// Larger grids are refused: 10^8 control points already take 2.4 GB.
  static constexpr double MaximumNumberOfControlPoints = 1e8;

  /// Why a grid cannot be used ("" when it can): sizes below 4 or above the
  /// limit, spacing not positive, a singular direction, non-finite numbers.
  /// Sizes are doubles so that file values are checked before any cast.
  static std::string CheckGrid(
    const double origin[3], const double spacing[3], const double direction[3][3], const double size[3]);

  /// Sets the grid geometry; all displacements become zero. Returns false
  /// (nothing changed) when CheckGrid refuses it.
  bool SetGrid(const double origin[3], const double spacing[3], const double direction[3][3], const int size[3]);
  bool HasGrid() const { return this->NumberOfControlPoints > 0; }
  void GetGridOrigin(double origin[3]) const;
  void GetGridSpacing(double spacing[3]) const;
  void GetGridDirection(double direction[3][3]) const;
  void GetGridSize(int size[3]) const;
  long long GetNumberOfControlPoints() const { return this->NumberOfControlPoints; }

  /// 3 * number of control points values in ITK's parameter order.
  const std::vector<double>& GetCoefficients() const { return this->Coefficients; }
  /// False (nothing changed) on a wrong count or a non-finite value.
  bool SetCoefficients(const std::vector<double>& coefficients);
  /// False when (i, j, k) is outside the grid or d is not finite.
  bool SetDisplacementAt(int i, int j, int k, double dx, double dy, double dz);
  bool GetDisplacementAt(int i, int j, int k, double d[3]) const;

  /// Re-expresses the field in another frame: the result is A o T o A^-1
  /// (origin -> A origin, direction -> L direction, displacement -> L d, with
  /// L the linear part of A), which is how an LPS grid becomes an RAS one
  /// (A = diag(-1,-1,1,1)). False (nothing changed) when A is not affine or
  /// not invertible.
  bool Conjugate(vtkMatrix4x4* matrix);

  vtkAbstractTransform* MakeTransform() override;

protected:
  vtkLapNavBSplineTransform();
  ~vtkLapNavBSplineTransform() override = default;

  void ForwardTransformPoint(const float in[3], float out[3]) override;
  void ForwardTransformPoint(const double in[3], double out[3]) override;
  void ForwardTransformDerivative(const float in[3], float out[3], float derivative[3][3]) override;
  void ForwardTransformDerivative(const double in[3], double out[3], double derivative[3][3]) override;
  void InverseTransformPoint(const float in[3], float out[3]) override;
  void InverseTransformDerivative(const float in[3], float out[3], float derivative[3][3]) override;
  using vtkWarpTransform::InverseTransformDerivative;
  using vtkWarpTransform::InverseTransformPoint;

  void InternalDeepCopy(vtkAbstractTransform* transform) override;

  /// Displacement at p (and its derivative d(disp)/dp when jacobian is not
  /// null); false, with zeros, outside the B-spline support.
  bool Displacement(const double p[3], double displacement[3], double jacobian[3][3]) const;

  double Origin[3] = { 0, 0, 0 };
  double Spacing[3] = { 1, 1, 1 };
  double Direction[3][3] = { { 1, 0, 0 }, { 0, 1, 0 }, { 0, 0, 1 } };
  int Size[3] = { 0, 0, 0 };
  long long NumberOfControlPoints = 0;
  // (direction * diag(spacing))^-1, kept so each evaluation is one product.
  double PhysicalToIndex[3][3] = { { 1, 0, 0 }, { 0, 1, 0 }, { 0, 0, 1 } };
  std::vector<double> Coefficients;

private:
  vtkLapNavBSplineTransform(const vtkLapNavBSplineTransform&) = delete;
  void operator=(const vtkLapNavBSplineTransform&) = delete;
};

#endif
