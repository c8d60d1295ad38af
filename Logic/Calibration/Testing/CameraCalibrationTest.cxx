// Camera and stereo calibration: synthetic ground truth (known K, distortion
// and board poses; rendered chessboard and ChArUco images), the published
// SciKit-Surgery stereo calibration of OpenCV's sample pairs, and the BARD
// webcam calibration with its stored corners and intrinsics.
#include "CameraCalibration.h"
#include "HandEyeCalibration.h"

#include "CalibrationTestUtilities.h"

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>

namespace cal = lapnav::calibration;

namespace
{
cal::CameraModel TrueCamera(bool distortion)
{
  cal::CameraModel c;
  c.Intrinsics << 800.0, 0.0, 330.0, 0.0, 805.0, 235.0, 0.0, 0.0, 1.0;
  if (distortion)
  {
    c.Distortion = { -0.2, 0.1, 0.001, -0.002, 0.0 };
  }
  c.Width = 640;
  c.Height = 480;
  return c;
}

// Board poses looking at a board of `extent` mm from about 250 mm, tilted
// by up to 35 degrees, board centre near the optical axis.
std::vector<Eigen::Matrix4d> BoardPoses(int n, double cx, double cy, unsigned seed)
{
  std::mt19937 random(seed);
  std::uniform_real_distribution<double> shift(-15.0, 15.0);
  std::vector<Eigen::Matrix4d> poses;
  for (int i = 0; i < n; ++i)
  {
    const Eigen::Matrix3d r = calibtest::RandomRotation(random, 35.0);
    const Eigen::Vector3d centre(cx, cy, 0.0);
    const Eigen::Vector3d t = Eigen::Vector3d(shift(random), shift(random), 250.0 + 2 * shift(random)) - r * centre;
    poses.push_back(calibtest::Rigid(r, t));
  }
  return poses;
}

cal::BoardView ProjectView(const cal::CameraModel& camera, const cal::BoardSpec& board, const Eigen::Matrix4d& pose,
  double noise, std::mt19937& random)
{
  std::normal_distribution<double> normal(0.0, noise > 0 ? noise : 1.0);
  cal::BoardView view;
  for (int id = 0; id < board.CornerCount(); ++id)
  {
    view.Ids.push_back(id);
    view.ObjectPoints.push_back(board.CornerPosition(id));
  }
  view.ImagePoints = camera.Project(view.ObjectPoints, pose);
  if (noise > 0)
  {
    for (auto& p : view.ImagePoints)
    {
      p += Eigen::Vector2d(normal(random), normal(random));
    }
  }
  return view;
}

// Renders a planar board image (board pixel (u, v) = board mm * pixelsPerMm +
// offset) into a pinhole camera without distortion: H = K [r1 r2 t] S^-1.
cv::Mat RenderView(const cv::Mat& boardImage, double pixelsPerMm, double offsetMm, const cal::CameraModel& camera,
  const Eigen::Matrix4d& pose)
{
  Eigen::Matrix3d rt;
  rt.col(0) = pose.block<3, 1>(0, 0);
  rt.col(1) = pose.block<3, 1>(0, 1);
  rt.col(2) = pose.block<3, 1>(0, 3);
  Eigen::Matrix3d s = Eigen::Matrix3d::Identity();
  s(0, 0) = s(1, 1) = 1.0 / pixelsPerMm;
  s(0, 2) = s(1, 2) = -offsetMm;
  // Rendered at 4x and averaged down (INTER_AREA), so that edges are
  // anti-aliased as a real sensor integrates them: high-resolution pixel
  // centre 4u + 1.5 is low-resolution pixel centre u.
  constexpr int factor = 4;
  Eigen::Matrix3d up = Eigen::Matrix3d::Identity();
  up(0, 0) = up(1, 1) = factor;
  up(0, 2) = up(1, 2) = (factor - 1) / 2.0;
  const Eigen::Matrix3d h = up * camera.Intrinsics * rt * s;
  cv::Mat hcv(3, 3, CV_64F);
  for (int r = 0; r < 3; ++r)
  {
    for (int c = 0; c < 3; ++c)
    {
      hcv.at<double>(r, c) = h(r, c);
    }
  }
  cv::Mat high, out;
  cv::warpPerspective(boardImage, high, hcv, cv::Size(camera.Width * factor, camera.Height * factor), cv::INTER_LINEAR,
    cv::BORDER_CONSTANT, cv::Scalar(255));
  cv::resize(high, out, cv::Size(camera.Width, camera.Height), 0, 0, cv::INTER_AREA);
  return out;
}

// A chessboard of (columns+1) x (rows+1) squares with its first inner corner
// at board (0, 0) mm, drawn at `ppm` pixels per mm with a one-square margin.
cv::Mat ChessboardImage(const cal::BoardSpec& b, double ppm, double& offsetMm)
{
  const int square = static_cast<int>(b.SquareSize * ppm);
  const int margin = square;
  cv::Mat image(margin * 2 + square * (b.Rows + 1), margin * 2 + square * (b.Columns + 1), CV_8U, cv::Scalar(255));
  for (int y = 0; y < b.Rows + 1; ++y)
  {
    for (int x = 0; x < b.Columns + 1; ++x)
    {
      if ((x + y) % 2 == 0)
      {
        image(cv::Rect(margin + x * square, margin + y * square, square, square)).setTo(0);
      }
    }
  }
  // Pixel centres: board (0,0) mm (the first inner corner) sits at pixel margin + square - 0.5.
  offsetMm = (margin + square - 0.5) / ppm;
  return image;
}

double RelativeError(double a, double b)
{
  return std::abs(a - b) / std::abs(b);
}

std::vector<std::string> Files(const std::string& folder, const std::string& prefix, const std::string& suffix)
{
  std::vector<std::string> files;
  for (const auto& e : std::filesystem::directory_iterator(folder))
  {
    const std::string name = e.path().filename().string();
    if (name.rfind(prefix, 0) == 0 && name.size() > suffix.size() && name.substr(name.size() - suffix.size()) == suffix)
    {
      files.push_back(e.path().string());
    }
  }
  std::sort(files.begin(), files.end());
  return files;
}
} // namespace

