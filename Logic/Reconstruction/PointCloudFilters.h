// Placing stereo patches in tracker coordinates and cleaning the composite,
// as the liver paper does (Thompson et al. 2015, section 2.3): each patch
// through the tracked camera pose and the hand-eye calibration (Tsai and
// Lenz 1989), several patches composited, a voxel-grid averaging filter (one
// mean point per occupied voxel, as PCL's VoxelGrid), statistical outlier
// removal (Rusu et al., Robotics and Autonomous Systems 2008) and a projection
// of each point onto the plane fitted to its neighbours (first-order moving
// least squares, Alexa et al., IEEE TVCG 2003).
#ifndef lapnav_reconstruction_PointCloudFilters_h
#define lapnav_reconstruction_PointCloudFilters_h

#include "StereoReconstruction.h"

#include <optional>

namespace lapnav
{
namespace reconstruction
{
/// Points with optional colours (empty, or one per point).
struct ColouredPoints
{
  Points Positions;
  Colours PointColours;
};

/// Throws std::invalid_argument naming `what` for non-finite points or a
/// colour count that is neither 0 nor the point count.
void RequireValidCloud(const ColouredPoints& cloud, const std::string& what);

/// A patch's points as a cloud.
ColouredPoints ToCloud(const StereoPatch& patch);
/// The same, taking the patch's points and colours instead of copying them.
ColouredPoints ToCloud(StereoPatch&& patch);

/// CameraToTracker = MarkerToTracker * CameraToMarker (the hand-eye result).
Eigen::Matrix4d CameraToTracker(const Eigen::Matrix4d& markerToTracker, const Eigen::Matrix4d& cameraToMarker);
/// The cloud mapped by a rigid 4x4 (checked to be rigid).
ColouredPoints TransformCloud(const ColouredPoints& cloud, const Eigen::Matrix4d& transform);
/// All clouds concatenated (colours kept only when every cloud has them).
ColouredPoints Composite(const std::vector<ColouredPoints>& clouds);

/// One mean point (and mean colour) per occupied cubic voxel of `voxelSize`
/// mm, voxels aligned with the cloud's minimum corner. Throws
/// std::invalid_argument for a voxel size <= 0 or one that would make more
/// than 2^62 voxels along the bounding box.
ColouredPoints VoxelGridFilter(const ColouredPoints& cloud, double voxelSize);

/// How the k nearest neighbours are found. Both give the same neighbours (up
/// to ties at equal distance): the grid visits the cells around a point shell
/// by shell until the k-th distance is inside the searched block, and hands the
/// rare point that needs more than two shells (an isolated outlier) to the tree.
enum class NeighbourSearch
{
  Grid,  ///< uniform hash grid, cell size from the point density (fast on surface patches)
  KdTree ///< registration::PointLocator (the reference)
};

struct OutlierOptions
{
  int Neighbours = 16;          ///< k of the mean k-nearest-neighbour distance
  double StandardDeviations = 2.0; ///< keep mean distance <= mu + this * sigma
  NeighbourSearch Search = NeighbourSearch::Grid;
  int Threads = 0; ///< worker threads for the neighbour search; 0: the hardware's, 1: none
};
/// Drops points whose mean distance to their k nearest neighbours exceeds the
/// global mean by more than StandardDeviations standard deviations. `kept`
/// receives 1 per kept input point. The result does not depend on Search or
/// Threads.
ColouredPoints RemoveStatisticalOutliers(const ColouredPoints& cloud, const OutlierOptions& options = {},
  std::vector<unsigned char>* kept = nullptr);

/// Projects each point onto the least-squares plane of its `neighbours`
/// nearest neighbours (itself included).
ColouredPoints ProjectOntoLocalPlanes(const ColouredPoints& cloud, int neighbours = 20);

struct CloudFilterOptions
{
  double VoxelSize = 1.0; ///< mm; 0 skips the voxel grid
  bool RemoveOutliers = true;
  OutlierOptions Outliers;
  int SmoothingNeighbours = 0; ///< 0 skips the local-plane projection
};
/// Voxel grid, then outlier removal on the voxel means, then the optional
/// smoothing. The voxel grid first is what makes 10 pairs/s possible: it cuts a
/// 720x576 patch's ~400 000 points 10-50 fold before the neighbour search, and
/// an outlier (a mismatched disparity) stays an isolated voxel mean, so it is
/// still removed (Documentation/Reconstruction.md compares the two orders).
ColouredPoints FilterCloud(const ColouredPoints& cloud, const CloudFilterOptions& options);

/// A tracked camera (marker) pose with its time stamp, seconds.
struct TimedPose
{
  double Time = 0.0;
  Eigen::Matrix4d MarkerToTracker = Eigen::Matrix4d::Identity();
};
/// The pose nearest in time to `frameTime` when it lies within `tolerance`
/// seconds (the liver paper's 20 ms), else nothing: frames whose tracking is
/// too far away are not used. Throws std::invalid_argument for a negative or
/// non-finite tolerance or time.
std::optional<TimedPose> PoseForFrame(const std::vector<TimedPose>& poses, double frameTime, double tolerance = 0.020);
} // namespace reconstruction
} // namespace lapnav

#endif
