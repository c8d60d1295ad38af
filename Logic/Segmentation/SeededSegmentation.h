// Semi-automatic CT segmentation from seed points (RAS mm) inside the organ,
// optional background seeds, an optional HU window and an optional region of
// interest. Two methods:
//  - RandomWalker (default): Grady, "Random walks for image segmentation",
//    IEEE PAMI 28(11) 2006: each voxel's probability of reaching a
//    foreground seed before a background seed, from a sparse Laplacian solve
//    over the ROI with Gaussian edge weights on the smoothed HU. Background
//    seeds: the user's, the ROI border, and an HU rule (fat/air, bone).
//  - FastMarchingLevelSet (the thesis's method): a fast-marching front from
//    the seeds (Sethian, PNAS 1996) as the initial level set, refined by a
//    geodesic active contour (Caselles, Kimmel, Sapiro, IJCV 1997) on an
//    edge-stopping speed image, ITK's filters.
// The voxel grid is a vtkImageData (its own origin and spacing are ignored)
// placed in RAS by a 4x4 IJK-to-RAS matrix, as the scene's volume nodes hold it.
#ifndef LapNavSeededSegmentation_h
#define LapNavSeededSegmentation_h

#include <Eigen/Core>

#include <vtkSmartPointer.h>

#include <array>
#include <functional>
#include <limits>
#include <string>
#include <vector>

class vtkImageData;

namespace lapnav::segmentation
{

using ProgressCallback = std::function<void(double fraction, const std::string& stage)>;

enum class SegmentationMethod
{
  RandomWalker,
  FastMarchingLevelSet,
};
/// "random-walker", "level-set"; the parse throws std::invalid_argument naming the value.
const char* SegmentationMethodName(SegmentationMethod method);
SegmentationMethod SegmentationMethodFromName(const std::string& name);

/// An axis-aligned box in RAS (mm); voxels whose centre lies outside are never segmented.
struct RasBox
{
  Eigen::Vector3d Minimum = Eigen::Vector3d::Zero();
  Eigen::Vector3d Maximum = Eigen::Vector3d::Zero();
};

struct SeededSegmentationOptions
{
  SegmentationMethod Method = SegmentationMethod::RandomWalker;
  std::vector<Eigen::Vector3d> ForegroundSeeds; ///< RAS mm, at least one, inside the organ
  std::vector<Eigen::Vector3d> BackgroundSeeds; ///< RAS mm, optional
  /// A foreground seed marks the voxels connected to it within SeedRadius mm
  /// whose smoothed HU is within SeedToleranceHu of the seed voxel's (a small
  /// region grown from the click: a single voxel carries too little weight in
  /// a 3D random walk); a background seed every voxel within SeedRadius.
  double SeedRadius = 10.0;
  double SeedToleranceHu = 20.0;
  /// Optional HU window of the organ: voxels (smoothed) outside it are background.
  double HuMinimum = -std::numeric_limits<double>::infinity();
  double HuMaximum = std::numeric_limits<double>::infinity();
  /// Optional ROI; without one the seeds' bounding box grown by DefaultRoiMargin.
  bool HasRoi = false;
  RasBox Roi;
  double DefaultRoiMargin = 40.0;
  /// Gaussian pre-smoothing (standard deviation, mm) against low-dose noise.
  double SmoothingSigma = 2.0;
  /// Background HU rule: smoothed HU below (fat, air) or above (bone, contrast
  /// in bowel) these are background seeds; -inf / +inf switch a rule off.
  /// Fat is about -100 HU: -80 keeps the smoothed fat around a kidney out
  /// even in low-dose CT, and no soft-tissue organ comes near it.
  double BackgroundBelowHu = -80.0;
  double BackgroundAboveHu = 300.0;
  /// A seed in a voxel below this HU is "in air" and refused.
  double AirHu = -400.0;

  // Random walker: edge weight exp(-(dHU / EdgeScaleHu)^2) + 1e-6.
  double EdgeScaleHu = 12.0;
  /// Weight of the intensity prior (Grady, "Multilabel random walker image
  /// segmentation using prior models", CVPR 2005): each voxel is also drawn
  /// towards foreground by the likelihood of its smoothed HU under a Gaussian
  /// fitted to the seed regions, and towards background by one minus it.
  /// 0 switches it off; it counters the random walk's shrinking from small seeds.
  double PriorWeight = 0.005;
  double SolverTolerance = 1e-4;
  int SolverMaximumIterations = 1500;

  // Level set: speed 1 / (1 + (|grad HU| * voxel / LevelSetEdgeScaleHu)^2),
  // 0 on background; the fast-marching front stops at InitialFrontTime (mm at
  // unit speed). The contour does not settle on weak edges, so the iteration
  // count is part of the method (150 on the sample CT's kidneys).
  double LevelSetEdgeScaleHu = 8.0;
  double InitialFrontTime = 8.0;
  double PropagationScaling = 1.0;
  double CurvatureScaling = 0.5;
  double AdvectionScaling = 1.0;
  int LevelSetIterations = 150;

  ProgressCallback Progress;
};

/// Documented defaults for an organ and a CT phase (see Documentation/Segmentation.md).
/// organ: "kidney" or "liver"; contrast: true for a portal-venous phase CT.
/// Throws std::invalid_argument for another organ.
SeededSegmentationOptions SegmentationPreset(const std::string& organ, bool contrast);

struct SeededSegmentationResult
{
  /// Unsigned char, 1 inside, 0 elsewhere, on the input grid (same dimensions).
  vtkSmartPointer<vtkImageData> LabelMap;
  long long VoxelCount = 0;
  double VolumeMl = 0.0;
  std::array<int, 6> RoiExtent{ { 0, -1, 0, -1, 0, -1 } }; ///< IJK, inclusive
  long long RoiVoxels = 0;
  int Iterations = 0;       ///< CG iterations (random walker) or level-set iterations
  double Residual = 0.0;    ///< relative CG residual (random walker) or RMS change (level set)
};

/// Segments the organ. Throws std::invalid_argument for bad input (no image,
/// a 2D image, no foreground seed, a seed outside the volume or the ROI, a
/// seed in air, an empty ROI, bad options; the message names the value) and
/// std::runtime_error when the result is empty.
SeededSegmentationResult SegmentFromSeeds(vtkImageData* ct, const Eigen::Matrix4d& ijkToRas,
  const SeededSegmentationOptions& options);

/// IJK (continuous) of a RAS point.
Eigen::Vector3d RasToIjk(const Eigen::Matrix4d& ijkToRas, const Eigen::Vector3d& ras);
/// RAS of a (continuous) IJK index.
Eigen::Vector3d IjkToRas(const Eigen::Matrix4d& ijkToRas, const Eigen::Vector3d& ijk);
/// Voxel volume (mm^3) of the grid.
double VoxelVolume(const Eigen::Matrix4d& ijkToRas);
/// Throws std::invalid_argument unless the image is 3D (every dimension > 1),
/// single-component and the matrix finite and invertible.
void RequireVolumeImage(vtkImageData* image, const Eigen::Matrix4d& ijkToRas, const std::string& what);

} // namespace lapnav::segmentation

#endif