TEST(CameraCalibration, RecoversIntrinsicsFromExactCorners)
{
  const cal::CameraModel truth = TrueCamera(true);
  cal::BoardSpec board;
  board.Columns = 9;
  board.Rows = 6;
  board.SquareSize = 10.0;
  std::mt19937 random(1);
  std::vector<cal::BoardView> views;
  const auto poses = BoardPoses(15, 40.0, 25.0, 2);
  for (const auto& pose : poses)
  {
    views.push_back(ProjectView(truth, board, pose, 0.0, random));
  }
  const cal::CameraCalibrationResult r = cal::CalibrateCamera(views, 640, 480);
  // OpenCV takes float corners: about 1e-5 px of rounding per corner.
  EXPECT_LT((r.Camera.Intrinsics - truth.Intrinsics).cwiseAbs().maxCoeff(), 1e-3);
  ASSERT_EQ(r.Camera.Distortion.size(), 5u);
  for (int i = 0; i < 4; ++i)
  {
    EXPECT_NEAR(r.Camera.Distortion[static_cast<std::size_t>(i)], truth.Distortion[static_cast<std::size_t>(i)], 1e-5) << i;
  }
  EXPECT_LT(r.RmsReprojectionError, 1e-4);
  ASSERT_EQ(r.BoardToCamera.size(), 15u);
  EXPECT_LT((r.BoardToCamera[3] - poses[3]).cwiseAbs().maxCoeff(), 1e-4);
  ASSERT_EQ(r.ViewRmsErrors.size(), 15u);
}

// Corner noise sigma per coordinate gives an RMS reprojection distance near
// sigma sqrt(2 (1 - p / (2 N))) (p parameters: 4 + 5 + 6 per view; N corners).
TEST(CameraCalibration, NoiseSweep)
{
  const cal::CameraModel truth = TrueCamera(true);
  cal::BoardSpec board;
  board.Columns = 9;
  board.Rows = 6;
  board.SquareSize = 10.0;
  std::printf("  corner noise (px) | RMS reprojection (px) | fx error (%%) | cx error (px)\n");
  for (double sigma : { 0.1, 0.3, 1.0 })
  {
    std::mt19937 random(3);
    std::vector<cal::BoardView> views;
    for (const auto& pose : BoardPoses(20, 40.0, 25.0, 4))
    {
      views.push_back(ProjectView(truth, board, pose, sigma, random));
    }
    const cal::CameraCalibrationResult r = cal::CalibrateCamera(views, 640, 480);
    const double fxError = 100.0 * RelativeError(r.Camera.Intrinsics(0, 0), truth.Intrinsics(0, 0));
    std::printf("  %17.1f | %21.4f | %12.4f | %13.3f\n", sigma, r.RmsReprojectionError, fxError,
      r.Camera.Intrinsics(0, 2) - truth.Intrinsics(0, 2));
    const double p = 4 + 5 + 6 * 20, n = 54 * 20;
    EXPECT_NEAR(r.RmsReprojectionError, sigma * std::sqrt(2.0 * (1.0 - p / (2.0 * n))), 0.05 * sigma);
    EXPECT_LT(fxError, 2.0 * sigma);
  }
}

