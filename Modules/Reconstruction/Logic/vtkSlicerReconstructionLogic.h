// vtkSlicerReconstructionLogic: the Reconstruction module's scene-level logic
// (no Qt). Several tracked stereo pairs of a laparoscope are reconstructed
// (Logic/Reconstruction: rectification, SGBM, ray-midpoint triangulation),
// each patch placed in tracker coordinates through its camera pose and the
// hand-eye calibration, the patches composited and filtered once (voxel grid,
// statistical outliers, optional local-plane projection) into a point-cloud
// node with the video colours: the liver paper's intra-operative surface
// (Thompson et al., SPIE Medical Imaging 2015, section 2.3), including its
// rule that only frames with tracking within 20 ms are used.
#ifndef vtkSlicerReconstructionLogic_h
#define vtkSlicerReconstructionLogic_h

#include "PointCloudFilters.h"
#include "StereoReconstruction.h"

#include <vtkObject.h>

#include <Eigen/Core>

#include <cstddef>
#include <limits>
#include <string>
#include <vector>

class vtkMRMLPointCloudNode;
class vtkMRMLScene;

class vtkSlicerReconstructionLogic : public vtkObject
{
public:
  static vtkSlicerReconstructionLogic* New();
  vtkTypeMacro(vtkSlicerReconstructionLogic, vtkObject);
  void PrintSelf(ostream& os, vtkIndent indent) override;

  /// One stereo pair of the laparoscope.
  struct Frame
  {
    std::string Name; ///< for reports and errors ("frame 3", a file name)
    lapnav::reconstruction::Image Left;
    lapnav::reconstruction::Image Right;
    lapnav::reconstruction::Image Mask; ///< empty: every pixel
    /// MarkerToTracker of the tracked scope at this frame (CameraToTracker
    /// when Options::CameraToMarker is the identity). Ignored when the options
    /// give tracked poses or a camera transform node.
    Eigen::Matrix4d Pose = Eigen::Matrix4d::Identity();
    /// Acquisition time, seconds; needed only with Options::TrackedPoses.
    double Time = std::numeric_limits<double>::quiet_NaN();
  };

  struct Options
  {
    lapnav::reconstruction::ReconstructionOptions Reconstruction; ///< its Progress is not used
    lapnav::reconstruction::CloudFilterOptions Filter;
    /// The hand-eye calibration: CameraToTracker = MarkerToTracker * CameraToMarker.
    Eigen::Matrix4d CameraToMarker = Eigen::Matrix4d::Identity();
    /// A tracked sequence of MarkerToTracker poses: each frame takes the pose
    /// nearest its Time, and is skipped when that is further than
    /// TrackingTolerance seconds away.
    std::vector<lapnav::reconstruction::TimedPose> TrackedPoses;
    double TrackingTolerance = 0.020;
    /// A linear transform node of the scene whose transform to world is the
    /// MarkerToTracker of every frame (a camera held still, or a live node).
    std::string CameraTransformNodeID;
    /// Name of a new output node.
    std::string OutputName = "Reconstruction";
  };

  struct FrameReport
  {
    std::string Name;
    bool Used = false;
    std::string Skipped; ///< why it was not used ("no tracking within 20 ms: nearest 30.0 ms")
    double TrackingGap = std::numeric_limits<double>::quiet_NaN(); ///< seconds to the pose used or nearest
    int MaskPixels = 0;
    int ValidDisparities = 0;
    std::size_t Points = 0; ///< in the depth limits, before filtering
    double MedianDepth = 0.0;
    /// The pose the patch was placed with (identity for a skipped frame).
    Eigen::Matrix4d CameraToTracker = Eigen::Matrix4d::Identity();
  };

  struct Result
  {
    vtkMRMLPointCloudNode* Node = nullptr; ///< owned by the scene
    std::vector<FrameReport> Frames;
    int UsedFrames = 0;
    int SkippedFrames = 0;
    std::size_t CompositePoints = 0; ///< all used patches together, before filtering
    std::size_t FilteredPoints = 0;
    double RectifiedFocal = 0.0; ///< pixels, of the first frame's rectification
    double Baseline = 0.0;       ///< mm
  };

  /// Reconstructs, composites and filters `frames` into `output` (replacing
  /// its points and colours), or into a new point-cloud node added to the
  /// scene when `output` is null. Fires vtkCommand::ProgressEvent with the
  /// fraction done (a double*). Everything is computed before the scene is
  /// touched: on any error the scene is unchanged. Throws
  /// std::invalid_argument for a null scene, no frames, an output node or a
  /// camera transform node not in the scene, a non-rigid pose, a frame
  /// without a time when tracked poses are given, and the reconstruction's
  /// own errors prefixed with the frame's name ("frame 2: stereo image sizes
  /// differ ..."); std::runtime_error when every frame was skipped or no
  /// point is left after filtering.
  Result Reconstruct(vtkMRMLScene* scene, const lapnav::calibration::StereoCalibration& calibration,
    const std::vector<Frame>& frames, const Options& options, vtkMRMLPointCloudNode* output = nullptr);

protected:
  vtkSlicerReconstructionLogic() = default;
  ~vtkSlicerReconstructionLogic() override = default;

private:
  vtkSlicerReconstructionLogic(const vtkSlicerReconstructionLogic&) = delete;
  void operator=(const vtkSlicerReconstructionLogic&) = delete;
};

#endif
