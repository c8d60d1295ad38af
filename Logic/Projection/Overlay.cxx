#include "Overlay.h"

#include "CameraRendering.h"
#include "OffScreenPicture.h"
#include "OpenCVImage.h"

#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include <vtkActor.h>
#include <vtkCamera.h>
#include <vtkFloatArray.h>
#include <vtkIdList.h>
#include <vtkImageData.h>
#include <vtkMatrix4x4.h>
#include <vtkNew.h>
#include <vtkOBBTree.h>
#include <vtkPoints.h>
#include <vtkPolyData.h>
#include <vtkPolyDataMapper.h>
#include <vtkProperty.h>
#include <vtkRenderWindow.h>
#include <vtkRenderer.h>
#include <vtkTexture.h>
#include <vtkTransform.h>
#include <vtkTransformPolyDataFilter.h>
#include <vtkUnsignedCharArray.h>
#include <vtkWindowToImageFilter.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <memory>
#include <stdexcept>

namespace lapnav
{
namespace projection
{
namespace
{
void ToVtk(const Eigen::Matrix4d& m, vtkMatrix4x4* out)
{
  for (int r = 0; r < 4; ++r)
  {
    for (int c = 0; c < 4; ++c)
    {
      out->SetElement(r, c, m(r, c));
    }
  }
}

void RequireSurface(const OverlaySurface& s, std::size_t index)
{
  if (!s.Surface || s.Surface->GetNumberOfPoints() == 0)
  {
    throw std::invalid_argument("overlay surface " + std::to_string(index) + (s.Name.empty() ? "" : " '" + s.Name + "'") +
      " has no points");
  }
  if (!(s.Opacity >= 0.0 && s.Opacity <= 1.0))
  {
    throw std::invalid_argument("overlay surface " + std::to_string(index) + " opacity must be in [0, 1], not " +
      std::to_string(s.Opacity));
  }
  if (!s.ModelToCamera.allFinite())
  {
    throw std::invalid_argument("overlay surface " + std::to_string(index) + " pose is NaN or infinite");
  }
}

/// Renders each surface alone, anti-aliased: its colour premultiplied by its
/// coverage (RGB, rows top down) and the coverage itself in [0, 1] (float),
/// both without lens distortion. Coverage comes from two renders over black
/// and over white backgrounds: over white a pixel gains (1 - coverage) * 255.
struct Layer
{
  cv::Mat Colour;   ///< CV_32FC3, premultiplied, 0..255
  cv::Mat Coverage; ///< CV_32FC1, 0..1
};

cv::Mat Grab(vtkRenderWindow* window, int width, int height)
{
  window->Render();
  vtkNew<vtkWindowToImageFilter> grab;
  grab->SetInput(window);
  grab->ReadFrontBufferOff();
  grab->ShouldRerenderOff();
  grab->SetInputBufferTypeToRGB();
  grab->Update();
  const auto* pixels = static_cast<const unsigned char*>(grab->GetOutput()->GetScalarPointer());
  cv::Mat out(height, width, CV_8UC3);
  for (int y = 0; y < height; ++y)
  {
    // VTK's rows run bottom up.
    const int source = height - 1 - y;
    std::copy(pixels + static_cast<std::size_t>(source) * width * 3,
      pixels + static_cast<std::size_t>(source + 1) * width * 3, out.ptr<unsigned char>(y));
  }
  return out;
}

std::vector<Layer> RenderLayers(const std::vector<OverlaySurface>& surfaces, const calibration::CameraModel& camera,
  int width, int height)
{
  std::vector<Layer> layers;
  if (surfaces.empty())
  {
    return layers;
  }
  vtkSmartPointer<vtkRenderWindow> window = pictures::NewOffScreenWindow(width, height);
  vtkRenderer* renderer = pictures::FirstRenderer(window);
  std::vector<vtkSmartPointer<vtkActor>> actors;
  double bounds[6] = { std::numeric_limits<double>::max(), -std::numeric_limits<double>::max(),
    std::numeric_limits<double>::max(), -std::numeric_limits<double>::max(), std::numeric_limits<double>::max(),
    -std::numeric_limits<double>::max() };
  for (const OverlaySurface& s : surfaces)
  {
    vtkNew<vtkPolyDataMapper> mapper;
    mapper->SetInputData(s.Surface);
    mapper->ScalarVisibilityOff();
    auto actor = vtkSmartPointer<vtkActor>::New();
    actor->SetMapper(mapper);
    actor->GetProperty()->SetColor(s.SurfaceColour[0], s.SurfaceColour[1], s.SurfaceColour[2]);
    actor->GetProperty()->SetAmbient(0.25);
    actor->GetProperty()->SetDiffuse(0.75);
    actor->GetProperty()->SetPointSize(3.0f);
    actor->GetProperty()->BackfaceCullingOff();
    vtkNew<vtkMatrix4x4> m;
    ToVtk(s.ModelToCamera, m);
    actor->SetUserMatrix(m);
    renderer->AddActor(actor);
    actors.push_back(actor);
    const double* b = actor->GetBounds();
    for (int i = 0; i < 3; ++i)
    {
      bounds[2 * i] = std::min(bounds[2 * i], b[2 * i]);
      bounds[2 * i + 1] = std::max(bounds[2 * i + 1], b[2 * i + 1]);
    }
  }
  const Eigen::Vector2d range = ClippingRangeFor(bounds);
  ApplyCameraModel(renderer->GetActiveCamera(), camera, width, height, range[0], range[1]);
  for (std::size_t i = 0; i < surfaces.size(); ++i)
  {
    for (std::size_t j = 0; j < actors.size(); ++j)
    {
      actors[j]->SetVisibility(i == j);
    }
    renderer->SetBackground(0.0, 0.0, 0.0);
    const cv::Mat overBlack = Grab(window, width, height);
    renderer->SetBackground(1.0, 1.0, 1.0);
    const cv::Mat overWhite = Grab(window, width, height);
    Layer layer;
    overBlack.convertTo(layer.Colour, CV_32FC3);
    cv::Mat white;
    overWhite.convertTo(white, CV_32FC3);
    cv::Mat gain;
    cv::cvtColor(white - layer.Colour, gain, cv::COLOR_RGB2GRAY);
    layer.Coverage = 1.0 - gain / 255.0;
    cv::threshold(layer.Coverage, layer.Coverage, 0.0, 0.0, cv::THRESH_TOZERO);
    layers.push_back(layer);
  }
  return layers;
}

bool HasDistortion(const calibration::CameraModel& camera)
{
  return std::any_of(camera.Distortion.begin(), camera.Distortion.end(), [](double d) { return d != 0.0; });
}

/// For every distorted output pixel, where it lies in the ideal image.
void DistortionMaps(const calibration::CameraModel& camera, int width, int height, cv::Mat& mapX, cv::Mat& mapY)
{
  calibration::Pixels grid;
  grid.reserve(static_cast<std::size_t>(width) * height);
  for (int y = 0; y < height; ++y)
  {
    for (int x = 0; x < width; ++x)
    {
      grid.emplace_back(x, y);
    }
  }
  const calibration::Pixels ideal = camera.Undistort(grid);
  mapX.create(height, width, CV_32F);
  mapY.create(height, width, CV_32F);
  for (int y = 0; y < height; ++y)
  {
    for (int x = 0; x < width; ++x)
    {
      const Eigen::Vector2d& p = ideal[static_cast<std::size_t>(y) * width + x];
      mapX.at<float>(y, x) = static_cast<float>(p.x());
      mapY.at<float>(y, x) = static_cast<float>(p.y());
    }
  }
}

cv::Scalar Rgb(const Colour& c, double scale = 1.0)
{
  return cv::Scalar(std::clamp(c[0] * scale, 0.0, 1.0) * 255.0, std::clamp(c[1] * scale, 0.0, 1.0) * 255.0,
    std::clamp(c[2] * scale, 0.0, 1.0) * 255.0);
}
} // namespace

std::vector<bool> PointsVisibleFromCamera(const std::vector<Eigen::Vector3d>& pointsInCamera,
  const std::vector<OverlaySurface>& occluders, double tolerance)
{
  if (!(tolerance >= 0.0))
  {
    throw std::invalid_argument("visibility tolerance must be >= 0 mm, not " + std::to_string(tolerance));
  }
  std::vector<bool> visible(pointsInCamera.size(), true);
  for (std::size_t i = 0; i < occluders.size(); ++i)
  {
    const OverlaySurface& s = occluders[i];
    if (!s.Occludes)
    {
      continue;
    }
    RequireSurface(s, i);
    if (s.Surface->GetNumberOfPolys() == 0)
    {
      continue;
    }
    vtkNew<vtkTransform> transform;
    vtkNew<vtkMatrix4x4> m;
    ToVtk(s.ModelToCamera, m);
    transform->SetMatrix(m);
    vtkNew<vtkTransformPolyDataFilter> moved;
    moved->SetInputData(s.Surface);
    moved->SetTransform(transform);
    moved->Update();
    vtkNew<vtkOBBTree> tree;
    tree->SetDataSet(moved->GetOutput());
    tree->BuildLocator();
    vtkNew<vtkPoints> hits;
    vtkNew<vtkIdList> cells;
    const double origin[3] = { 0.0, 0.0, 0.0 };
    for (std::size_t p = 0; p < pointsInCamera.size(); ++p)
    {
      const Eigen::Vector3d& q = pointsInCamera[p];
      if (!visible[p] || !q.allFinite())
      {
        continue;
      }
      const double length = q.norm();
      if (length <= tolerance)
      {
        continue;
      }
      // Stop short of the point by the tolerance: a target on the surface
      // itself stays visible.
      const Eigen::Vector3d end = q * ((length - tolerance) / length);
      const double to[3] = { end.x(), end.y(), end.z() };
      hits->Reset();
      cells->Reset();
      if (tree->IntersectWithLine(origin, to, hits, cells) != 0 && hits->GetNumberOfPoints() > 0)
      {
        visible[p] = false;
      }
    }
  }
  return visible;
}

Image RenderCameraView(const std::vector<OverlaySurface>& surfaces, const calibration::CameraModel& camera, int width,
  int height, const Colour& background)
{
  camera.Validate();
  if (surfaces.empty())
  {
    throw std::invalid_argument("RenderCameraView: no surface to render");
  }
  vtkSmartPointer<vtkRenderWindow> window = pictures::NewOffScreenWindow(width, height);
  vtkRenderer* renderer = pictures::FirstRenderer(window);
  renderer->SetBackground(background[0], background[1], background[2]);
  double bounds[6] = { std::numeric_limits<double>::max(), -std::numeric_limits<double>::max(),
    std::numeric_limits<double>::max(), -std::numeric_limits<double>::max(), std::numeric_limits<double>::max(),
    -std::numeric_limits<double>::max() };
  for (std::size_t i = 0; i < surfaces.size(); ++i)
  {
    const OverlaySurface& s = surfaces[i];
    RequireSurface(s, i);
    vtkNew<vtkPolyDataMapper> mapper;
    mapper->SetInputData(s.Surface);
    mapper->ScalarVisibilityOff();
    vtkNew<vtkActor> actor;
    actor->SetMapper(mapper);
    actor->GetProperty()->SetColor(s.SurfaceColour[0], s.SurfaceColour[1], s.SurfaceColour[2]);
    if (s.Texture)
    {
      vtkNew<vtkTexture> texture;
      texture->SetInputData(s.Texture);
      texture->InterpolateOn();
      actor->SetTexture(texture);
      actor->GetProperty()->SetColor(1.0, 1.0, 1.0);
      actor->GetProperty()->SetAmbient(1.0);
      actor->GetProperty()->SetDiffuse(0.0);
      actor->GetProperty()->SetSpecular(0.0);
    }
    vtkNew<vtkMatrix4x4> m;
    ToVtk(s.ModelToCamera, m);
    actor->SetUserMatrix(m);
    renderer->AddActor(actor);
    const double* b = actor->GetBounds();
    for (int k = 0; k < 3; ++k)
    {
      bounds[2 * k] = std::min(bounds[2 * k], b[2 * k]);
      bounds[2 * k + 1] = std::max(bounds[2 * k + 1], b[2 * k + 1]);
    }
  }
  const Eigen::Vector2d range = ClippingRangeFor(bounds);
  ApplyCameraModel(renderer->GetActiveCamera(), camera, width, height, range[0], range[1]);
  window->Render();
  vtkNew<vtkWindowToImageFilter> grab;
  grab->SetInput(window);
  grab->ReadFrontBufferOff();
  grab->ShouldRerenderOff();
  grab->SetInputBufferTypeToRGB();
  grab->Update();
  const auto* pixels = static_cast<const unsigned char*>(grab->GetOutput()->GetScalarPointer());
  Image image = reconstruction::MakeImage(width, height, 3);
  for (int y = 0; y < height; ++y)
  {
    const int source = height - 1 - y;
    std::copy(pixels + static_cast<std::size_t>(source) * width * 3,
      pixels + static_cast<std::size_t>(source + 1) * width * 3, image.Row(y));
  }
  return image;
}

Image RenderSurfaceMask(const OverlaySurface& surface, const calibration::CameraModel& camera, int width, int height)
{
  RequireSurface(surface, 0);
  camera.Validate();
  const std::vector<Layer> layers = RenderLayers({ surface }, camera, width, height);
  cv::Mat coverage;
  layers.front().Coverage.convertTo(coverage, CV_8U, 255.0);
  return reconstruction::detail::FromMat(coverage);
}

OverlayResult RenderOverlay(const Image& frame, const std::vector<OverlaySurface>& surfaces,
  const std::vector<OverlayMarker>& markers, const OverlayOptions& options)
{
  reconstruction::RequireValidImage(frame, "video frame");
  const calibration::CameraModel& camera = options.Camera;
  camera.Validate();
  const int width = frame.Width;
  const int height = frame.Height;
  if (camera.Width > 0 && camera.Height > 0 && (camera.Width != width || camera.Height != height))
  {
    throw std::invalid_argument("the video frame is " + std::to_string(width) + "x" + std::to_string(height) +
      " but the camera is calibrated for " + std::to_string(camera.Width) + "x" + std::to_string(camera.Height));
  }
  for (std::size_t i = 0; i < surfaces.size(); ++i)
  {
    RequireSurface(surfaces[i], i);
  }
  if (options.OutlineWidth < 0 || options.OutlineWidth > 50 || options.MarkerRadius < 1 || options.MarkerRadius > 200)
  {
    throw std::invalid_argument("outline width must be 0 to 50 and marker radius 1 to 200 pixels");
  }
  for (std::size_t i = 0; i < markers.size(); ++i)
  {
    if (!markers[i].PositionInCamera.allFinite())
    {
      throw std::invalid_argument("overlay marker " + std::to_string(i) + " '" + markers[i].Label +
        "' is NaN or infinite");
    }
  }

  std::vector<Layer> layers = RenderLayers(surfaces, camera, width, height);
  if (options.ApplyDistortion && HasDistortion(camera) && !layers.empty())
  {
    cv::Mat mapX, mapY;
    DistortionMaps(camera, width, height, mapX, mapY);
    for (Layer& layer : layers)
    {
      cv::Mat colour, coverage;
      cv::remap(layer.Colour, colour, mapX, mapY, cv::INTER_LINEAR, cv::BORDER_CONSTANT, cv::Scalar::all(0));
      cv::remap(layer.Coverage, coverage, mapX, mapY, cv::INTER_LINEAR, cv::BORDER_CONSTANT, cv::Scalar::all(0));
      layer.Colour = colour;
      layer.Coverage = coverage;
    }
  }

  cv::Mat out;
  if (frame.Channels == 1)
  {
    cv::cvtColor(reconstruction::detail::ToMat(frame), out, cv::COLOR_GRAY2RGB);
  }
  else
  {
    out = reconstruction::detail::ToMat(frame).clone();
  }
  OverlayResult result;
  for (std::size_t i = 0; i < layers.size(); ++i)
  {
    const Layer& layer = layers[i];
    const double a = surfaces[i].Opacity;
    const cv::Mat mask = layer.Coverage > 0.5;
    result.CoveredPixels.push_back(cv::countNonZero(mask));
    for (int y = 0; y < height; ++y)
    {
      const float* coverage = layer.Coverage.ptr<float>(y);
      const float* c = layer.Colour.ptr<float>(y);
      unsigned char* o = out.ptr<unsigned char>(y);
      for (int x = 0; x < width; ++x)
      {
        if (coverage[x] > 0.0f)
        {
          // Premultiplied colour: over = c + (1 - coverage) * video, scaled by opacity.
          const double keep = 1.0 - a * std::min(1.0f, coverage[x]);
          for (int k = 0; k < 3; ++k)
          {
            o[3 * x + k] = static_cast<unsigned char>(
              std::clamp(std::lround(keep * o[3 * x + k] + a * c[3 * x + k]), 0L, 255L));
          }
        }
      }
    }
    if (surfaces[i].Outline && options.OutlineWidth > 0)
    {
      cv::Mat inner;
      const int k = 2 * options.OutlineWidth + 1;
      cv::erode(mask, inner, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(k, k)), cv::Point(-1, -1), 1,
        cv::BORDER_CONSTANT, cv::Scalar::all(0));
      const cv::Mat edge = mask & ~inner;
      out.setTo(Rgb(surfaces[i].SurfaceColour), edge);
    }
  }

