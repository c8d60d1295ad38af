// Rendering through the OpenCV camera model: rendered vertices against
// cv::projectPoints, the real chessboard of sksvtk_stereo_chessboard_1095,
// hidden targets and bad input. Needs an X display (xvfb-run).
#include "CameraRendering.h"
#include "CameraModel.h"
#include "OffScreenPicture.h"
#include "Overlay.h"

#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include <vtkCellArray.h>
#include <vtkNew.h>
#include <vtkPoints.h>
#include <vtkPolyData.h>
#include <vtkSphereSource.h>

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>

namespace prj = lapnav::projection;
namespace cal = lapnav::calibration;
namespace rec = lapnav::reconstruction;

namespace
{
std::string Data(const std::string& relative)
{
  return std::string(LAPNAV_SHARED_DATA_DIR) + "/" + relative;
}

template <typename F>
void ExpectThrowWith(F&& f, const std::string& phrase)
{
  try
  {
    f();
    ADD_FAILURE() << "no exception; expected one containing '" << phrase << "'";
  }
  catch (const std::exception& e)
  {
    EXPECT_NE(std::string(e.what()).find(phrase), std::string::npos) << e.what();
  }
}

class Rendering : public ::testing::Test
{
protected:
  void SetUp() override
  {
    std::string why;
    if (!lapnav::pictures::OffScreenRenderingAvailable(&why))
    {
      GTEST_SKIP() << why;
    }
  }
};

/// Small squares of side `side` centred on each point, spanned by the unit
/// vectors a and b (their centroid projects to the point's pixel when the
/// square is parallel to the image).
vtkSmartPointer<vtkPolyData> Squares(const std::vector<Eigen::Vector3d>& centres, double side,
  const Eigen::Vector3d& a = Eigen::Vector3d::UnitX(), const Eigen::Vector3d& b = Eigen::Vector3d::UnitY())
{
  vtkNew<vtkPoints> points;
  vtkNew<vtkCellArray> polys;
  for (const Eigen::Vector3d& c : centres)
  {
    const vtkIdType first = points->GetNumberOfPoints();
    const Eigen::Vector3d cornersOfSquare[4] = { -a - b, a - b, a + b, -a + b };
    for (const Eigen::Vector3d& corner : cornersOfSquare)
    {
      const Eigen::Vector3d p = c + 0.5 * side * corner;
      points->InsertNextPoint(p.x(), p.y(), p.z());
    }
    const vtkIdType quad[4] = { first, first + 1, first + 2, first + 3 };
    polys->InsertNextCell(4, quad);
  }
  auto poly = vtkSmartPointer<vtkPolyData>::New();
  poly->SetPoints(points);
  poly->SetPolys(polys);
  return poly;
}

/// Coverage-weighted centroids of the blobs of an anti-aliased rendering:
/// sub-pixel positions, unlike the centroids of a binary mask.
std::vector<cv::Point2d> WeightedCentroids(const cv::Mat& grey)
{
  cv::Mat labels;
  const int n = cv::connectedComponents(grey > 0, labels, 8, CV_32S);
  std::vector<cv::Point3d> sums(static_cast<std::size_t>(std::max(n, 1)), cv::Point3d(0, 0, 0));
  for (int y = 0; y < grey.rows; ++y)
  {
    for (int x = 0; x < grey.cols; ++x)
    {
      const int label = labels.at<int>(y, x);
      if (label > 0)
      {
        const double w = grey.at<unsigned char>(y, x);
        sums[label] += cv::Point3d(w * x, w * y, w);
      }
    }
  }
  std::vector<cv::Point2d> centroids;
  for (int i = 1; i < n; ++i)
  {
    centroids.emplace_back(sums[i].x / sums[i].z, sums[i].y / sums[i].z);
  }
  return centroids;
}

/// For each expected pixel, the distance to the nearest rendered blob.
std::vector<double> NearestBlobDistances(const cv::Mat& grey, const std::vector<cv::Point2d>& expected)
{
  const std::vector<cv::Point2d> centroids = WeightedCentroids(grey);
  std::vector<double> distances;
  for (const cv::Point2d& e : expected)
  {
    double best = 1e9;
    for (const cv::Point2d& c : centroids)
    {
      best = std::min(best, cv::norm(c - e));
    }
    distances.push_back(best);
  }
  return distances;
}

cv::Mat MaskOf(const rec::Image& image)
{
  cv::Mat m(image.Height, image.Width, image.Channels == 1 ? CV_8UC1 : CV_8UC3,
    const_cast<std::uint8_t*>(image.Pixels.data()));
  cv::Mat grey;
  if (image.Channels == 3)
  {
    cv::cvtColor(m, grey, cv::COLOR_RGB2GRAY);
  }
  else
  {
    grey = m.clone();
  }
  return grey;
}

std::vector<cv::Point2d> ProjectWithOpenCV(const std::vector<Eigen::Vector3d>& points, const cal::CameraModel& camera,
  const Eigen::Matrix4d& modelToCamera = Eigen::Matrix4d::Identity())
{
  std::vector<cv::Point3d> object;
  for (const Eigen::Vector3d& p : points)
  {
    object.emplace_back(p.x(), p.y(), p.z());
  }
  cv::Mat k(3, 3, CV_64F);
  for (int r = 0; r < 3; ++r)
  {
    for (int c = 0; c < 3; ++c)
    {
      k.at<double>(r, c) = camera.Intrinsics(r, c);
    }
  }
  cv::Mat rotation(3, 3, CV_64F);
  cv::Mat translation(3, 1, CV_64F);
  for (int r = 0; r < 3; ++r)
  {
    for (int c = 0; c < 3; ++c)
    {
      rotation.at<double>(r, c) = modelToCamera(r, c);
    }
    translation.at<double>(r, 0) = modelToCamera(r, 3);
  }
  cv::Mat rvec;
  cv::Rodrigues(rotation, rvec);
  std::vector<cv::Point2d> pixels;
  cv::projectPoints(object, rvec, translation, k, camera.Distortion, pixels);
  return pixels;
}

std::vector<Eigen::Vector3d> SpreadPoints()
{
  std::vector<Eigen::Vector3d> points;
  for (int i = -3; i <= 3; ++i)
  {
    for (int j = -2; j <= 2; ++j)
    {
      const double z = 100.0 + 10.0 * ((i + j + 10) % 3);
      points.emplace_back(i * 0.055 * z, j * 0.06 * z, z);
    }
  }
  return points;
}

cal::CameraModel OffCentreCamera()
{
  cal::CameraModel camera;
  camera.Intrinsics << 812.5, 0.0, 301.25, 0.0, 830.0, 262.75, 0.0, 0.0, 1.0;
  camera.Width = 640;
  camera.Height = 480;
  return camera;
}

std::vector<Eigen::Vector3d> ReadPoints3(const std::string& path)
{
  std::ifstream in(path);
  std::vector<Eigen::Vector3d> points;
  double x, y, z;
  while (in >> x >> y >> z)
  {
    points.emplace_back(x, y, z);
  }
  return points;
}

std::vector<cv::Point2d> ReadPoints2(const std::string& path)
{
  std::ifstream in(path);
  std::vector<cv::Point2d> points;
  double x, y;
  while (in >> x >> y)
  {
    points.emplace_back(x, y);
  }
  return points;
}
} // namespace

