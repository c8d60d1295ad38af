// `lapnav calibrate pivot|camera|stereo|handeye` as a user runs them: known
// answers from generated pose files, the real PLUS stylus recording, the BARD
// webcam and OpenCV stereo sets against their stored calibrations, and the
// refusals (exit 1) and usage errors (exit 2) with their messages.
#include "MRMLTestUtilities.h"
#include "lapnavTestRunner.h"

#include <Eigen/Geometry>

#include <nlohmann/json.hpp>

#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <random>
#include <sstream>
#include <vector>

using lapnavtest::Lapnav;
using lapnavtest::Q;
using lapnavtest::RunResult;

namespace
{
Eigen::Matrix4d Rigid(double degrees, const Eigen::Vector3d& axis, const Eigen::Vector3d& t)
{
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m.topLeftCorner<3, 3>() = Eigen::AngleAxisd(degrees * M_PI / 180.0, axis.normalized()).toRotationMatrix();
  m.topRightCorner<3, 1>() = t;
  return m;
}

Eigen::Matrix4d Inverse(const Eigen::Matrix4d& m)
{
  Eigen::Matrix4d i = Eigen::Matrix4d::Identity();
  i.topLeftCorner<3, 3>() = m.topLeftCorner<3, 3>().transpose();
  i.topRightCorner<3, 1>() = -m.topLeftCorner<3, 3>().transpose() * m.topRightCorner<3, 1>();
  return i;
}

void WriteMatrix(const std::string& path, const Eigen::Matrix4d& m)
{
  std::ofstream out(path);
  out << std::setprecision(17);
  for (int r = 0; r < 4; ++r)
  {
    out << m(r, 0) << " " << m(r, 1) << " " << m(r, 2) << " " << m(r, 3) << "\n";
  }
}

Eigen::Matrix4d ReadMatrix(const std::string& path)
{
  std::ifstream in(path);
  Eigen::Matrix4d m;
  for (int i = 0; i < 16; ++i)
  {
    in >> m(i / 4, i % 4);
  }
  EXPECT_TRUE(static_cast<bool>(in)) << path;
  return m;
}

Eigen::Vector3d Vec(const nlohmann::json& j)
{
  return { j[0].get<double>(), j[1].get<double>(), j[2].get<double>() };
}

const Eigen::Vector3d Tip(108.0, 8.0, -3.0);
const Eigen::Vector3d Pivot(20.0, -40.0, 130.0);

// Poses rotating about the pivot within a cone of `degrees`, written as
// pose.N.txt (10 after 9: the command sorts names naturally).
void WritePivotPoses(const std::string& folder, int n, double degrees)
{
  std::filesystem::create_directories(folder);
  std::mt19937 random(7);
  std::normal_distribution<double> normal(0.0, 1.0);
  std::uniform_real_distribution<double> angle(0.0, degrees);
  for (int i = 0; i < n; ++i)
  {
    Eigen::Matrix4d m = Rigid(angle(random), { normal(random), normal(random), normal(random) }, Eigen::Vector3d::Zero());
    m.topRightCorner<3, 1>() = Pivot - m.topLeftCorner<3, 3>() * Tip;
    WriteMatrix(folder + "/pose." + std::to_string(i) + ".txt", m);
  }
}

std::string Data(const std::string& relative)
{
  return mrmltest::SharedDataPath(relative);
}
} // namespace

TEST(CalibrateCLI, PivotRecoversKnownTipFromPoseFolder)
{
  mrmltest::TemporaryDirectory dir;
  WritePivotPoses(dir.File("poses"), 30, 40.0);
  RunResult r = Lapnav("calibrate pivot --poses " + Q(dir.File("poses")) + " --out " + Q(dir.File("tip.4x4")) + " --json", dir);
  ASSERT_EQ(r.ExitCode, 0) << r.Err;
  const nlohmann::json doc = nlohmann::json::parse(r.Out);
  EXPECT_LT((Vec(doc["tipOffset"]) - Tip).norm(), 1e-6);
  EXPECT_LT((Vec(doc["pivotPoint"]) - Pivot).norm(), 1e-6);
  EXPECT_LT(doc["rmsDistance3D"].get<double>(), 1e-6);
  EXPECT_EQ(doc["poses"].get<int>(), 30);
  EXPECT_LT((ReadMatrix(dir.File("tip.4x4")).topRightCorner<3, 1>() - Tip).norm(), 1e-6);

  RunResult ransac = Lapnav("calibrate pivot --poses " + Q(dir.File("poses")) + " --method ransac --threshold 0.5", dir);
  ASSERT_EQ(ransac.ExitCode, 0) << ransac.Err;
  EXPECT_NE(ransac.Out.find("Tip offset (tool frame, mm):          108.000      8.000     -3.000"), std::string::npos)
    << ransac.Out;
  EXPECT_NE(ransac.Out.find("inlier threshold 0.50 mm"), std::string::npos) << ransac.Out;
}