// Rendered views at 250 mm and, tilted, at 500 mm (squares of 15-30 px):
// the fixed 11 px window and the adaptive one against the true corners.
TEST(CameraCalibration, DetectsRenderedChessboardCorners)
{
  cal::CameraModel camera = TrueCamera(false);
  cal::BoardSpec board;
  board.Columns = 9;
  board.Rows = 6;
  board.SquareSize = 10.0;
  double offset = 0.0;
  const double ppm = 8.0;
  const cv::Mat image = ChessboardImage(board, ppm, offset);
  calibtest::TemporaryFolder dir;
  auto poses = BoardPoses(4, 40.0, 25.0, 5);
  for (auto& pose : BoardPoses(4, 40.0, 25.0, 6))
  {
    pose(2, 3) += 250.0;
    poses.push_back(pose);
  }
  std::mt19937 random(0);
  std::printf("  view | distance (mm) | corner RMS error, window 11 (px) | adaptive window (px)\n");
  double sum11 = 0.0, sumAdaptive = 0.0;
  int count = 0;
  for (std::size_t i = 0; i < poses.size(); ++i)
  {
    const std::string path = dir.File("view" + std::to_string(i) + ".png");
    cv::imwrite(path, RenderView(image, ppm, offset, camera, poses[i]));
    const cal::BoardView truth = ProjectView(camera, board, poses[i], 0.0, random);
    double rms[2] = { 0.0, 0.0 };
    for (int pass = 0; pass < 2; ++pass)
    {
      cal::DetectionOptions options;
      options.SubpixelWindow = pass == 0 ? 11 : 0;
      const cal::DetectionResult d = cal::DetectBoard(path, board, options);
      ASSERT_TRUE(d.Found) << path;
      EXPECT_EQ(d.Width, 640);
      ASSERT_EQ(d.View.ImagePoints.size(), 54u);
      // OpenCV may number the corners from either end of the board.
      double forward = 0.0, backward = 0.0;
      for (std::size_t k = 0; k < 54; ++k)
      {
        forward += (d.View.ImagePoints[k] - truth.ImagePoints[k]).squaredNorm();
        backward += (d.View.ImagePoints[k] - truth.ImagePoints[53 - k]).squaredNorm();
      }
      rms[pass] = std::sqrt(std::min(forward, backward) / 54.0);
    }
    std::printf("  %4zu | %13.0f | %32.3f | %20.3f\n", i, poses[i](2, 3), rms[0], rms[1]);
    sum11 += rms[0] * rms[0];
    sumAdaptive += rms[1] * rms[1];
    ++count;
    EXPECT_LT(rms[1], 0.2) << path;
  }
  EXPECT_LT(std::sqrt(sumAdaptive / count), 0.1);
  EXPECT_LT(std::sqrt(sum11 / count), 0.3);
}

