// vtkSlicerOverlayLogic: the scene drawn over laparoscope video, the logic of
// the Overlay module (no Qt). Visible model nodes are drawn with their display
// node's colour and opacity (point clouds as points, never hiding targets);
// markups control points are drawn as targets, or as fiducials (crosses) when
// the markups node's name contains "fiducial"; targets hidden behind a model
// are drawn hollow. Every node is taken to world (RAS) through its transform
// hierarchy; the camera pose is CameraToWorld with the camera in OpenCV axes
// (x right, y down, z forward, mm). Algorithms: Logic/Projection (Overlay.h).
#ifndef vtkSlicerOverlayLogic_h
#define vtkSlicerOverlayLogic_h

#include "Overlay.h"

#include <vtkObject.h>

#include <Eigen/Core>

#include <string>
#include <vector>

class vtkMRMLScene;

class vtkSlicerOverlayLogic : public vtkObject
{
public:
  static vtkSlicerOverlayLogic* New();
  vtkTypeMacro(vtkSlicerOverlayLogic, vtkObject);
  void PrintSelf(ostream& os, vtkIndent indent) override;

  struct Options
  {
    lapnav::projection::OverlayOptions Overlay; ///< camera, distortion, marker style
    /// Node IDs to draw; empty draws every visible model and markups node.
    std::vector<std::string> NodeIDs;
    /// When >= 0, replaces every model's opacity.
    double Opacity = -1.0;
  };

  struct MarkerReport
  {
    std::string NodeName;
    std::string Label;
    bool Fiducial = false;
    lapnav::projection::MarkerState State;
  };
  struct Result
  {
    lapnav::projection::OverlayResult Overlay;
    std::vector<std::string> ModelNames; ///< in drawing order
    std::vector<MarkerReport> Markers;
  };

  /// Draws `scene` over `frame`. Throws std::invalid_argument for a
  /// non-rigid camera pose, an unknown node ID or nothing to draw, and the
  /// errors of lapnav::projection::RenderOverlay (no display, bad frame).
  Result RenderOverlay(vtkMRMLScene* scene, const lapnav::reconstruction::Image& frame,
    const Eigen::Matrix4d& cameraToWorld, const Options& options);

  /// Every frame of a video file (or at most `maxFrames` of them), drawn and
  /// written with lapnav::projection::WriteVideo; fires ProgressEvent with
  /// the fraction done. Returns the files written.
  std::vector<std::string> RenderOverlayVideo(vtkMRMLScene* scene, const std::string& videoPath,
    const Eigen::Matrix4d& cameraToWorld, const Options& options, const std::string& outputPath, int maxFrames = 10000);

protected:
  vtkSlicerOverlayLogic() = default;
  ~vtkSlicerOverlayLogic() override = default;

private:
  vtkSlicerOverlayLogic(const vtkSlicerOverlayLogic&) = delete;
  void operator=(const vtkSlicerOverlayLogic&) = delete;
};

#endif
