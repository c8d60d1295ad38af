// The camera model against closed forms (pinhole and OpenCV's distortion
// polynomial written out), its files against SciKit-Surgery's, and the real
// stereo laparoscope frame of scikit-surgeryvtk: the board projected with the
// stored pose and intrinsics lands on the stored corners.
#include "CameraModel.h"

#include "CalibrationTestUtilities.h"

#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>

namespace cal = lapnav::calibration;

namespace
{
cal::CameraModel Laparoscope()
{
  cal::CameraModel c;
  c.Intrinsics << 1200.0, 0.0, 960.0, 0.0, 1190.0, 540.0, 0.0, 0.0, 1.0;
  c.Distortion = { -0.25, 0.08, 0.001, -0.0005, 0.01 };
  c.Width = 1920;
  c.Height = 1080;
  return c;
}

// OpenCV's five-coefficient model written out (Brown-Conrady).
Eigen::Vector2d ClosedForm(const cal::CameraModel& c, const Eigen::Vector3d& p)
{
  const double x = p.x() / p.z(), y = p.y() / p.z();
  const double r2 = x * x + y * y;
  const std::vector<double>& d = c.Distortion;
  const double radial = 1 + d[0] * r2 + d[1] * r2 * r2 + d[4] * r2 * r2 * r2;
  const double xd = x * radial + 2 * d[2] * x * y + d[3] * (r2 + 2 * x * x);
  const double yd = y * radial + d[2] * (r2 + 2 * y * y) + 2 * d[3] * x * y;
  return { c.Intrinsics(0, 0) * xd + c.Intrinsics(0, 1) * yd + c.Intrinsics(0, 2), c.Intrinsics(1, 1) * yd + c.Intrinsics(1, 2) };
}

cal::Points3 Grid()
{
  cal::Points3 points;
  for (double x = -40; x <= 40; x += 10)
  {
    for (double y = -25; y <= 25; y += 10)
    {
      points.emplace_back(x, y, 100.0 + 0.3 * x);
    }
  }
  return points;
}

void WriteText(const std::string& path, const std::string& text)
{
  std::ofstream(path) << text;
}
} // namespace

TEST(CameraModel, PinholeWithoutDistortion)
{
  cal::CameraModel c = Laparoscope();
  c.Distortion.clear();
  const Eigen::Vector2d p = c.Project(Eigen::Vector3d(10.0, -5.0, 100.0));
  EXPECT_NEAR(p.x(), 1200.0 * 0.1 + 960.0, 1e-9);
  EXPECT_NEAR(p.y(), 1190.0 * -0.05 + 540.0, 1e-9);
}

TEST(CameraModel, ProjectMatchesTheDistortionPolynomial)
{
  const cal::CameraModel c = Laparoscope();
  const cal::Points3 points = Grid();
  const cal::Pixels pixels = c.Project(points);
  for (std::size_t i = 0; i < points.size(); ++i)
  {
    EXPECT_LT((pixels[i] - ClosedForm(c, points[i])).norm(), 1e-6) << i;
  }
}

TEST(CameraModel, UndistortInvertsTheDistortion)
{
  const cal::CameraModel c = Laparoscope();
  cal::CameraModel ideal = c;
  ideal.Distortion.clear();
  const cal::Points3 points = Grid();
  const cal::Pixels undistorted = c.Undistort(c.Project(points));
  const cal::Pixels expected = ideal.Project(points);
  for (std::size_t i = 0; i < points.size(); ++i)
  {
    EXPECT_LT((undistorted[i] - expected[i]).norm(), 1e-6) << i;
  }
  const cal::Pixels normalised = c.Normalize(c.Project(points));
  EXPECT_NEAR(normalised[0].x(), points[0].x() / points[0].z(), 1e-8);
}