TEST_F(Rendering, RenderedVerticesAgreeWithProjectPoints)
{
  const cal::CameraModel camera = OffCentreCamera();
  const std::vector<Eigen::Vector3d> points = SpreadPoints();
  prj::OverlaySurface squares;
  auto poly = Squares(points, 2.0);
  squares.Surface = poly;
  const cv::Mat mask = MaskOf(prj::RenderSurfaceMask(squares, camera, 640, 480));
  const std::vector<double> d = NearestBlobDistances(mask, ProjectWithOpenCV(points, camera));
  const double worst = *std::max_element(d.begin(), d.end());
  std::printf("[ camera ] %zu rendered vertices vs cv::projectPoints: worst %.3f px\n", d.size(), worst);
  EXPECT_LT(worst, 0.5);
}

TEST_F(Rendering, DistortedOverlayAgreesWithProjectPoints)
{
  cal::CameraModel camera = OffCentreCamera();
  camera.Distortion = { -0.25, 0.08, 0.001, -0.0015, 0.0 };
  const std::vector<Eigen::Vector3d> points = SpreadPoints();
  prj::OverlaySurface squares;
  auto poly = Squares(points, 2.0);
  squares.Surface = poly;
  squares.Opacity = 1.0;
  squares.Outline = false;
  squares.SurfaceColour = { { 1.0, 1.0, 1.0 } };
  prj::OverlayOptions options;
  options.Camera = camera;
  const prj::OverlayResult r = prj::RenderOverlay(rec::MakeImage(640, 480, 3, 0), { squares }, {}, options);
  const std::vector<double> d =
    NearestBlobDistances(r.Picture.Pixels.empty() ? cv::Mat() : MaskOf(r.Picture), ProjectWithOpenCV(points, camera));
  const double worst = *std::max_element(d.begin(), d.end());
  std::printf("[ camera ] with distortion: worst %.3f px\n", worst);
  EXPECT_LT(worst, 0.5);
}