TEST(CameraCalibration, CharucoFromRenderedViews)
{
  cal::CameraModel camera = TrueCamera(false);
  cal::BoardSpec board;
  board.Type = cal::BoardType::ChArUco;
  board.Columns = 7;
  board.Rows = 5;
  board.SquareSize = 12.0;
  board.MarkerSize = 9.0;
  board.Dictionary = "DICT_4X4_50";
  calibtest::TemporaryFolder dir;
  const double ppm = 10.0;
  // The drawn board fills the image exactly (no margin), so board (0, 0) mm
  // is the corner of the first pixel: its centre is at 0.5 / ppm mm.
  cal::WriteCharucoBoardImage(board, static_cast<int>(7 * 12 * ppm), static_cast<int>(5 * 12 * ppm), 0, dir.File("board.png"));
  const cv::Mat image = cv::imread(dir.File("board.png"), cv::IMREAD_GRAYSCALE);
  ASSERT_FALSE(image.empty());
  std::vector<cal::BoardView> views;
  std::mt19937 random(0);
  const auto poses = BoardPoses(10, 42.0, 30.0, 6);
  double sum = 0.0;
  std::size_t corners = 0;
  for (std::size_t i = 0; i < poses.size(); ++i)
  {
    const std::string path = dir.File("charuco" + std::to_string(i) + ".png");
    cv::imwrite(path, RenderView(image, ppm, -0.5 / ppm, camera, poses[i]));
    const cal::DetectionResult d = cal::DetectBoard(path, board);
    ASSERT_TRUE(d.Found) << path;
    for (std::size_t k = 0; k < d.View.Ids.size(); ++k)
    {
      EXPECT_LT((d.View.ObjectPoints[k] - board.CornerPosition(d.View.Ids[k])).norm(), 1e-4);
      const Eigen::Vector2d truth = camera.Project(d.View.ObjectPoints, poses[i])[k];
      sum += (d.View.ImagePoints[k] - truth).squaredNorm();
      ++corners;
    }
    views.push_back(d.View);
  }
  std::printf("  ChArUco corner RMS error against the truth: %.3f px over %zu corners\n", std::sqrt(sum / corners), corners);
  // OpenCV draws the board with its own pixel rounding (up to about a pixel
  // at the far edge of the drawing), so the corners are compared loosely; the
  // calibration below shows they are self-consistent to a tenth of a pixel.
  EXPECT_LT(std::sqrt(sum / static_cast<double>(corners)), 1.0);
  cal::CameraCalibrationOptions options;
  options.DistortionCoefficients = 4;
  const cal::CameraCalibrationResult r = cal::CalibrateCamera(views, 640, 480, options);
  std::printf("  ChArUco synthetic: fx %.2f (true 800), fy %.2f (805), cx %.2f (330), cy %.2f (235), RMS %.3f px\n",
    r.Camera.Intrinsics(0, 0), r.Camera.Intrinsics(1, 1), r.Camera.Intrinsics(0, 2), r.Camera.Intrinsics(1, 2),
    r.RmsReprojectionError);
  EXPECT_LT(RelativeError(r.Camera.Intrinsics(0, 0), 800.0), 0.01);
  EXPECT_LT(RelativeError(r.Camera.Intrinsics(1, 1), 805.0), 0.01);
  EXPECT_LT(std::abs(r.Camera.Intrinsics(0, 2) - 330.0), 5.0);
  EXPECT_LT(r.RmsReprojectionError, 0.2);
}