TEST(CameraModel, PointsBehindTheCameraAreNaN)
{
  const cal::Pixels p = Laparoscope().Project(cal::Points3{ { 0, 0, -10 }, { 0, 0, 0 }, { 0, 0, 10 } });
  EXPECT_TRUE(std::isnan(p[0].x()));
  EXPECT_TRUE(std::isnan(p[1].x()));
  EXPECT_NEAR(p[2].x(), 960.0, 1e-9);
}

TEST(CameraModel, ProjectWithModelToCamera)
{
  const cal::CameraModel c = Laparoscope();
  const Eigen::Matrix4d m = calibtest::Rigid(calibtest::AxisAngle(20, { 0, 1, 0 }), { 5, -3, 120 });
  const cal::Points3 model = { { 1, 2, 3 }, { -10, 4, 0 } };
  const cal::Pixels a = c.Project(model, m);
  for (std::size_t i = 0; i < model.size(); ++i)
  {
    const Eigen::Vector3d inCamera = m.topLeftCorner<3, 3>() * model[i] + m.topRightCorner<3, 1>();
    EXPECT_LT((a[i] - ClosedForm(c, inCamera)).norm(), 1e-6);
  }
}

TEST(CameraModel, FileRoundTrips)
{
  calibtest::TemporaryFolder dir;
  const cal::CameraModel c = Laparoscope();
  for (const std::string name : { "camera.yml", "camera.xml", "camera.json" })
  {
    cal::WriteCameraModel(c, dir.File(name));
    const cal::CameraModel back = cal::ReadCameraModel(dir.File(name));
    EXPECT_LT((back.Intrinsics - c.Intrinsics).norm(), 1e-9) << name;
    ASSERT_EQ(back.Distortion.size(), 5u) << name;
    EXPECT_NEAR(back.Distortion[0], -0.25, 1e-12);
    EXPECT_EQ(back.Width, 1920);
    EXPECT_EQ(back.Height, 1080);
  }
  cal::WriteCameraModelText(c, dir.File("calib.intrinsics.txt"), dir.File("calib.distortion.txt"));
  // The distortion file is found beside the intrinsics by its name.
  const cal::CameraModel text = cal::ReadCameraModel(dir.File("calib.intrinsics.txt"));
  EXPECT_LT((text.Intrinsics - c.Intrinsics).norm(), 1e-9);
  ASSERT_EQ(text.Distortion.size(), 5u);
  EXPECT_NEAR(text.Distortion[3], -0.0005, 1e-15);
  // No temporary files stay behind.
  int files = 0;
  for (const auto& entry : std::filesystem::directory_iterator(dir.Path))
  {
    EXPECT_NE(entry.path().filename().string()[0], '.') << entry.path();
    ++files;
  }
  EXPECT_EQ(files, 5);
}

TEST(CameraModel, ReadsSciKitSurgeryOpenCVFiles)
{
  CALIB_REQUIRE_DATA("opencv_stereo_chessboard_left_right/reference_sksurgeryimage/calib.left.intrinsic.xml");
  const std::string dir = calibtest::SharedData("opencv_stereo_chessboard_left_right/reference_sksurgeryimage/");
  const cal::CameraModel left = cal::ReadCameraModel(dir + "calib.left.intrinsic.xml");
  EXPECT_DOUBLE_EQ(left.Intrinsics(0, 0), 5.3616480032959214e+02);
  EXPECT_DOUBLE_EQ(left.Intrinsics(1, 2), 2.3585741368414659e+02);
  const Eigen::MatrixXd d = cal::ReadOpenCVMatrix(dir + "calib.left.distortion.xml");
  ASSERT_EQ(d.cols(), 4);
  EXPECT_DOUBLE_EQ(d(0, 0), -2.8161559572398687e-01);
  const Eigen::MatrixXd t = cal::ReadOpenCVMatrix(dir + "calib.r2l.translation.xml", "calib_r2l_translation");
  EXPECT_DOUBLE_EQ(t(0, 0), 1.0030441777262202e+02);
}