  std::vector<Eigen::Vector3d> positions;
  for (const OverlayMarker& m : markers)
  {
    positions.push_back(m.PositionInCamera);
  }
  const std::vector<bool> visible = PointsVisibleFromCamera(positions, surfaces, options.VisibilityTolerance);
  const calibration::Pixels pixels = camera.Project(positions);
  const int r = options.MarkerRadius;
  for (std::size_t i = 0; i < markers.size(); ++i)
  {
    MarkerState state;
    state.Pixel = pixels[i];
    state.Visible = visible[i];
    state.InImage = pixels[i].allFinite() && pixels[i].x() >= -0.5 && pixels[i].y() >= -0.5 &&
      pixels[i].x() < width - 0.5 && pixels[i].y() < height - 0.5;
    result.Markers.push_back(state);
    if (!pixels[i].allFinite() || std::abs(pixels[i].x()) > 1e6 || std::abs(pixels[i].y()) > 1e6)
    {
      continue;
    }
    const cv::Point centre(static_cast<int>(std::lround(pixels[i].x())), static_cast<int>(std::lround(pixels[i].y())));
    const cv::Scalar colour = Rgb(markers[i].MarkerColour);
    const cv::Scalar black(0, 0, 0);
    if (markers[i].Kind == MarkerKind::Target)
    {
      if (state.Visible)
      {
        cv::circle(out, centre, r + 1, black, cv::FILLED, cv::LINE_AA);
        cv::circle(out, centre, r, colour, cv::FILLED, cv::LINE_AA);
      }
      else
      {
        // Hidden: a hollow, dashed ring (12 arcs), so it reads as "behind".
        for (int arc = 0; arc < 12; arc += 2)
        {
          cv::ellipse(out, centre, cv::Size(r, r), 0.0, arc * 30.0, arc * 30.0 + 30.0, colour, 2, cv::LINE_AA);
        }
      }
    }
    else
    {
      const int thickness = state.Visible ? 3 : 1;
      cv::line(out, centre - cv::Point(r, 0), centre + cv::Point(r, 0), colour, thickness, cv::LINE_AA);
      cv::line(out, centre - cv::Point(0, r), centre + cv::Point(0, r), colour, thickness, cv::LINE_AA);
    }
    if (options.DrawLabels && !markers[i].Label.empty())
    {
      const std::string text = markers[i].Label + (state.Visible ? "" : " (hidden)");
      const cv::Point at = centre + cv::Point(r + 3, -r);
      cv::putText(out, text, at, cv::FONT_HERSHEY_SIMPLEX, 0.5, black, 3, cv::LINE_AA);
      cv::putText(out, text, at, cv::FONT_HERSHEY_SIMPLEX, 0.5, colour, 1, cv::LINE_AA);
    }
  }
  result.Picture = reconstruction::detail::FromMat(out);
  return result;
}

std::vector<Image> ReadVideoFrames(const std::string& path, int maxFrames)
{
  if (!std::filesystem::is_regular_file(path))
  {
    throw std::runtime_error("cannot read video '" + path + "': file does not exist");
  }
  if (maxFrames < 1)
  {
    throw std::invalid_argument("maximum frame count must be >= 1, not " + std::to_string(maxFrames));
  }
  cv::VideoCapture capture(path);
  if (!capture.isOpened())
  {
    throw std::runtime_error("cannot read video '" + path + "': OpenCV cannot open it");
  }
  std::vector<Image> frames;
  cv::Mat frame;
  while (static_cast<int>(frames.size()) < maxFrames && capture.read(frame) && !frame.empty())
  {
    cv::Mat rgb;
    cv::cvtColor(frame, rgb, frame.channels() == 1 ? cv::COLOR_GRAY2RGB : cv::COLOR_BGR2RGB);
    frames.push_back(reconstruction::detail::FromMat(rgb));
  }
  if (frames.empty())
  {
    throw std::runtime_error("cannot read video '" + path + "': it has no frame");
  }
  return frames;
}

std::vector<std::string> WriteVideo(const std::vector<Image>& frames, const std::string& path, double framesPerSecond)
{
  if (frames.empty())
  {
    throw std::invalid_argument("no frames to write to " + path);
  }
  if (!(framesPerSecond > 0.0 && framesPerSecond <= 1000.0))
  {
    throw std::invalid_argument("frames per second must be in (0, 1000], not " + std::to_string(framesPerSecond));
  }
  for (std::size_t i = 0; i < frames.size(); ++i)
  {
    reconstruction::RequireValidImage(frames[i], "video frame " + std::to_string(i));
    if (frames[i].Width != frames[0].Width || frames[i].Height != frames[0].Height)
    {
      throw std::invalid_argument("video frame " + std::to_string(i) + " size differs from the first frame's");
    }
  }
  const std::filesystem::path target(path);
  std::string extension = target.extension().string();
  std::transform(extension.begin(), extension.end(), extension.begin(), [](unsigned char c) { return std::tolower(c); });
  if (extension == ".avi")
  {
    const std::filesystem::path temporary = target.parent_path() / (".tmp-" + target.filename().string());
    cv::VideoWriter writer(temporary.string(), cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), framesPerSecond,
      cv::Size(frames[0].Width, frames[0].Height), true);
    if (writer.isOpened())
    {
      for (const Image& f : frames)
      {
        cv::Mat bgr;
        cv::cvtColor(reconstruction::detail::ToMat(f), bgr, f.Channels == 1 ? cv::COLOR_GRAY2BGR : cv::COLOR_RGB2BGR);
        writer.write(bgr);
      }
      writer.release();
      std::error_code error;
      std::filesystem::rename(temporary, target, error);
      if (!error)
      {
        return { path };
      }
    }
    std::filesystem::remove(temporary);
  }
  std::vector<std::string> written;
  const std::filesystem::path stem = target.parent_path() / target.stem();
  for (std::size_t i = 0; i < frames.size(); ++i)
  {
    char number[32];
    std::snprintf(number, sizeof(number), "_%05zu.png", i);
    const std::string name = stem.string() + number;
    reconstruction::WriteImage(frames[i], name);
    written.push_back(name);
  }
  return written;
}
} // namespace projection
} // namespace lapnav
