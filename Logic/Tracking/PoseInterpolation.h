// Poses between samples and streams matched in time: translation interpolated
// linearly, rotation by quaternion slerp (Shoemake, "Animating rotation with
// quaternion curves", SIGGRAPH 1985); two streams paired by nearest time stamp
// within a tolerance (20 ms as in Thompson et al., SPIE 2015, video/tracking).
#ifndef lapnav_tracking_PoseInterpolation_h
#define lapnav_tracking_PoseInterpolation_h

#include "TrackedToolSource.h"

#include <cstddef>
#include <optional>
#include <vector>

namespace lapnav
{
namespace tracking
{
/// The pose at `time` between `before` and `after` (fraction clamped to [0, 1]);
/// valid only when both are. Throws std::invalid_argument for non-finite input.
ToolPose InterpolatePose(const ToolPose& before, const ToolPose& after, double time);

struct PoseAtTimeOptions
{
  /// No pose when the two valid samples around `time` are further apart than
  /// this (seconds): a tool out of view is not bridged.
  double MaximumGap = 0.5;
  /// Outside the samples, the first/last pose is used up to this far (seconds).
  double ExtrapolationTolerance = 0.0;
};

/// The interpolated pose of a sampled stream (time stamps non-decreasing) at
/// `time`, from the valid samples around it; empty when there are none
/// close enough. Throws std::invalid_argument for a non-finite time.
std::optional<ToolPose> PoseAtTime(
  const std::vector<ToolPose>& samples, double time, const PoseAtTimeOptions& options = {});

struct StreamMatch
{
  std::size_t IndexA = 0;
  std::size_t IndexB = 0;
  double Difference = 0.0; ///< time of B minus time of A, seconds
};

struct SynchronizationResult
{
  std::vector<StreamMatch> Matches; ///< one per matched sample of A, in A's order
  std::size_t UnmatchedA = 0;      ///< samples of A with no B within the tolerance
  double MaximumDifference = 0.0;  ///< largest |difference| among the matches
};

/// For each time in `a`, the nearest time in `b` if within `tolerance`
/// seconds (default 20 ms). Both must be non-decreasing; throws
/// std::invalid_argument naming the first sample out of order, or a
/// negative or non-finite tolerance.
SynchronizationResult SynchronizeStreams(
  const std::vector<double>& a, const std::vector<double>& b, double tolerance = 0.020);
} // namespace tracking
} // namespace lapnav

#endif