// OpenCV's sample stereo pairs against SciKit-Surgery's reference calibration.
TEST(CameraCalibration, OpenCVStereoSampleMatchesSciKitSurgeryReference)
{
  CALIB_REQUIRE_DATA("opencv_stereo_chessboard_left_right/left01.jpg");
  const std::string folder = calibtest::SharedData("opencv_stereo_chessboard_left_right");
  cal::BoardSpec board;
  board.Columns = 9;
  board.Rows = 6;
  board.SquareSize = 1.0;
  std::vector<cal::BoardView> left, right;
  for (const std::string& l : Files(folder, "left", ".jpg"))
  {
    const std::string r = folder + "/right" + l.substr(l.rfind("left") + 4);
    const cal::DetectionResult dl = cal::DetectBoard(l, board);
    const cal::DetectionResult dr = cal::DetectBoard(r, board);
    if (dl.Found && dr.Found)
    {
      left.push_back(dl.View);
      right.push_back(dr.View);
    }
  }
  EXPECT_GE(left.size(), 10u);
  cal::StereoCalibrationOptions options;
  options.Mono.DistortionCoefficients = 4;
  const cal::StereoCalibrationResult r = cal::CalibrateStereo(left, right, 640, 480, options);
  const std::string ref = folder + "/reference_sksurgeryimage/";
  const cal::CameraModel refLeft = cal::ReadCameraModel(ref + "calib.left.intrinsic.xml");
  const cal::CameraModel refRight = cal::ReadCameraModel(ref + "calib.right.intrinsic.xml");
  std::printf("  %zu pairs, stereo RMS reprojection %.4f px (left mono %.4f, right mono %.4f)\n", r.PairNames.size(),
    r.RmsReprojectionError, r.Left.RmsReprojectionError, r.Right.RmsReprojectionError);
  std::printf("  parameter | ours | reference | difference (%%)\n");
  const char* names[] = { "fx", "fy", "cx", "cy" };
  const int rows[] = { 0, 1, 0, 1 };
  const int cols[] = { 0, 1, 2, 2 };
  for (int side = 0; side < 2; ++side)
  {
    const cal::CameraModel& ours = side == 0 ? r.Stereo.Left : r.Stereo.Right;
    const cal::CameraModel& theirs = side == 0 ? refLeft : refRight;
    for (int k = 0; k < 4; ++k)
    {
      const double a = ours.Intrinsics(rows[k], cols[k]), b = theirs.Intrinsics(rows[k], cols[k]);
      std::printf("  %s %s | %.3f | %.3f | %.3f\n", side == 0 ? "left" : "right", names[k], a, b,
        100.0 * RelativeError(a, b));
      EXPECT_LT(RelativeError(a, b), 0.01) << (side == 0 ? "left " : "right ") << names[k];
    }
  }
  const Eigen::Vector3d t = r.Stereo.LeftToRight.topRightCorner<3, 1>();
  std::printf("  left-to-right translation (squares): %.4f %.4f %.4f, baseline %.4f squares\n", t.x(), t.y(), t.z(),
    r.Stereo.Baseline());
  EXPECT_LT(r.RmsReprojectionError, 1.0);
  // Rectification: the epipolar lines become rows (P2 carries the baseline along x).
  const cal::StereoRectification rect = cal::RectifyStereo(r.Stereo, 0.0);
  EXPECT_NEAR(rect.RightProjection(1, 3), 0.0, 1e-9);
  EXPECT_NEAR(std::abs(rect.RightProjection(0, 3) / rect.RightProjection(0, 0)), r.Stereo.Baseline(), 1e-6);
  // A corner seen in both views lands on the same rectified row.
  auto rectify = [](const cal::CameraModel& c, const Eigen::Matrix3d& rot, const Eigen::Matrix<double, 3, 4>& p,
                   const Eigen::Vector2d& pixel) {
    const Eigen::Vector2d n = c.Normalize({ pixel }).front();
    const Eigen::Vector3d ray = rot * Eigen::Vector3d(n.x(), n.y(), 1.0);
    const Eigen::Vector3d h = p.leftCols<3>() * ray;
    return Eigen::Vector2d(h.x() / h.z(), h.y() / h.z());
  };
  double worstRow = 0.0;
  for (std::size_t k = 0; k < left[0].ImagePoints.size(); ++k)
  {
    const Eigen::Vector2d a = rectify(r.Stereo.Left, rect.LeftRotation, rect.LeftProjection, left[0].ImagePoints[k]);
    const Eigen::Vector2d b = rectify(r.Stereo.Right, rect.RightRotation, rect.RightProjection, right[0].ImagePoints[k]);
    worstRow = std::max(worstRow, std::abs(a.y() - b.y()));
  }
  std::printf("  rectified row difference, pair 1: max %.3f px\n", worstRow);
  EXPECT_LT(worstRow, 1.5);
}