struct CliRefusal
{
  const char* Name;
  std::string Args; // "{dir}" stands for the temporary folder
  int ExitCode;
  const char* Phrase;
};

class CalibrateCLIRefusals : public ::testing::TestWithParam<CliRefusal>
{
};

TEST_P(CalibrateCLIRefusals, ExitWithMessage)
{
  const CliRefusal& c = GetParam();
  mrmltest::TemporaryDirectory dir;
  WritePivotPoses(dir.File("small"), 20, 5.0);
  WritePivotPoses(dir.File("poses"), 20, 40.0);
  std::filesystem::create_directories(dir.File("images"));
  std::ofstream(dir.File("images/notes.png")) << "not an image";
  std::string args = c.Args;
  for (std::size_t at; (at = args.find("{dir}")) != std::string::npos;)
  {
    args.replace(at, 5, dir.Path());
  }
  for (std::size_t at; (at = args.find("{data}")) != std::string::npos;)
  {
    const std::string data = Data("opencv_stereo_chessboard_left_right");
    if (data.empty())
    {
      GTEST_SKIP() << "shared data set missing: opencv_stereo_chessboard_left_right";
    }
    args.replace(at, 6, data);
  }
  RunResult r = Lapnav(args, dir);
  EXPECT_EQ(r.ExitCode, c.ExitCode) << c.Name << "\n" << r.Out << r.Err;
  EXPECT_NE(r.Err.find(c.Phrase), std::string::npos) << c.Name << ": " << r.Err;
}

INSTANTIATE_TEST_SUITE_P(Cases, CalibrateCLIRefusals,
  ::testing::Values(
    CliRefusal{ "too little rotation", "calibrate pivot --poses '{dir}/small'", 1, "below the 15.000 degrees needed" },
    CliRefusal{ "missing poses", "calibrate pivot --poses '{dir}/absent'", 1, "file does not exist" },
    CliRefusal{ "pivots without ransac", "calibrate pivot --poses '{dir}/poses' --pivots 3", 2, "add --method ransac" },
    CliRefusal{ "unknown method", "calibrate pivot --poses '{dir}/poses' --method svd", 2, "unknown pivot method 'svd'" },
    CliRefusal{ "not an image", "calibrate camera --images '{dir}/images' --corners 9x6 --square 1 --out '{dir}/o'", 1,
      "is not a readable image" },
    CliRefusal{ "no images", "calibrate camera --images '{dir}/none*.png' --corners 9x6 --square 1 --out '{dir}/o'", 1,
      "no images found" },
    CliRefusal{ "board not found", "calibrate camera --images '{data}/left0[1-4].jpg' --corners 13x10 --square 1 --out '{dir}/o'", 1,
      "board not found in enough images: 0 of 4" },
    CliRefusal{ "too few views", "calibrate camera --images '{data}/left0[12].jpg' --corners 9x6 --square 1 --out '{dir}/o'", 1,
      "2 of 2 show the chessboard 9x6 inner corners, 1.00 mm squares, at least 3 are needed" },
    CliRefusal{ "mismatched pairs", "calibrate stereo --left '{data}/left0*.jpg' --right '{data}/right1*.jpg' --corners 9x6 --square 1 --out '{dir}/o'", 1,
      "9 left images but 4 right images" },
    CliRefusal{ "bad board size", "calibrate camera --images '{dir}/images' --corners 9by6 --out '{dir}/o'", 2,
      "is not COLUMNSxROWS" },
    CliRefusal{ "bad hand-eye method", "calibrate handeye --tracking '{dir}/poses' --board-poses '{dir}/poses' --method zhang", 2,
      "unknown hand-eye method 'zhang'" },
    CliRefusal{ "hand-eye counts", "calibrate handeye --tracking '{dir}/poses' --board-poses '{dir}/small/pose.1.txt'", 1,
      "20 tracked poses but 1 board poses" }));

