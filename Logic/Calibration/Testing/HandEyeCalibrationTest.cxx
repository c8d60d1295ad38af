// Hand-eye calibration against synthetic ground truth: a known CameraToMarker
// X, random marker poses, and board poses generated consistently with a
// fixed board in the tracker frame; every OpenCV method by name.
#include "HandEyeCalibration.h"

#include "CalibrationTestUtilities.h"

#include <gtest/gtest.h>

#include <cstdio>

namespace cal = lapnav::calibration;

namespace
{
const Eigen::Matrix4d TrueX =
  calibtest::Rigid(calibtest::AxisAngle(110.0, { 0.3, -1.0, 0.4 }), Eigen::Vector3d(12.0, -35.0, 160.0));
const Eigen::Matrix4d TrueBoard =
  calibtest::Rigid(calibtest::AxisAngle(20.0, { 1, 0, 0 }), Eigen::Vector3d(-50.0, 30.0, -900.0));

struct Views
{
  std::vector<Eigen::Matrix4d> Markers;
  std::vector<Eigen::Matrix4d> Boards;
};

// Marker poses around a nominal one (rotations up to 40 degrees); board in
// camera = (marker X)^-1 board-in-reference, optionally with noise on the
// board pose (rotation sigma in degrees, translation sigma in mm).
Views MakeViews(int n, double rotationNoise, double translationNoise, unsigned seed, const Eigen::Matrix4d& boardToReference = TrueBoard)
{
  std::mt19937 random(seed);
  Views v;
  const Eigen::Matrix4d nominal = calibtest::Rigid(calibtest::AxisAngle(180.0, { 1, 0, 0 }), Eigen::Vector3d(0, 0, -500));
  for (int i = 0; i < n; ++i)
  {
    Eigen::Matrix4d marker = nominal;
    marker.topLeftCorner<3, 3>() = calibtest::RandomRotation(random, 40.0) * nominal.topLeftCorner<3, 3>();
    marker.topRightCorner<3, 1>() += calibtest::RandomVector(random, 40.0);
    Eigen::Matrix4d board = cal::InvertRigid(marker * TrueX) * boardToReference;
    if (rotationNoise > 0.0)
    {
      std::normal_distribution<double> normal(0.0, rotationNoise);
      const Eigen::Vector3d w = calibtest::RandomVector(random, 1.0);
      board.topLeftCorner<3, 3>() = calibtest::AxisAngle(normal(random), w) * board.topLeftCorner<3, 3>();
      board.topRightCorner<3, 1>() += calibtest::RandomVector(random, translationNoise);
    }
    v.Markers.push_back(marker);
    v.Boards.push_back(board);
  }
  return v;
}

double RotationErrorDegrees(const Eigen::Matrix4d& a, const Eigen::Matrix4d& b)
{
  const Eigen::Matrix3d r = a.topLeftCorner<3, 3>().transpose() * b.topLeftCorner<3, 3>();
  return Eigen::AngleAxisd(r).angle() * 180.0 / M_PI;
}
} // namespace

TEST(HandEyeCalibration, EveryMethodRecoversXWithoutNoise)
{
  const Views v = MakeViews(15, 0.0, 0.0, 1);
  for (const std::string& name : cal::HandEyeMethodNames())
  {
    cal::HandEyeOptions options;
    options.Method = cal::HandEyeMethodFromString(name);
    const cal::HandEyeResult r = cal::CalibrateHandEye(v.Markers, v.Boards, {}, options);
    EXPECT_LT((r.CameraToMarker - TrueX).cwiseAbs().maxCoeff(), 1e-6) << name;
    EXPECT_LT((r.BoardToReference - TrueBoard).cwiseAbs().maxCoeff(), 1e-6) << name;
    EXPECT_LT(r.RmsReconstructionError, 1e-6) << name;
  }
}

