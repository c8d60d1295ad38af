// Landmarks placed by pivoting: the stylus tip rests on a point while the
// shaft rotates about it. A window where the tip stays within a tolerance
// while the stylus turns by more than an angle marks a landmark, in the idea
// of PLUS's fCal landmark detection (vtkPlusLandmarkDetectionAlgo: tip still,
// shaft moving) and SlicerIGT's pivot-based placement.
// Also: the PLUS device-set configuration fields these need (tip calibration
// as a CoordinateDefinitions transform, phantom landmarks).
#ifndef lapnav_tracking_PivotLandmarks_h
#define lapnav_tracking_PivotLandmarks_h

#include "TrackedToolSource.h"

#include <Eigen/Core>

#include <string>
#include <vector>

namespace lapnav
{
namespace tracking
{
struct PivotLandmarkOptions
{
  double WindowDuration = 1.0;     ///< seconds a pivot must last (PLUS: DetectionTime 1 s)
  double TipTolerance = 1.5;       ///< mm, largest tip distance from the window's mean (PLUS: 1.5 mm)
  double MinimumRotation = 10.0;   ///< degrees the stylus turns within the window
  double MinimumSeparation = 5.0;  ///< mm; closer detections are one landmark
};

struct PivotLandmark
{
  Eigen::Vector3d Position = Eigen::Vector3d::Zero(); ///< mean tip, reference frame
  double StartTime = 0.0;
  double EndTime = 0.0;
  std::size_t SampleCount = 0;
  double RotationDegrees = 0.0; ///< largest rotation seen from the segment's first pose
  double TipRms = 0.0;          ///< mm, tip scatter about Position
};

/// `stylusToReference`: poses in time order (invalid ones break windows);
/// `tipOffset`: the tip in stylus coordinates. Throws std::invalid_argument
/// for non-positive options, a non-finite offset or time stamps that decrease.
std::vector<PivotLandmark> DetectPivotLandmarks(const std::vector<ToolPose>& stylusToReference,
  const Eigen::Vector3d& tipOffset, const PivotLandmarkOptions& options = {});

/// Per frame inverse(referenceToTracker) * stylusToTracker, valid where both
/// are. Throws std::invalid_argument for different lengths.
std::vector<ToolPose> RelativePoses(
  const std::vector<ToolPose>& stylusToTracker, const std::vector<ToolPose>& referenceToTracker,
  const std::string& name = "StylusToReference");

struct NamedPoint
{
  std::string Name;
  Eigen::Vector3d Position = Eigen::Vector3d::Zero();
};

/// The `From`-to-`To` matrix of a PLUS configuration's CoordinateDefinitions
/// (inverted when only `To`-to-`From` is given). Throws std::runtime_error
/// naming the file when it cannot be read or the transform is missing or malformed.
Eigen::Matrix4d ReadPlusCoordinateDefinition(
  const std::string& configurationPath, const std::string& from, const std::string& to);

/// The PhantomDefinition's Landmark elements (Name, Position), in file order.
std::vector<NamedPoint> ReadPlusPhantomLandmarks(const std::string& configurationPath);
} // namespace tracking
} // namespace lapnav

#endif
