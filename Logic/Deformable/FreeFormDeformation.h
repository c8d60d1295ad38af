// B-spline free-form deformation (FFD) of a moving point set onto a fixed one:
// a uniform cubic B-spline displacement field (Rueckert et al., IEEE TMI
// 18(8) 1999) parameterised exactly as itk::BSplineTransform (ITK 5.2), fitted
// by Levenberg-Marquardt (Marquardt 1963) on the sparse Gauss-Newton normal
// equations of the closest-point cost, with the thin-plate bending energy of
// the grid as regulariser (Rueckert 1999, eq. 4). The approach is the FFD
// thesis's (extent/15 spacing, up to 1000 iterations), with analytic sparse
// normal equations instead of a dense optimiser.
//
// Fold prevention (the organ's surface constrains the field only near it):
// bending plus a membrane (first-derivative) and a small displacement
// (Tikhonov) energy, so that the field decays to the rigid result away from
// the data instead of extrapolating linearly (Terzopoulos, "Regularization of
// inverse visual problems involving discontinuities", IEEE PAMI 8(4) 1986;
// Bajcsy and Kovacic, CVGIP 46 1989); and a Levenberg-Marquardt step that
// would bring det(dT/dp) below a floor on the check samples is refused like a
// cost increase, so the result never folds there (the step-control variant of
// the Jacobian constraints of Rohlfing et al., IEEE TMI 22(6) 2003, and Sdika,
// IEEE TMI 27(2) 2008). Not a proof of injectivity between samples (that
// would need Rueckert et al. 2006's bounded, composed levels, which one ITK
// grid cannot hold).
//
// Grid ("fixed parameters" in ITK's words): size (control points per axis,
// the 3 boundary nodes included), origin (control point 0), spacing and
// direction; physical = origin + direction * diag(spacing) * index. A point is
// displaced only where its continuous index c lies in [1, size - 2) on every
// axis, so the grid extends one control point below and two above the region
// it covers. Coefficients: all x displacements, then all y (then all z), each
// block with i fastest, as ITK's parameters.
//
// The field maps moving points to fixed space (fixed <- moving, "to parent"
// in a scene): T(p) = p + u(p). Coordinates in mm.
#ifndef LapNavFreeFormDeformation_h
#define LapNavFreeFormDeformation_h

#include <Eigen/Core>

#include <array>
#include <functional>
#include <optional>
#include <string>
#include <vector>

namespace lapnav::deformable
{

/// A uniform cubic B-spline displacement grid in D = 2 or 3 dimensions.
template <int D>
struct BSplineGrid
{
  using Vector = Eigen::Matrix<double, D, 1>;
  using Matrix = Eigen::Matrix<double, D, D>;

  std::array<int, D> size{};            ///< control points per axis (>= 4)
  Vector origin = Vector::Zero();        ///< position of control point 0
  Vector spacing = Vector::Ones();       ///< mm
  Matrix direction = Matrix::Identity(); ///< columns are the grid axes
  std::vector<double> coefficients;      ///< D * NumberOfControlPoints(), ITK order