// The PLUS recording touches the 8 landmarks of the fCal 2.0 phantom by
// pivoting: 8 pivots found, one tip near the configuration's stored one, and
// the pivots (reference frame) are the phantom's landmarks (phantom frame) up
// to a rigid motion.
TEST(CalibrateCLI, PivotOnPlusRecordingFindsTheEightLandmarks)
{
  LAPNAV_REQUIRE_SHARED_DATA(folder, "plus_tracked_stylus_landmarks");
  mrmltest::TemporaryDirectory dir;
  RunResult r = Lapnav("calibrate pivot --poses " + Q(folder + "/EightLandmarkPointsTrackedForPhantomRegistration.igs.mha") +
      " --method ransac --pivots 8 --plus-config " + Q(folder + "/PlusDeviceSet_fCal_Sim_RecordPhantomLandmarks.xml") +
      " --json",
    dir);
  if (r.Err.find("needs the tracking library") != std::string::npos)
  {
    GTEST_SKIP() << r.Err;
  }
  ASSERT_EQ(r.ExitCode, 0) << r.Err;
  const nlohmann::json doc = nlohmann::json::parse(r.Out);
  ASSERT_EQ(doc["pivotPoints"].size(), 8u);
  EXPECT_LT(doc["tipOffsetDifference"].get<double>(), 2.5);
  EXPECT_LT(doc["rmsDistance3D"].get<double>(), 1.0);
  // PhantomDefinition/Landmarks of the configuration, #1 to #8 (mm).
  const std::vector<Eigen::Vector3d> phantom = { { 104.3, 5.0, 20.0 }, { 104.3, 45.0, 20.0 }, { 104.3, 45.0, 0.0 },
    { 104.3, -5.0, 0.0 }, { -34.3, 45.0, 15.0 }, { -34.3, -5.0, 20.0 }, { -34.3, -5.0, 0.0 }, { -34.3, 45.0, 0.0 } };
  std::vector<Eigen::Vector3d> found;
  for (const auto& p : doc["pivotPoints"])
  {
    found.push_back(Vec(p["position"]));
  }
  // The recording touches them in the phantom's numbering (PLUS's phantom
  // registration test): a rigid fit of the landmarks onto the pivots
  // (Umeyama, no scale) leaves the fiducial registration error.
  Eigen::Matrix<double, 3, 8> from, to;
  for (int i = 0; i < 8; ++i)
  {
    from.col(i) = phantom[static_cast<std::size_t>(i)];
    to.col(i) = found[static_cast<std::size_t>(i)];
  }
  const Eigen::Matrix4d t = Eigen::umeyama(from, to, false);
  double sum = 0.0, worst = 0.0;
  for (int i = 0; i < 8; ++i)
  {
    const double e = (t.topLeftCorner<3, 3>() * from.col(i) + t.topRightCorner<3, 1>() - to.col(i)).norm();
    sum += e * e;
    worst = std::max(worst, e);
  }
  std::printf("  phantom landmarks onto the pivots: FRE %.3f mm, worst %.3f mm\n", std::sqrt(sum / 8.0), worst);
  EXPECT_LT(std::sqrt(sum / 8.0), 2.0);
}

TEST(CalibrateCLI, CameraOnBardMatchesStoredIntrinsics)
{
  LAPNAV_REQUIRE_SHARED_DATA(folder, "bard_webcam_chessboard_calib_640x480");
  mrmltest::TemporaryDirectory dir;
  RunResult points = Lapnav("calibrate camera --points " + Q(folder) + " --size 640x480 --out " + Q(dir.File("p")) +
      " --reference " + Q(folder + "/calib.intrinsics.txt") + " --json",
    dir);
  ASSERT_EQ(points.ExitCode, 0) << points.Err;
  const nlohmann::json p = nlohmann::json::parse(points.Out);
  EXPECT_LT(p["reference"]["worstDifferencePercent"].get<double>(), 0.01);
  EXPECT_EQ(p["views"].size(), 12u);

  RunResult images = Lapnav("calibrate camera --images " + Q(folder + "/calib.images.*.png") +
      " --corners 14x10 --square 6 --out " + Q(dir.File("i")) + " --reference " + Q(folder + "/calib.intrinsics.txt"),
    dir);
  ASSERT_EQ(images.ExitCode, 0) << images.Err;
  EXPECT_NE(images.Out.find("Found the board in 12 of 12 images (640x480)"), std::string::npos) << images.Out;
  for (const std::string f : { "calib.intrinsics.txt", "calib.distortion.txt", "calib.yml", "calib.extrinsics.11.txt" })
  {
    EXPECT_TRUE(std::filesystem::exists(dir.File("i/" + f))) << f;
  }
  // Our intrinsics within 2 % of the stored ones.
  std::ifstream k(dir.File("i/calib.intrinsics.txt"));
  double v[9];
  for (double& x : v)
  {
    k >> x;
  }
  EXPECT_NEAR(v[0], 608.67179504, 0.02 * 608.67179504);
  EXPECT_NEAR(v[4], 606.13421375, 0.02 * 606.13421375);
  EXPECT_NEAR(v[2], 323.12263928, 0.02 * 323.12263928);
  EXPECT_NEAR(v[5], 231.29247171, 0.02 * 231.29247171);
}