TEST(HandEyeCalibration, NoiseSweep)
{
  std::printf("  method | board noise (deg, mm) | X rotation error (deg) | X translation error (mm) | reconstruction RMS (mm)\n");
  for (double noise : { 0.05, 0.2, 0.5 })
  {
    const Views v = MakeViews(30, noise, noise, 2);
    for (const std::string& name : cal::HandEyeMethodNames())
    {
      cal::HandEyeOptions options;
      options.Method = cal::HandEyeMethodFromString(name);
      const cal::HandEyeResult r = cal::CalibrateHandEye(v.Markers, v.Boards, {}, options);
      const double rotation = RotationErrorDegrees(r.CameraToMarker, TrueX);
      const double translation = (r.CameraToMarker.topRightCorner<3, 1>() - TrueX.topRightCorner<3, 1>()).norm();
      std::printf("  %-10s | %5.2f | %8.4f | %8.3f | %8.3f\n", name.c_str(), noise, rotation, translation,
        r.RmsReconstructionError);
      // Board rotation noise of sigma degrees at ~500 mm lever arm: errors of a
      // few sigma in degrees and tens of sigma in mm at most.
      EXPECT_LT(rotation, 3.0 * noise) << name;
      EXPECT_LT(translation, 60.0 * noise) << name;
    }
  }
}

TEST(HandEyeCalibration, ProjectionErrorIsZeroForConsistentData)
{
  // The board 300 mm in front of the camera at the nominal marker pose.
  const Eigen::Matrix4d nominal = calibtest::Rigid(calibtest::AxisAngle(180.0, { 1, 0, 0 }), Eigen::Vector3d(0, 0, -500));
  const Eigen::Matrix4d board300 = nominal * TrueX * calibtest::Rigid(Eigen::Matrix3d::Identity(), { -15, -10, 300 });
  const Views v = MakeViews(8, 0.0, 0.0, 3, board300);
  cal::CameraModel camera;
  camera.Intrinsics << 1000, 0, 640, 0, 1000, 360, 0, 0, 1;
  cal::Points3 board = { { 0, 0, 0 }, { 30, 0, 0 }, { 30, 20, 0 }, { 0, 20, 0 } };
  std::vector<cal::Points3> object;
  std::vector<cal::Pixels> image;
  for (const auto& b : v.Boards)
  {
    object.push_back(board);
    image.push_back(camera.Project(board, b));
  }
  cal::HandEyeResult r = cal::CalibrateHandEye(v.Markers, v.Boards, board);
  EXPECT_LT((r.BoardToReference - board300).cwiseAbs().maxCoeff(), 1e-6);
  cal::AddProjectionErrors(r, camera, v.Markers, object, image);
  EXPECT_LT(r.RmsProjectionError, 1e-5);
  ASSERT_EQ(r.ViewProjectionErrors.size(), 8u);
  // A one-pixel shift of every corner of one view shows in that view only.
  for (auto& p : image[2])
  {
    p.x() += 1.0;
  }
  cal::AddProjectionErrors(r, camera, v.Markers, object, image);
  EXPECT_NEAR(r.ViewProjectionErrors[2], 1.0, 1e-5);
  EXPECT_NEAR(r.RmsProjectionError, std::sqrt(1.0 / 8.0), 1e-5);
}

TEST(HandEyeCalibration, RefusesBadInput)
{
  const Views v = MakeViews(5, 0.0, 0.0, 4);
  auto expectPhrase = [](const std::function<void()>& f, const std::string& phrase) {
    try
    {
      f();
      FAIL() << "expected: " << phrase;
    }
    catch (const std::invalid_argument& e)
    {
      EXPECT_NE(std::string(e.what()).find(phrase), std::string::npos) << e.what();
    }
  };
  std::vector<Eigen::Matrix4d> fewer(v.Boards.begin(), v.Boards.begin() + 4);
  expectPhrase([&] { cal::CalibrateHandEye(v.Markers, fewer); }, "5 tracked marker poses but 4 board poses");
  std::vector<Eigen::Matrix4d> two(v.Markers.begin(), v.Markers.begin() + 2);
  std::vector<Eigen::Matrix4d> twoBoards(v.Boards.begin(), v.Boards.begin() + 2);
  expectPhrase([&] { cal::CalibrateHandEye(two, twoBoards); }, "at least 3 views, got 2");
  std::vector<Eigen::Matrix4d> still(5, v.Markers[0]);
  expectPhrase([&] { cal::CalibrateHandEye(still, v.Boards); }, "rotates by only");
  auto scaled = v.Boards;
  scaled[3].topLeftCorner<3, 3>() *= 2.0;
  expectPhrase([&] { cal::CalibrateHandEye(v.Markers, scaled); }, "board pose 3 is not rigid");
  expectPhrase([] { cal::HandEyeMethodFromString("zhang"); }, "unknown hand-eye method 'zhang'");
  EXPECT_EQ(cal::HandEyeMethodFromString("Daniilidis"), cal::HandEyeMethod::Daniilidis);
}
