#include "SyntheticStereo.h"

#include "Overlay.h"

#include <vtkFloatArray.h>
#include <vtkImageData.h>
#include <vtkPointData.h>
#include <vtkPolyData.h>
#include <vtkPolyDataReader.h>

#include <Eigen/Geometry>

#include <cmath>
#include <random>
#include <stdexcept>
#include <vector>

namespace lapnavtest
{
lapnav::calibration::StereoCalibration MakeRig(int width, int height, double focal, double baseline)
{
  lapnav::calibration::StereoCalibration rig;
  for (lapnav::calibration::CameraModel* c : { &rig.Left, &rig.Right })
  {
    c->Intrinsics << focal, 0.0, 0.5 * width - 3.25, 0.0, focal * 1.002, 0.5 * height + 2.75, 0.0, 0.0, 1.0;
    c->Width = width;
    c->Height = height;
  }
  rig.LeftToRight = Eigen::Matrix4d::Identity();
  rig.LeftToRight(0, 3) = -baseline;
  return rig;
}

vtkSmartPointer<vtkImageData> MakeNoiseTexture(int size, unsigned seed)
{
  std::mt19937 random(seed);
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  // Sum of a few octaves of smoothed noise: texture at several scales, as
  // tissue has, so that the matcher has detail at every block size.
  std::vector<double> value(static_cast<std::size_t>(size) * size * 3, 0.0);
  for (int octave = 1; octave <= 4; ++octave)
  {
    const int cells = 4 << (octave * 2 - 2 > 6 ? 6 : octave * 2 - 2);
    std::vector<double> grid(static_cast<std::size_t>(cells + 1) * (cells + 1) * 3);
    for (double& g : grid)
    {
      g = uniform(random);
    }
    for (int y = 0; y < size; ++y)
    {
      for (int x = 0; x < size; ++x)
      {
        const double gx = static_cast<double>(x) * cells / size;
        const double gy = static_cast<double>(y) * cells / size;
        const int ix = static_cast<int>(gx);
        const int iy = static_cast<int>(gy);
        const double fx = gx - ix;
        const double fy = gy - iy;
        for (int c = 0; c < 3; ++c)
        {
          auto at = [&](int i, int j) { return grid[(static_cast<std::size_t>(j) * (cells + 1) + i) * 3 + c]; };
          const double v = (1 - fx) * (1 - fy) * at(ix, iy) + fx * (1 - fy) * at(ix + 1, iy) +
            (1 - fx) * fy * at(ix, iy + 1) + fx * fy * at(ix + 1, iy + 1);
          value[(static_cast<std::size_t>(y) * size + x) * 3 + c] += v / 4.0;
        }
      }
    }
  }
  auto image = vtkSmartPointer<vtkImageData>::New();
  image->SetDimensions(size, size, 1);
  image->AllocateScalars(VTK_UNSIGNED_CHAR, 3);
  auto* p = static_cast<unsigned char*>(image->GetScalarPointer());
  for (std::size_t i = 0; i < value.size(); ++i)
  {
    // Stretch the contrast: sums of noise cluster around the middle.
    const double v = 0.5 + 2.2 * (value[i] - 0.5);
    p[i] = static_cast<unsigned char>(std::lround(255.0 * std::min(1.0, std::max(0.0, v))));
  }
  return image;
}

vtkSmartPointer<vtkPolyData> WithPlanarTextureCoordinates(vtkPolyData* surface, double period,
  const Eigen::Matrix4d& projector)
{
  auto out = vtkSmartPointer<vtkPolyData>::New();
  out->DeepCopy(surface);
  vtkNew<vtkFloatArray> tcoords;
  tcoords->SetNumberOfComponents(2);
  tcoords->SetName("TextureCoordinates");
  for (vtkIdType i = 0; i < out->GetNumberOfPoints(); ++i)
  {
    const double* q = out->GetPoint(i);
    const Eigen::Vector3d p =
      projector.topLeftCorner<3, 3>() * Eigen::Vector3d(q[0], q[1], q[2]) + projector.topRightCorner<3, 1>();
    tcoords->InsertNextTuple2(p.x() / period, p.y() / period);
  }
  out->GetPointData()->SetTCoords(tcoords);
  return out;
}

vtkSmartPointer<vtkPolyData> ReadSurface(const std::string& path)
{
  vtkNew<vtkPolyDataReader> reader;
  reader->SetFileName(path.c_str());
  reader->Update();
  if (!reader->GetOutput() || reader->GetOutput()->GetNumberOfPoints() == 0)
  {
    throw std::runtime_error("cannot read the surface " + path);
  }
  auto out = vtkSmartPointer<vtkPolyData>::New();
  out->DeepCopy(reader->GetOutput());
  return out;
}

Eigen::Matrix4d PoseInFront(vtkPolyData* surface, double depth, double degrees)
{
  double bounds[6];
  surface->GetBounds(bounds);
  const Eigen::Vector3d centre(0.5 * (bounds[0] + bounds[1]), 0.5 * (bounds[2] + bounds[3]),
    0.5 * (bounds[4] + bounds[5]));
  const Eigen::Matrix3d r =
    Eigen::AngleAxisd(degrees * M_PI / 180.0, Eigen::Vector3d(1.0, 1.0, 0.0).normalized()).toRotationMatrix();
  Eigen::Matrix4d pose = Eigen::Matrix4d::Identity();
  pose.topLeftCorner<3, 3>() = r;
  pose.topRightCorner<3, 1>() = Eigen::Vector3d(0.0, 0.0, depth) - r * centre;
  return pose;
}

StereoViews RenderStereo(vtkPolyData* texturedSurface, vtkImageData* texture, const Eigen::Matrix4d& modelToLeft,
  const lapnav::calibration::StereoCalibration& rig)
{
  lapnav::projection::OverlaySurface s;
  s.Surface = texturedSurface;
  s.Texture = texture;
  s.ModelToCamera = modelToLeft;
  StereoViews views;
  views.Left = lapnav::projection::RenderCameraView({ s }, rig.Left, rig.Left.Width, rig.Left.Height);
  views.LeftMask = lapnav::projection::RenderSurfaceMask(s, rig.Left, rig.Left.Width, rig.Left.Height);
  // The organ mask: pixels at least half covered.
  for (std::uint8_t& m : views.LeftMask.Pixels)
  {
    m = m >= 128 ? 255 : 0;
  }
  s.ModelToCamera = rig.LeftToRight * modelToLeft;
  views.Right = lapnav::projection::RenderCameraView({ s }, rig.Right, rig.Right.Width, rig.Right.Height);
  return views;
}
} // namespace lapnavtest