TEST(CameraModel, ReadsHamlynStereoFolder)
{
  CALIB_REQUIRE_DATA("hamlyn_heart_phantom_stereo/calib.l2r.4x4");
  const cal::StereoCalibration s = cal::ReadStereoCalibration(calibtest::SharedData("hamlyn_heart_phantom_stereo"));
  EXPECT_DOUBLE_EQ(s.Left.Intrinsics(0, 0), 391.656525);
  EXPECT_TRUE(s.Left.Distortion.empty()); // a file of zeros
  // README: baseline 5.5 mm.
  EXPECT_NEAR(s.Baseline(), 5.5, 0.05);
  // The file has six decimals: rigid to about 1e-6.
  EXPECT_LT((s.RightToLeft() * s.LeftToRight - Eigen::Matrix4d::Identity()).norm(), 1e-5);
}

TEST(CameraModel, StereoRoundTrip)
{
  calibtest::TemporaryFolder dir;
  cal::StereoCalibration s;
  s.Left = Laparoscope();
  s.Right = Laparoscope();
  s.Right.Intrinsics(0, 2) = 950.0;
  s.LeftToRight = calibtest::Rigid(calibtest::AxisAngle(2.0, { 0, 1, 0 }), { -4.6, 0.3, 1.3 });
  const auto written = cal::WriteStereoCalibration(s, dir.File("stereo"));
  EXPECT_EQ(written.size(), 6u);
  const cal::StereoCalibration text = cal::ReadStereoCalibration(dir.File("stereo"));
  EXPECT_LT((text.LeftToRight - s.LeftToRight).norm(), 1e-9);
  EXPECT_DOUBLE_EQ(text.Right.Intrinsics(0, 2), 950.0);
  const cal::StereoCalibration yml = cal::ReadStereoCalibration(dir.File("stereo/calib.stereo.yml"));
  EXPECT_LT((yml.LeftToRight - s.LeftToRight).norm(), 1e-12);
  EXPECT_EQ(yml.Left.Width, 1920);
}

// scikit-surgeryvtk's frame 1095: the 14x10, 3 mm board, its pose in each
// camera (left-1095.extrinsic.txt: board to camera), the intrinsics, and the
// corners detected in the undistorted images.
TEST(CameraModel, StoredPoseAndIntrinsicsLandOnStoredCorners)
{
  CALIB_REQUIRE_DATA("sksvtk_stereo_chessboard_1095/left-1095-undistorted.png.points.txt");
  const std::string dir = calibtest::SharedData("sksvtk_stereo_chessboard_1095/");
  const Eigen::MatrixXd board = cal::ReadMatrixText(dir + "chessboard_14_10_3_no_ID.txt");
  ASSERT_EQ(board.rows(), 140);
  cal::Points3 model;
  for (Eigen::Index i = 0; i < board.rows(); ++i)
  {
    model.emplace_back(board(i, 0), board(i, 1), board(i, 2));
  }
  const cal::StereoCalibration stereo = cal::ReadStereoCalibration(calibtest::SharedData("sksvtk_stereo_chessboard_1095"));
  std::printf("  camera | RMS (px) | max (px)\n");
  for (const std::string side : { "left", "right", "right via l2r" })
  {
    const bool left = side == "left";
    const cal::CameraModel& camera = left ? stereo.Left : stereo.Right;
    Eigen::Matrix4d pose = cal::ReadRigidTransform(dir + (left || side == "right via l2r" ? "left" : "right") + "-1095.extrinsic.txt");
    if (side == "right via l2r")
    {
      pose = stereo.LeftToRight * pose;
    }
    const Eigen::MatrixXd corners = cal::ReadMatrixText(dir + (left ? "left" : "right") + "-1095-undistorted.png.points.txt");
    ASSERT_EQ(corners.rows(), 140);
    const cal::Pixels projected = camera.Project(model, pose);
    double sum = 0.0, worst = 0.0;
    for (std::size_t i = 0; i < projected.size(); ++i)
    {
      const double e = (projected[i] - Eigen::Vector2d(corners(static_cast<Eigen::Index>(i), 0), corners(static_cast<Eigen::Index>(i), 1))).norm();
      sum += e * e;
      worst = std::max(worst, e);
    }
    const double rms = std::sqrt(sum / 140.0);
    std::printf("  %-13s | %8.3f | %8.3f\n", side.c_str(), rms, worst);
    if (side != "right via l2r")
    {
      EXPECT_LT(rms, 1.0) << side;
    }
    else
    {
      // The l2r chain adds the stereo calibration's own error.
      EXPECT_LT(rms, 5.0) << side;
    }
  }
}

