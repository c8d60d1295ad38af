// The augmented-reality overlay: surface models, targets and fiducials drawn
// over a laparoscope video frame through one camera model (CameraModel.h),
// as in the liver paper (Thompson et al., SPIE 2015, section 2.6). Models are
// rendered off-screen by VTK with OpenCV's pinhole projection
// (CameraRendering.h), then lens distortion is applied to the rendered layer
// with the camera's own model (each output pixel looks up its undistorted
// position), so the video frame is left exactly as recorded. Targets hidden
// behind an occluding surface (a ray from the camera centre meets it first)
// are drawn hollow, visible ones filled.
#ifndef lapnav_projection_Overlay_h
#define lapnav_projection_Overlay_h

#include "CameraModel.h"
#include "ImageIO.h"

#include <Eigen/Core>

#include <array>
#include <string>
#include <vector>

class vtkImageData;
class vtkPolyData;

namespace lapnav
{
namespace projection
{
using Image = reconstruction::Image;
using Colour = std::array<double, 3>; ///< RGB in [0, 1]

struct OverlaySurface
{
  vtkPolyData* Surface = nullptr; ///< triangles (or points) in model coordinates
  Eigen::Matrix4d ModelToCamera = Eigen::Matrix4d::Identity();
  Colour SurfaceColour{ { 0.9, 0.6, 0.5 } };
  double Opacity = 0.5; ///< of the filled surface over the video, [0, 1]
  bool Outline = true;  ///< draw its silhouette at full opacity
  bool Occludes = true; ///< hides targets behind it
  std::string Name;
  /// RenderCameraView only: an RGB texture (the surface needs texture
  /// coordinates), drawn unlit so both cameras of a stereo rig see the same
  /// colour at the same surface point.
  vtkImageData* Texture = nullptr;
};

enum class MarkerKind
{
  Target,  ///< a circle
  Fiducial ///< a cross
};

struct OverlayMarker
{
  Eigen::Vector3d PositionInCamera = Eigen::Vector3d::Zero(); ///< mm, OpenCV camera axes
  std::string Label;
  Colour MarkerColour{ { 1.0, 1.0, 0.0 } };
  MarkerKind Kind = MarkerKind::Target;
};

struct OverlayOptions
{
  calibration::CameraModel Camera;
  /// Apply the camera's lens distortion to the rendered layer (off when the
  /// frame has already been undistorted).
  bool ApplyDistortion = true;
  int OutlineWidth = 2; ///< pixels
  int MarkerRadius = 8; ///< pixels
  bool DrawLabels = true;
  /// A target counts as hidden when a surface lies more than this (mm)
  /// in front of it along the ray from the camera.
  double VisibilityTolerance = 0.5;
};

struct MarkerState
{
  Eigen::Vector2d Pixel = Eigen::Vector2d::Zero(); ///< distorted pixel, NaN behind the camera
  bool InImage = false;
  bool Visible = false; ///< not hidden behind an occluding surface
};

struct OverlayResult
{
  Image Picture; ///< RGB, the frame's size
  std::vector<MarkerState> Markers;
  /// Per surface, the covered pixels of the overlay (for tests and reports).
  std::vector<int> CoveredPixels;
};

/// Draws `surfaces` and `markers` over `frame` (grey frames are drawn on as
/// RGB). Needs an X display (lapnav::pictures::OffScreenRenderingAvailable);
/// throws std::runtime_error naming the reason without one, and
/// std::invalid_argument for an empty frame, a frame whose size differs from
/// the camera's known size, a surface without points or a bad opacity.
OverlayResult RenderOverlay(const Image& frame, const std::vector<OverlaySurface>& surfaces,
  const std::vector<OverlayMarker>& markers, const OverlayOptions& options);

/// Whether each point (camera coordinates) is seen from the camera centre,
/// i.e. no triangle of `occluders` (camera coordinates) lies more than
/// `tolerance` mm in front of it along the line of sight.
std::vector<bool> PointsVisibleFromCamera(const std::vector<Eigen::Vector3d>& pointsInCamera,
  const std::vector<OverlaySurface>& occluders, double tolerance = 0.5);

/// The coverage of a surface rendered alone (anti-aliased, 0 to 255: the
/// fraction of each pixel it covers), without distortion. Needs an X display.
Image RenderSurfaceMask(const OverlaySurface& surface, const calibration::CameraModel& camera, int width, int height);

/// The surfaces as the camera sees them (all together, depth-tested) over a
/// plain background, without lens distortion: synthetic video for tests and
/// demonstrations. Needs an X display.
Image RenderCameraView(const std::vector<OverlaySurface>& surfaces, const calibration::CameraModel& camera, int width,
  int height, const Colour& background = { { 0.0, 0.0, 0.0 } });

/// The frames of a video file (OpenCV VideoCapture), RGB, at most
/// `maxFrames`. Throws std::runtime_error "cannot read video" naming the file.
std::vector<Image> ReadVideoFrames(const std::string& path, int maxFrames = 10000);

/// Writes a sequence of frames as a Motion-JPEG .avi (OpenCV VideoWriter);
/// when that writer is unavailable, or `path` does not end in .avi, as
/// numbered PNGs `<stem>_00000.png` beside it. Returns the files written.
std::vector<std::string> WriteVideo(const std::vector<Image>& frames, const std::string& path, double framesPerSecond);
} // namespace projection
} // namespace lapnav

#endif
