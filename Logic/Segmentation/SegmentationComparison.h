// Comparing a segmentation with a reference label on the same voxel grid:
// Dice's overlap (Dice, Ecology 1945), the 95th-percentile Hausdorff distance
// and the mean (average symmetric) surface distance between the two labels'
// boundary voxels, as the medical segmentation decathlon and KiTS report them
// (Maier-Hein et al., "Metrics reloaded", Nat. Methods 2024); and the
// reproducible rule for test seed clicks: the label's voxels deepest inside
// it by the Euclidean distance transform.
#ifndef LapNavSegmentationComparison_h
#define LapNavSegmentationComparison_h

#include <Eigen/Core>

#include <vector>

class vtkImageData;

namespace lapnav::segmentation
{

struct SegmentationComparison
{
  double Dice = 0.0;
  double HausdorffDistance95 = 0.0; ///< mm: max of the two directed 95th percentiles
  double MeanSurfaceDistance = 0.0; ///< mm: mean over both boundaries' voxels
  long long TestVoxels = 0;
  long long ReferenceVoxels = 0;
  long long CommonVoxels = 0;
};

/// Compares the voxels of `test` equal to `testLabel` with those of
/// `reference` equal to `referenceLabel`. Both images must have the same
/// dimensions (the same grid, placed by `ijkToRas`). Throws
/// std::invalid_argument for different grids or an empty label.
SegmentationComparison CompareSegmentations(vtkImageData* test, int testLabel, vtkImageData* reference,
  int referenceLabel, const Eigen::Matrix4d& ijkToRas);

/// Seed clicks by rule: the first is the voxel of `label` farthest (mm) from
/// the label's outside; each next one the farthest among the voxels at least
/// `minimumSeparation` mm from every seed so far (ties: lowest voxel index).
/// Returns RAS positions of voxel centres; fewer than `count` when no voxel
/// is left. Throws std::invalid_argument for an empty label.
std::vector<Eigen::Vector3d> InteriorSeedPoints(vtkImageData* labelMap, int label, const Eigen::Matrix4d& ijkToRas,
  int count, double minimumSeparation);

} // namespace lapnav::segmentation

#endif