  long long NumberOfControlPoints() const;
  /// Throws std::invalid_argument naming what is wrong (size, spacing,
  /// direction, coefficient count, non-finite values).
  void Validate() const;
  /// The continuous grid index of a physical point.
  Vector ContinuousIndex(const Vector& point) const;
  /// Whether `point` lies where the grid displaces points (ITK's support).
  bool Inside(const Vector& point) const;
  /// u(p); zero outside the support, as in ITK.
  Vector Displacement(const Vector& point) const;
  /// p + u(p).
  Vector Transform(const Vector& point) const { return point + this->Displacement(point); }
  /// d(p + u(p))/dp: identity outside the support.
  Matrix TransformJacobian(const Vector& point) const;
};

using BSplineGrid3 = BSplineGrid<3>;
using BSplineGrid2 = BSplineGrid<2>;

template <int D>
using PointsT = std::vector<Eigen::Matrix<double, D, 1>>;
using Points3 = PointsT<3>;
using Points2 = PointsT<2>;

/// How the control grid is laid over the moving points' bounding box. One of
/// spacing, controlPoints or gridFraction (the default, the thesis's best)
/// sets the spacing on each axis.
struct GridOptions
{
  /// Spacing = extent / gridFraction on each axis.
  double gridFraction = 15.0;
  /// Or: isotropic spacing in mm.
  std::optional<double> spacing;
  /// Or: control points per axis, the 3 boundary nodes included (>= 4).
  std::optional<int> controlPoints;
  /// The covered region is the bounding box grown by this fraction of the
  /// spacing on each side, so that points on the box are well inside.
  double margin = 0.25;
};

/// The grid that covers `points` as `options` say (identity direction, zero
/// displacement). Throws std::invalid_argument for an empty or non-finite
/// set, a flat set (zero extent on an axis: "flat"), bad options, or a grid
/// above BSplineGrid limits (1e7 control points: "too many control points").
template <int D>
BSplineGrid<D> MakeGrid(const PointsT<D>& points, const GridOptions& options = {});

/// Which closest-point distances the cost sums.
enum class Correspondence
{
  MovingToFixed, ///< each deformed moving point to its closest fixed point (the thesis)
  FixedToMoving, ///< each fixed point to its closest deformed moving point: for partial views
  Symmetric      ///< both
};

struct FfdOptions
{
  GridOptions grid;
  /// Bending-energy weight, relative: the Gram matrix of the bending energy
  /// is scaled so that its trace equals the data term's, which makes the
  /// weight independent of units, point count and grid size. 0 disables it.
  /// The default 1 (it was 0.1) keeps all 60 + 60 benchmark cases fold-free
  /// at no cost in -dRMSE.
  double bendingWeight = 1.0;
  /// Membrane-energy weight (integral of the squared first derivatives of
  /// the field), relative as bendingWeight. Bending energy alone leaves
  /// affine fields free, so where there is no data the field extrapolates
  /// linearly and folds; the membrane term makes it decay to the rigid
  /// result there instead. 0 disables it.
  double membraneWeight = 0.1;
  /// Displacement (Tikhonov) weight on the squared control-point
  /// displacements, relative to the data term's trace per control point:
  /// pulls the field towards the rigid result where no data holds it
  /// (partial views). 0 disables it. Unset: 0.1 with the fixed-to-moving
  /// cost (the cloud sees part of the organ), 0.01 otherwise (every model
  /// point has data; a stronger pull would flatten the interior).
  std::optional<double> displacementWeight;
  /// Fold prevention: a Levenberg-Marquardt step that would bring the
  /// minimum of det(dT/dp) on the check samples (jacobianSamples^D over the
  /// moving bounding box) below this is refused and lambda raised, as for a
  /// step that raises the cost. Unset: no check (may fold).
  std::optional<double> jacobianFloor = 0.2;
  Correspondence correspondence = Correspondence::MovingToFixed;
  /// Gauss-Newton steps (each recomputes the closest points), all levels together.
  int maximumIterations = 1000;
  /// Stop when the cost changes by at most this fraction of itself over one step.
  double relativeCostTolerance = 5e-3;
  /// Coarse-to-fine: level l (0 = coarsest) has the final spacing times
  /// 2^(levels - 1 - l) and, with the moving-to-fixed cost and bending, uses
  /// every 2^(levels - 1 - l)-th moving point; 1 = the final grid only. The default 3
  /// captures smooth deformations on coarse grids first, which keeps the
  /// fine grid from folding.
  int levels = 3;
  /// Levenberg-Marquardt damping, relative to the diagonal of the normal
  /// equations; raised tenfold whenever a step would raise the cost.
  double damping = 0.1;
  /// Samples per axis of the Jacobian-determinant check over the bounding box.
  int jacobianSamples = 24;
  /// Optional: fraction done and stage; return false to cancel
  /// (std::runtime_error "cancelled").
  std::function<bool(double fraction, const std::string& stage)> progress;
};

template <int D>
struct FfdResultT
{
  BSplineGrid<D> grid;             ///< fixed <- moving
  double rmseBefore = 0.0;         ///< closest-point RMSE moving -> fixed, mm
  double rmseAfter = 0.0;
  double relativeRmseReduction = 0.0; ///< -dRMSE = (before - after) / before
  /// min det(dT/dp) on a grid of samples over the moving bounding box; <= 0
  /// means the deformation folds.
  double minimumJacobianDeterminant = 1.0;
  int iterations = 0;        ///< Gauss-Newton steps taken
  int foldRejections = 0;    ///< steps refused because they would fold (jacobianFloor)
  double seconds = 0.0;      ///< wall time of the registration
  bool converged = false;    ///< stopped on the cost tolerance
  std::string message;       ///< why it stopped, in words
  std::vector<double> costs; ///< cost after each step (data + bending), mm^2 per point
};
using FfdResult = FfdResultT<3>;
using FfdResult2 = FfdResultT<2>;

/// Deforms `moving` onto `fixed` (both in the same frame, rigidly aligned
/// already). Throws std::invalid_argument for bad input (messages contain
/// "empty", "NaN or infinite", "flat", "fewer moving points", "option") and
/// std::runtime_error when cancelled.
FfdResult RegisterFfd(const Points3& moving, const Points3& fixed, const FfdOptions& options = {});
FfdResult2 RegisterFfd(const Points2& moving, const Points2& fixed, const FfdOptions& options = {});

/// Root mean square of the distances from each point of `from` to its closest
/// point of `to` (the thesis's RMSE). Throws std::invalid_argument when empty.
double ClosestPointRmse(const Points3& from, const Points3& to);
double ClosestPointRmse(const Points2& from, const Points2& to);

/// Minimum of det(dT/dp) over samples^D points spanning [low, high].
template <int D>
double MinimumJacobianDeterminant(const BSplineGrid<D>& grid, const Eigen::Matrix<double, D, 1>& low,
  const Eigen::Matrix<double, D, 1>& high, int samples);

/// Thin-plate bending energy of the field over the grid's support region,
/// sum over components and second derivatives of integral (d2u/dxa dxb)^2 dV
/// (mm^(D-2) mm^2), exactly, from the grid's sparse Gram matrix.
template <int D>
double BendingEnergy(const BSplineGrid<D>& grid);

/// Applies the grid to every point.
template <int D>
PointsT<D> TransformPoints(const BSplineGrid<D>& grid, const PointsT<D>& points);

std::string ToString(Correspondence correspondence);

} // namespace lapnav::deformable

#endif
