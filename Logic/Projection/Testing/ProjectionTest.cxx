// The projection matrix and the projected error against closed forms (no
// rendering).
#include "CameraRendering.h"
#include "ProjectedError.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include <cmath>

namespace prj = lapnav::projection;
namespace cal = lapnav::calibration;

namespace
{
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

cal::CameraModel Camera()
{
  cal::CameraModel c;
  c.Intrinsics << 812.5, 1.5, 301.25, 0.0, 830.0, 262.75, 0.0, 0.0, 1.0;
  c.Width = 640;
  c.Height = 480;
  return c;
}
} // namespace

TEST(OpenGLProjectionMatrix, MapsPointsToOpenCVPixels)
{
  const cal::CameraModel camera = Camera();
  const Eigen::Matrix4d p = prj::OpenGLProjectionMatrix(camera, 640, 480, 1.0, 1000.0);
  const std::vector<Eigen::Vector3d> points = { { 0, 0, 100 }, { 12, -7, 80 }, { -30, 22, 300 }, { 5, 5, 2 } };
  for (const Eigen::Vector3d& x : points)
  {
    // View coordinates of VTK's camera at the origin looking down +z, up -y.
    const Eigen::Vector4d clip = p * Eigen::Vector4d(x.x(), -x.y(), -x.z(), 1.0);
    const Eigen::Vector3d ndc = clip.head<3>() / clip.w();
    // Display pixel centres are at u + 0.5, rows counted from the bottom.
    const double u = 0.5 * (ndc.x() + 1.0) * 640 - 0.5;
    const double v = 480 - 0.5 * (ndc.y() + 1.0) * 480 - 0.5;
    const Eigen::Vector2d expected = camera.Project(x);
    EXPECT_NEAR(u, expected.x(), 1e-9);
    EXPECT_NEAR(v, expected.y(), 1e-9);
    EXPECT_GT(ndc.z(), -1.0);
    EXPECT_LT(ndc.z(), 1.0);
  }
  ExpectThrowWith([&] { prj::OpenGLProjectionMatrix(camera, 640, 480, 10.0, 1.0); }, "clipping range");
  ExpectThrowWith([&] { prj::OpenGLProjectionMatrix(camera, 0, 480, 1.0, 10.0); }, "window size");
}

TEST(ProjectedError, PixelOffsetBackProjectsToMillimetresAtDepth)
{
  cal::CameraModel camera;
  camera.Intrinsics << 1000, 0, 360, 0, 1000, 288, 0, 0, 1;
  // A 10 px offset at 100 mm depth is 1 mm, at 200 mm depth 2 mm.
  const std::vector<Eigen::Vector3d> model = { { 0, 0, 100 }, { 10, 5, 200 } };
  std::vector<Eigen::Vector2d> picked = camera.Project(model);
  picked[0] += Eigen::Vector2d(6, 8);
  picked[1] += Eigen::Vector2d(-10, 0);
  const prj::ProjectedErrorResult r = prj::ComputeProjectedError(camera, model, picked);
  EXPECT_NEAR(r.Landmarks[0].Pixels, 10.0, 1e-9);
  EXPECT_NEAR(r.Landmarks[0].Millimetres, 1.0, 1e-9);
  EXPECT_NEAR(r.Landmarks[1].Millimetres, 2.0, 1e-9);
  EXPECT_NEAR(r.RmsPixels, 10.0, 1e-9);
  EXPECT_NEAR(r.RmsMillimetres, std::sqrt(2.5), 1e-9);
  EXPECT_NEAR(r.MaximumMillimetres, 2.0, 1e-9);
  ExpectThrowWith([&] { prj::ComputeProjectedError(camera, model, { picked[0] }); }, "counts differ");
  ExpectThrowWith([&] { prj::ComputeProjectedError(camera, {}, {}); }, "no landmark");
  ExpectThrowWith([&] { prj::ComputeProjectedError(camera, { { 0, 0, -5 } }, { picked[0] }); }, "behind the camera");
  ExpectThrowWith([&] { prj::ComputeProjectedError(camera, { { 0, NAN, 5 } }, { picked[0] }); }, "NaN");
}

TEST(ProjectedError, BestCaseRigidFitOfExactLandmarksHasNoError)
{
  cal::CameraModel camera;
  camera.Intrinsics << 900, 0, 320, 0, 900, 240, 0, 0, 1;
  camera.Distortion = { -0.2, 0.05, 0.0, 0.0, 0.0 };
  const std::vector<Eigen::Vector3d> model = { { 0, 0, 0 }, { 30, 0, 0 }, { 0, 25, 5 }, { 20, 20, -10 } };
  Eigen::Matrix4d modelToCamera = Eigen::Matrix4d::Identity();
  modelToCamera.topLeftCorner<3, 3>() = Eigen::AngleAxisd(0.4, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  modelToCamera.topRightCorner<3, 1>() = Eigen::Vector3d(-10, 5, 120);
  std::vector<Eigen::Vector3d> inCamera;
  for (const Eigen::Vector3d& p : model)
  {
    inCamera.push_back(modelToCamera.topLeftCorner<3, 3>() * p + modelToCamera.topRightCorner<3, 1>());
  }
  const std::vector<Eigen::Vector2d> picked = camera.Project(inCamera);
  const prj::BestCaseResult best = prj::BestCaseProjectedError(camera, model, inCamera, picked);
  EXPECT_LT(best.FiducialRegistrationError, 1e-9);
  EXPECT_LT(best.Error.MaximumPixels, 1e-6);
  EXPECT_LT((best.ModelToCamera - modelToCamera).norm(), 1e-9);
  ExpectThrowWith([&] { prj::BestCaseProjectedError(camera, model, inCamera, { picked[0] }); }, "counts differ");
}
