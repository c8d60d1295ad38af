// Synthetic ground truth for the reconstruction tests and the benchmark: a
// surface model with a random texture rendered by a known stereo rig through
// the overlay's camera model (CameraRendering.h), so every reconstructed
// point has a true surface to be compared with.
#ifndef lapnav_reconstruction_SyntheticStereo_h
#define lapnav_reconstruction_SyntheticStereo_h

#include "CameraModel.h"
#include "ImageIO.h"

#include <vtkSmartPointer.h>

#include <Eigen/Core>

#include <string>

class vtkImageData;
class vtkPolyData;

namespace lapnavtest
{
/// A rig like a stereo laparoscope: both cameras f pixels, principal point
/// near the centre, the right camera `baseline` mm to the right.
lapnav::calibration::StereoCalibration MakeRig(int width, int height, double focal, double baseline);

/// A smooth random RGB texture (blobs a few texels across), fixed seed.
vtkSmartPointer<vtkImageData> MakeNoiseTexture(int size, unsigned seed);

/// A copy of `surface` with texture coordinates (x, y) / `period` (mm) of
/// each point mapped by `projector` (a model-to-camera pose): the texture is
/// projected along that camera's axis, so it is not stretched in its view.
vtkSmartPointer<vtkPolyData> WithPlanarTextureCoordinates(vtkPolyData* surface, double period,
  const Eigen::Matrix4d& projector = Eigen::Matrix4d::Identity());

/// Reads a legacy .vtk surface (throws std::runtime_error when it cannot).
vtkSmartPointer<vtkPolyData> ReadSurface(const std::string& path);

/// A pose that puts the surface's centre `depth` mm in front of the camera,
/// rotated by `degrees` about the axis (1, 1, 0).
Eigen::Matrix4d PoseInFront(vtkPolyData* surface, double depth, double degrees);

struct StereoViews
{
  lapnav::reconstruction::Image Left;
  lapnav::reconstruction::Image Right;
  lapnav::reconstruction::Image LeftMask; ///< where the surface covers the left image
};
/// Renders the textured surface at `modelToLeft` in both cameras.
StereoViews RenderStereo(vtkPolyData* texturedSurface, vtkImageData* texture, const Eigen::Matrix4d& modelToLeft,
  const lapnav::calibration::StereoCalibration& rig);
} // namespace lapnavtest

#endif