// BARD: the stored per-view corners give back the stored intrinsics; corners
// detected in the images ourselves do as well.
TEST(CameraCalibration, BardWebcamMatchesStoredIntrinsics)
{
  CALIB_REQUIRE_DATA("bard_webcam_chessboard_calib_640x480/calib.intrinsics.txt");
  const std::string folder = calibtest::SharedData("bard_webcam_chessboard_calib_640x480/");
  const cal::CameraModel stored = cal::ReadCameraModel(folder + "calib.intrinsics.txt");
  std::vector<cal::BoardView> fromFiles, detected, detectedAdaptive;
  cal::BoardSpec board;
  board.Columns = 14;
  board.Rows = 10;
  board.SquareSize = 6.0;
  for (int i = 0; i < 12; ++i)
  {
    const std::string n = std::to_string(i);
    const Eigen::MatrixXd ids = cal::ReadMatrixText(folder + "calib.ids." + n + ".txt");
    const Eigen::MatrixXd object = cal::ReadMatrixText(folder + "calib.object_points." + n + ".txt");
    const Eigen::MatrixXd image = cal::ReadMatrixText(folder + "calib.image_points." + n + ".txt");
    cal::BoardView v;
    v.Name = "view " + n;
    for (Eigen::Index k = 0; k < ids.rows(); ++k)
    {
      v.Ids.push_back(static_cast<int>(ids(k, 0)));
      v.ObjectPoints.emplace_back(object(k, 0), object(k, 1), object(k, 2));
      v.ImagePoints.emplace_back(image(k, 0), image(k, 1));
    }
    fromFiles.push_back(v);
    const cal::DetectionResult d = cal::DetectBoard(folder + "calib.images." + n + ".png", board);
    if (d.Found)
    {
      detected.push_back(d.View);
    }
    cal::DetectionOptions adaptive;
    adaptive.SubpixelWindow = 0;
    const cal::DetectionResult a = cal::DetectBoard(folder + "calib.images." + n + ".png", board, adaptive);
    if (a.Found)
    {
      detectedAdaptive.push_back(a.View);
    }
  }
  EXPECT_GE(detected.size(), 10u);
  std::printf("  source | views | fx | fy | cx | cy | RMS (px) | worst intrinsic difference (%%)\n");
  const char* sources[] = { "stored corners", "detected corners", "detected, adaptive window" };
  for (int pass = 0; pass < 3; ++pass)
  {
    const auto& views = pass == 0 ? fromFiles : pass == 1 ? detected : detectedAdaptive;
    const cal::CameraCalibrationResult r = cal::CalibrateCamera(views, 640, 480);
    double worst = 0.0;
    for (int k = 0; k < 4; ++k)
    {
      const int row = k == 1 || k == 3 ? 1 : 0, col = k < 2 ? k : 2;
      worst = std::max(worst, RelativeError(r.Camera.Intrinsics(row, col), stored.Intrinsics(row, col)));
    }
    std::printf("  %s | %zu | %.2f | %.2f | %.2f | %.2f | %.4f | %.3f\n", sources[pass],
      views.size(), r.Camera.Intrinsics(0, 0), r.Camera.Intrinsics(1, 1), r.Camera.Intrinsics(0, 2),
      r.Camera.Intrinsics(1, 2), r.RmsReprojectionError, 100.0 * worst);
    if (pass < 2)
    {
      EXPECT_LT(worst, 0.02) << sources[pass];
    }
  }
}

TEST(CameraCalibration, RefusesBadInput)
{
  cal::BoardSpec board;
  calibtest::TemporaryFolder dir;
  std::ofstream(dir.File("notes.txt")) << "not an image\n";
  try
  {
    cal::DetectBoard(dir.File("notes.txt"), board);
    FAIL();
  }
  catch (const std::runtime_error& e)
  {
    EXPECT_NE(std::string(e.what()).find("is not a readable image"), std::string::npos) << e.what();
  }
  // A blank image has no board.
  cv::imwrite(dir.File("blank.png"), cv::Mat(480, 640, CV_8U, cv::Scalar(128)));
  EXPECT_FALSE(cal::DetectBoard(dir.File("blank.png"), board).Found);

  std::mt19937 random(0);
  std::vector<cal::BoardView> two;
  for (const auto& pose : BoardPoses(2, 40, 25, 9))
  {
    two.push_back(ProjectView(TrueCamera(false), board, pose, 0.0, random));
  }
  try
  {
    cal::CalibrateCamera(two, 640, 480);
    FAIL();
  }
  catch (const std::invalid_argument& e)
  {
    EXPECT_NE(std::string(e.what()).find("at least 3 views with the board found, got 2"), std::string::npos) << e.what();
  }
  std::vector<cal::BoardView> three = two;
  three.push_back(two[0]);
  try
  {
    cal::CalibrateStereo(three, two, 640, 480);
    FAIL();
  }
  catch (const std::invalid_argument& e)
  {
    EXPECT_NE(std::string(e.what()).find("3 left views but 2 right views"), std::string::npos) << e.what();
  }
  three[1].ImagePoints.pop_back();
  try
  {
    cal::CalibrateCamera(three, 640, 480);
    FAIL();
  }
  catch (const std::invalid_argument& e)
  {
    EXPECT_NE(std::string(e.what()).find("the counts must match"), std::string::npos) << e.what();
  }
  EXPECT_THROW(cal::CalibrateCamera(two, 0, 480), std::invalid_argument);
  int c = 0, r = 0;
  EXPECT_THROW(cal::ParseBoardSize("9by6", c, r), std::invalid_argument);
  cal::ParseBoardSize("14x10", c, r);
  EXPECT_EQ(c, 14);
  EXPECT_EQ(r, 10);
  cal::BoardSpec charuco;
  charuco.Type = cal::BoardType::ChArUco;
  charuco.Columns = 20;
  charuco.Rows = 20;
  charuco.SquareSize = 10;
  charuco.MarkerSize = 7;
  try
  {
    charuco.Validate();
    FAIL();
  }
  catch (const std::invalid_argument& e)
  {
    EXPECT_NE(std::string(e.what()).find("needs 200 markers"), std::string::npos) << e.what();
  }
}