struct BadCameraCase
{
  const char* Name;
  const char* Intrinsics;
  const char* Distortion;
  const char* Phrase;
};

class CameraModelBadFiles : public ::testing::TestWithParam<BadCameraCase>
{
};

TEST_P(CameraModelBadFiles, AreRefusedWithMessage)
{
  const BadCameraCase& c = GetParam();
  calibtest::TemporaryFolder dir;
  WriteText(dir.File("calib.intrinsics.txt"), c.Intrinsics);
  if (c.Distortion)
  {
    WriteText(dir.File("calib.distortion.txt"), c.Distortion);
  }
  try
  {
    cal::ReadCameraModel(dir.File("calib.intrinsics.txt"));
    FAIL() << c.Name;
  }
  catch (const std::runtime_error& e)
  {
    EXPECT_NE(std::string(e.what()).find(c.Phrase), std::string::npos) << c.Name << ": " << e.what();
  }
}

INSTANTIATE_TEST_SUITE_P(Cases, CameraModelBadFiles,
  ::testing::Values(BadCameraCase{ "ragged", "1 0 2\n0 1\n0 0 1\n", nullptr, "row of 2 values" },
    BadCameraCase{ "word", "1 0 2\n0 one 2\n0 0 1\n", nullptr, "'one' is not a number" },
    BadCameraCase{ "3x4", "1 0 2 0\n0 1 2 0\n0 0 1 0\n", nullptr, "expected 3x3" },
    BadCameraCase{ "empty", "# nothing\n", nullptr, "no numbers found" },
    BadCameraCase{ "negative focal", "-500 0 320\n0 500 240\n0 0 1\n", nullptr, "focal lengths must be positive" },
    BadCameraCase{ "nan", "500 0 320\n0 nan 240\n0 0 1\n", nullptr, "'nan' is not a number" },
    BadCameraCase{ "three coefficients", "500 0 320\n0 500 240\n0 0 1\n", "0.1 0.2 0.3\n", "3 coefficients" }));

TEST(CameraModel, MissingAndCorruptFiles)
{
  calibtest::TemporaryFolder dir;
  try
  {
    cal::ReadCameraModel(dir.File("absent.yml"));
    FAIL();
  }
  catch (const std::runtime_error& e)
  {
    EXPECT_NE(std::string(e.what()).find("does not exist"), std::string::npos) << e.what();
  }
  WriteText(dir.File("broken.yml"), "%YAML:1.0\ncamera_matrix: !!opencv-matrix\n  rows: 3\n  cols: [\n");
  EXPECT_THROW(cal::ReadCameraModel(dir.File("broken.yml")), std::runtime_error);
  WriteText(dir.File("t.4x4"), "1 0 0 0\n0 2 0 0\n0 0 1 0\n0 0 0 1\n");
  try
  {
    cal::ReadRigidTransform(dir.File("t.4x4"));
    FAIL();
  }
  catch (const std::runtime_error& e)
  {
    EXPECT_NE(std::string(e.what()).find("not rigid"), std::string::npos) << e.what();
  }
  EXPECT_THROW(cal::ReadStereoCalibration(dir.Path.string()), std::runtime_error);
}