TEST_F(Rendering, ChessboardRenderedWithStoredPoseLiesOnDetectedCorners)
{
  const std::string folder = Data("sksvtk_stereo_chessboard_1095");
  if (!std::filesystem::exists(folder))
  {
    GTEST_SKIP() << "shared data missing: " << folder;
  }
  const cal::StereoCalibration rig = cal::ReadStereoCalibration(folder);
  const std::vector<Eigen::Vector3d> corners = ReadPoints3(folder + "/chessboard_14_10_3_no_ID.txt");
  ASSERT_EQ(corners.size(), 140u);
  struct Side
  {
    std::string Name;
    const cal::CameraModel* Camera;
    std::string Extrinsic;
    std::string Points;
  };
  const Side sides[] = { { "left", &rig.Left, "left-1095.extrinsic.txt", "left-1095-undistorted.png.points.txt" },
    { "right", &rig.Right, "right-1095.extrinsic.txt", "right-1095-undistorted.png.points.txt" } };
  for (const Side& side : sides)
  {
    const Eigen::Matrix4d boardToCamera = cal::ReadRigidTransform(folder + "/" + side.Extrinsic);
    const std::vector<cv::Point2d> detected = ReadPoints2(folder + "/" + side.Points);
    ASSERT_EQ(detected.size(), 140u);
    prj::OverlaySurface blobs;
    auto poly = Squares(corners, 1.5);
    blobs.Surface = poly;
    blobs.ModelToCamera = boardToCamera;
    const cv::Mat mask = MaskOf(prj::RenderSurfaceMask(blobs, *side.Camera, 1920, 1080));
    const std::vector<cv::Point2d> centroids = WeightedCentroids(mask);
    EXPECT_EQ(centroids.size(), 140u) << side.Name;
    // Rendered corner i against detected corner i (same order as the model).
    const std::vector<cv::Point2d> projected = ProjectWithOpenCV(corners, *side.Camera, boardToCamera);
    double renderedSq = 0.0;
    double projectedSq = 0.0;
    double renderedVsProjected = 0.0;
    for (std::size_t i = 0; i < corners.size(); ++i)
    {
      double best = 1e9;
      cv::Point2d nearest;
      for (const cv::Point2d& c : centroids)
      {
        if (cv::norm(c - projected[i]) < best)
        {
          best = cv::norm(c - projected[i]);
          nearest = c;
        }
      }
      renderedVsProjected = std::max(renderedVsProjected, best);
      renderedSq += std::pow(cv::norm(nearest - detected[i]), 2);
      projectedSq += std::pow(cv::norm(projected[i] - detected[i]), 2);
    }
    const double rmsRendered = std::sqrt(renderedSq / 140.0);
    const double rmsProjected = std::sqrt(projectedSq / 140.0);
    std::printf("[ chessboard ] %s: rendered corners vs detected RMS %.3f px (cv::projectPoints %.3f px), "
                "rendered vs projected worst %.3f px\n",
      side.Name.c_str(), rmsRendered, rmsProjected, renderedVsProjected);
    EXPECT_LT(rmsRendered, 1.0);
    EXPECT_LT(renderedVsProjected, 0.5);
  }
}