TEST(CameraCalibration, WrongBoardSizeIsNotFound)
{
  CALIB_REQUIRE_DATA("opencv_stereo_chessboard_left_right/left01.jpg");
  cal::BoardSpec wrong;
  wrong.Columns = 13;
  wrong.Rows = 10;
  EXPECT_FALSE(cal::DetectBoard(calibtest::SharedData("opencv_stereo_chessboard_left_right/left01.jpg"), wrong).Found);
}

// The whole hand-eye chain from pictures: a tracked camera looking at a fixed
// chessboard, views rendered from known poses, corners detected, board poses
// by solvePnP, then AX = XB; X comes back to a fraction of a degree and a
// millimetre, and the board projects through the tracked chain onto the
// detected corners.
TEST(CameraCalibration, HandEyeFromRenderedViews)
{
  const cal::CameraModel camera = TrueCamera(false);
  cal::BoardSpec board;
  board.Columns = 9;
  board.Rows = 6;
  board.SquareSize = 10.0;
  double offset = 0.0;
  const double ppm = 8.0;
  const cv::Mat image = ChessboardImage(board, ppm, offset);
  const Eigen::Matrix4d x = calibtest::Rigid(calibtest::AxisAngle(100.0, { 0.3, 1.0, 0.2 }), { 10.0, -20.0, 120.0 });
  const Eigen::Matrix4d boardToReference = calibtest::Rigid(calibtest::AxisAngle(15.0, { 0, 0, 1 }), { 100.0, 50.0, -30.0 });
  calibtest::TemporaryFolder dir;
  std::vector<Eigen::Matrix4d> markers, boards;
  std::vector<cal::Points3> object;
  std::vector<cal::Pixels> pixels;
  const auto views = BoardPoses(10, 40.0, 25.0, 11);
  for (std::size_t i = 0; i < views.size(); ++i)
  {
    // The marker pose that puts the board at views[i] in the camera.
    const Eigen::Matrix4d marker = boardToReference * cal::InvertRigid(views[i]) * cal::InvertRigid(x);
    const std::string path = dir.File("handeye" + std::to_string(i) + ".png");
    cv::imwrite(path, RenderView(image, ppm, offset, camera, views[i]));
    const cal::DetectionResult d = cal::DetectBoard(path, board);
    ASSERT_TRUE(d.Found) << path;
    markers.push_back(marker);
    boards.push_back(cal::EstimateBoardPose(camera, d.View));
    object.push_back(d.View.ObjectPoints);
    pixels.push_back(d.View.ImagePoints);
  }
  cal::Points3 corners;
  for (int id = 0; id < board.CornerCount(); ++id)
  {
    corners.push_back(board.CornerPosition(id));
  }
  for (const std::string& method : { std::string("tsai"), std::string("daniilidis") })
  {
    cal::HandEyeOptions options;
    options.Method = cal::HandEyeMethodFromString(method);
    cal::HandEyeResult r = cal::CalibrateHandEye(markers, boards, corners, options);
    cal::AddProjectionErrors(r, camera, markers, object, pixels);
    const Eigen::Matrix3d dr = r.CameraToMarker.topLeftCorner<3, 3>().transpose() * x.topLeftCorner<3, 3>();
    const double rotation = Eigen::AngleAxisd(dr).angle() * 180.0 / M_PI;
    const double translation = (r.CameraToMarker.topRightCorner<3, 1>() - x.topRightCorner<3, 1>()).norm();
    std::printf("  hand-eye from images (%s): X rotation error %.4f deg, translation error %.3f mm, "
                "reconstruction RMS %.3f mm, projection RMS %.3f px\n",
      method.c_str(), rotation, translation, r.RmsReconstructionError, r.RmsProjectionError);
    EXPECT_LT(rotation, 0.2) << method;
    EXPECT_LT(translation, 1.0) << method;
    EXPECT_LT(r.RmsProjectionError, 1.0) << method;
  }
}