TEST(CalibrateCLI, StereoOnOpenCVSampleMatchesReference)
{
  LAPNAV_REQUIRE_SHARED_DATA(folder, "opencv_stereo_chessboard_left_right");
  mrmltest::TemporaryDirectory dir;
  const std::string ref = folder + "/reference_sksurgeryimage/";
  RunResult r = Lapnav("calibrate stereo --left " + Q(folder + "/left*.jpg") + " --right " + Q(folder + "/right*.jpg") +
      " --corners 9x6 --square 1 --distortion 4 --out " + Q(dir.File("s")) + " --reference-left " +
      Q(ref + "calib.left.intrinsic.xml") + " --reference-right " + Q(ref + "calib.right.intrinsic.xml") + " --json",
    dir);
  ASSERT_EQ(r.ExitCode, 0) << r.Err;
  const nlohmann::json doc = nlohmann::json::parse(r.Out);
  EXPECT_LT(doc["referenceLeft"]["worstDifferencePercent"].get<double>(), 1.0);
  EXPECT_LT(doc["referenceRight"]["worstDifferencePercent"].get<double>(), 1.0);
  EXPECT_LT(doc["rmsReprojectionError"].get<double>(), 1.0);
  // About 3.3 squares between the cameras, the right camera on +x of the left.
  EXPECT_NEAR(doc["baseline"].get<double>(), 3.34, 0.05);
  EXPECT_LT(doc["leftToRight"][0][3].get<double>(), 0.0);
  for (const std::string f : { "calib.left.intrinsics.txt", "calib.right.distortion.txt", "calib.l2r.4x4",
         "calib.stereo.yml", "calib.rectification.yml" })
  {
    EXPECT_TRUE(std::filesystem::exists(dir.File("s/" + f))) << f;
  }
}

TEST(CalibrateCLI, HandEyeRecoversKnownCameraToMarker)
{
  mrmltest::TemporaryDirectory dir;
  std::filesystem::create_directories(dir.File("tracking"));
  std::filesystem::create_directories(dir.File("boards"));
  const Eigen::Matrix4d x = Rigid(95.0, { 0.2, 1.0, -0.3 }, { 5.0, 30.0, 150.0 });
  const Eigen::Matrix4d boardToReference = Rigid(10.0, { 1, 0, 0 }, { 0.0, 0.0, -800.0 });
  std::mt19937 random(3);
  std::normal_distribution<double> normal(0.0, 1.0);
  for (int i = 0; i < 12; ++i)
  {
    const Eigen::Matrix4d marker =
      Rigid(10.0 + 3.0 * i, { normal(random), normal(random), normal(random) }, { 30.0 * normal(random), 30.0 * normal(random), -400.0 });
    WriteMatrix(dir.File("tracking/marker." + std::to_string(i) + ".txt"), marker);
    WriteMatrix(dir.File("boards/board." + std::to_string(i) + ".txt"), Inverse(marker * x) * boardToReference);
  }
  RunResult r = Lapnav("calibrate handeye --tracking " + Q(dir.File("tracking")) + " --board-poses " +
      Q(dir.File("boards")) + " --method park --out " + Q(dir.File("X.4x4")) + " --json",
    dir);
  ASSERT_EQ(r.ExitCode, 0) << r.Err;
  const nlohmann::json doc = nlohmann::json::parse(r.Out);
  EXPECT_EQ(doc["method"], "park");
  EXPECT_LT(doc["rmsReconstructionError"].get<double>(), 1e-5);
  EXPECT_LT((ReadMatrix(dir.File("X.4x4")) - x).cwiseAbs().maxCoeff(), 1e-6);

  std::filesystem::remove(dir.File("boards/board.11.txt"));
  RunResult fewer = Lapnav("calibrate handeye --tracking " + Q(dir.File("tracking")) + " --board-poses " + Q(dir.File("boards")), dir);
  EXPECT_EQ(fewer.ExitCode, 1);
  EXPECT_NE(fewer.Err.find("12 tracked poses but 11 board poses"), std::string::npos) << fewer.Err;
}