TEST_F(Rendering, TargetsBehindTheOrganAreHiddenAndDrawnHollow)
{
  vtkNew<vtkSphereSource> sphere;
  sphere->SetCenter(0.0, 0.0, 100.0);
  sphere->SetRadius(10.0);
  sphere->SetThetaResolution(48);
  sphere->SetPhiResolution(48);
  sphere->Update();
  prj::OverlaySurface organ;
  organ.Surface = sphere->GetOutput();
  organ.Opacity = 0.3;
  std::vector<prj::OverlayMarker> markers(4);
  markers[0].PositionInCamera = Eigen::Vector3d(0, 0, 105);  // inside, behind the front surface
  markers[1].PositionInCamera = Eigen::Vector3d(0, 0, 85);   // in front of the organ
  markers[2].PositionInCamera = Eigen::Vector3d(25, 0, 100); // beside it
  markers[3].PositionInCamera = Eigen::Vector3d(0, 0, 90);   // on the surface: visible
  markers[1].Label = "front";
  prj::OverlayOptions options;
  options.Camera = OffCentreCamera();
  options.MarkerRadius = 6;
  options.DrawLabels = false;
  const prj::OverlayResult r = prj::RenderOverlay(rec::MakeImage(640, 480, 3, 40), { organ }, { markers[0], markers[2] },
    options);
  ASSERT_EQ(r.Markers.size(), 2u);
  EXPECT_FALSE(r.Markers[0].Visible);
  EXPECT_TRUE(r.Markers[1].Visible);
  EXPECT_TRUE(r.Markers[0].InImage);
  // Visible: filled yellow at the centre; hidden: hollow, the centre keeps the organ's colour.
  auto at = [&](const Eigen::Vector2d& p) {
    return r.Picture.Row(static_cast<int>(std::lround(p.y())))[3 * static_cast<int>(std::lround(p.x())) + 2];
  };
  EXPECT_EQ(at(r.Markers[1].Pixel), 0); // yellow has no blue
  EXPECT_GT(at(r.Markers[0].Pixel), 0); // shaded organ over grey has some blue
  EXPECT_GT(r.CoveredPixels[0], 1000);

  const std::vector<bool> visible = prj::PointsVisibleFromCamera(
    { markers[0].PositionInCamera, markers[1].PositionInCamera, markers[2].PositionInCamera,
      markers[3].PositionInCamera },
    { organ });
  EXPECT_FALSE(visible[0]);
  EXPECT_TRUE(visible[1]);
  EXPECT_TRUE(visible[2]);
  EXPECT_TRUE(visible[3]);
}

TEST_F(Rendering, RefusesBadInput)
{
  prj::OverlayOptions options;
  options.Camera = OffCentreCamera();
  vtkNew<vtkSphereSource> sphere;
  sphere->Update();
  prj::OverlaySurface s;
  s.Surface = sphere->GetOutput();
  ExpectThrowWith([&] { prj::RenderOverlay(rec::Image(), { s }, {}, options); }, "empty");
  ExpectThrowWith([&] { prj::RenderOverlay(rec::MakeImage(320, 240, 3), { s }, {}, options); },
    "calibrated for 640x480");
  s.Opacity = 1.5;
  ExpectThrowWith([&] { prj::RenderOverlay(rec::MakeImage(640, 480, 3), { s }, {}, options); }, "opacity");
  s.Opacity = 0.5;
  vtkNew<vtkPolyData> empty;
  prj::OverlaySurface none;
  none.Surface = empty;
  none.Name = "kidney";
  ExpectThrowWith([&] { prj::RenderOverlay(rec::MakeImage(640, 480, 3), { none }, {}, options); }, "'kidney' has no points");
}

TEST(WriteVideo, WritesAnAviOrNumberedPngs)
{
  const std::filesystem::path dir = std::filesystem::temp_directory_path() / "lapnav-overlay-video-test";
  std::filesystem::create_directories(dir);
  std::vector<rec::Image> frames;
  for (int i = 0; i < 5; ++i)
  {
    frames.push_back(rec::MakeImage(64, 48, 3, static_cast<std::uint8_t>(40 * i)));
  }
  const std::vector<std::string> avi = prj::WriteVideo(frames, (dir / "clip.avi").string(), 25.0);
  ASSERT_FALSE(avi.empty());
  for (const std::string& f : avi)
  {
    EXPECT_GT(std::filesystem::file_size(f), 0u) << f;
  }
  if (avi.size() == 1)
  {
    // Motion-JPEG is lossy: the grey levels come back within a few units.
    const std::vector<rec::Image> back = prj::ReadVideoFrames(avi[0]);
    ASSERT_EQ(back.size(), 5u);
    EXPECT_EQ(back[3].Width, 64);
    EXPECT_NEAR(back[3].Row(20)[30], 120, 6);
  }
  ExpectThrowWith([&] { prj::ReadVideoFrames((dir / "none.avi").string()); }, "does not exist");
  const std::vector<std::string> pngs = prj::WriteVideo(frames, (dir / "clip.png").string(), 25.0);
  ASSERT_EQ(pngs.size(), 5u);
  EXPECT_EQ(std::filesystem::path(pngs[4]).filename().string(), "clip_00004.png");
  EXPECT_EQ(rec::ReadImage(pngs[4]).Row(0)[0], 160);
  ExpectThrowWith([&] { prj::WriteVideo({}, (dir / "x.avi").string(), 25.0); }, "no frames");
  std::filesystem::remove_all(dir);
}
