// `lapnav reconstruct`, `lapnav overlay` and `lapnav projected-error` as a
// user runs them: real data sets, known answers (the stored chessboard pose
// against the detected corners; a 1 mm camera shift seen as 1 mm of
// projected error), refusals with exit 1 and usage errors with exit 2.
#include "MRMLTestUtilities.h"
#include "lapnavTestRunner.h"

#include "../../../Modules/Reconstruction/Testing/PlaneStereo.h"

#include "vtkMRMLPointCloudNode.h"
#include "vtkMRMLPointCloudStorageNode.h"

#include <vtkNew.h>
#include <vtkPoints.h>

#include <nlohmann/json.hpp>

#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <sstream>
#include <vector>

using lapnavtest::Lapnav;
using lapnavtest::Q;
using lapnavtest::RunResult;

namespace
{
const std::string Hamlyn = "hamlyn_heart_phantom_stereo";
const std::string Board = "sksvtk_stereo_chessboard_1095";

std::vector<std::vector<double>> ReadRows(const std::string& path)
{
  std::ifstream in(path);
  std::vector<std::vector<double>> rows;
  std::string line;
  while (std::getline(in, line))
  {
    std::istringstream fields(line);
    std::vector<double> row;
    double v;
    while (fields >> v)
    {
      row.push_back(v);
    }
    if (!row.empty())
    {
      rows.push_back(row);
    }
  }
  return rows;
}

/// A grey PGM (OpenCV reads it) of one value.
void WritePgm(const std::string& path, int w, int h, unsigned char value)
{
  std::ofstream out(path, std::ios::binary);
  out << "P5\n" << w << " " << h << "\n255\n";
  out << std::string(static_cast<std::size_t>(w) * h, static_cast<char>(value));
}

/// The board's corners (file coordinates, read as LPS like the .vtk model)
/// as a markups file, and the left camera's pose in the scene's RAS:
/// CameraToWorld = diag(-1, -1, 1) * inverse(BoardToCamera), shifted by `shift` mm.
void WriteBoardFiles(const std::string& data, const mrmltest::TemporaryDirectory& dir, double shiftX = 0.0)
{
  const auto corners = ReadRows(data + "/chessboard_14_10_3_no_ID.txt");
  nlohmann::json points = nlohmann::json::array();
  for (std::size_t i = 0; i < corners.size(); ++i)
  {
    points.push_back({ { "id", std::to_string(i + 1) }, { "label", "C" + std::to_string(i) },
      { "position", { corners[i][0], corners[i][1], corners[i][2] } }, { "positionStatus", "defined" } });
  }
  nlohmann::json doc = { { "@schema",
                           "https://raw.githubusercontent.com/slicer/slicer/master/Modules/Loadable/Markups/Resources/"
                           "Schema/markups-schema-v1.0.3.json#" },
    { "markups", { { { "type", "Fiducial" }, { "coordinateSystem", "LPS" }, { "controlPoints", points } } } } };
  mrmltest::WriteFile(dir.File("corners.mrk.json"), doc.dump());
  const auto e = ReadRows(data + "/left-1095.extrinsic.txt");
  // inverse of [R t] is [R^T, -R^T t]; then x and y change sign (LPS -> RAS).
  std::ostringstream pose;
  pose << std::setprecision(12);
  const double flip[3] = { -1.0, -1.0, 1.0 };
  for (int i = 0; i < 3; ++i)
  {
    double t = 0.0;
    for (int j = 0; j < 3; ++j)
    {
      t -= e[j][i] * e[j][3];
      pose << flip[i] * e[j][i] << " ";
    }
    pose << flip[i] * t + (i == 0 ? shiftX : 0.0) << "\n";
  }
  pose << "0 0 0 1\n";
  mrmltest::WriteFile(dir.File("pose.txt"), pose.str());
}

bool HasDisplay()
{
  const char* display = std::getenv("DISPLAY");
  return display && *display;
}
} // namespace

TEST(LapnavReconstruct, HamlynPairGivesAPlausibleCloud)
{
  LAPNAV_REQUIRE_SHARED_DATA(folder, Hamlyn);
  mrmltest::TemporaryDirectory dir;
  const RunResult r = Lapnav("reconstruct --left " + Q(folder + "/f7_dynamic_deint_L_0100.png") + " --right " +
      Q(folder + "/f7_dynamic_deint_R_0100.png") + " --calib " + Q(folder) + " --mask " +
      Q(folder + "/f7_dynamic_deint_mask_0100.png") + " --voxel 0.5 --out " + Q(dir.File("heart.ply")) + " --json",
    dir);
  ASSERT_EQ(r.ExitCode, 0) << r.Err;
  const nlohmann::json j = nlohmann::json::parse(r.Out);
  EXPECT_NEAR(j["baseline"].get<double>(), 5.52, 0.01);
  EXPECT_GT(j["validDisparities"].get<int>(), 0.9 * j["maskPixels"].get<int>());
  EXPECT_GT(j["medianDepth"].get<double>(), 30.0);
  EXPECT_LT(j["medianDepth"].get<double>(), 200.0);
  EXPECT_GT(j["points"].get<int>(), 1000);
  // The expected depth error grows with the square of the depth.
  const auto& curve = j["expectedDepthError"];
  EXPECT_NEAR(curve[3]["error"].get<double>() / curve[1]["error"].get<double>(), 4.0, 1e-9);
  EXPECT_GT(mrmltest::ReadFile(dir.File("heart.ply")).size(), 1000u);
}

TEST(LapnavReconstruct, RefusesBadInput)
{
  LAPNAV_REQUIRE_SHARED_DATA(folder, Hamlyn);
  LAPNAV_REQUIRE_SHARED_DATA(board, Board);
  mrmltest::TemporaryDirectory dir;
  const std::string left = Q(folder + "/f7_dynamic_deint_L_0100.png");
  const std::string right = Q(folder + "/f7_dynamic_deint_R_0100.png");
  const std::string calib = " --calib " + Q(folder);
  const std::string out = " --out " + Q(dir.File("c.ply"));
  struct Case
  {
    std::string Args;
    int Exit;
    std::string Phrase;
  };
  WritePgm(dir.File("empty_mask.pgm"), 360, 288, 0);
  WritePgm(dir.File("grey.pgm"), 360, 288, 128);
  mrmltest::WriteFile(dir.File("nocalib/readme.txt"), "nothing here");
  const Case cases[] = {
    { "--left " + left + " --right " + Q(board + "/right-1095.png") + calib + out, 1, "sizes differ" },
    { "--left " + left + " --right " + right + " --calib " + Q(dir.File("nocalib")) + out, 1, "holds no stereo calibration" },
    { "--left " + left + " --right " + right + " --calib " + Q(dir.File("missing")) + out, 1, "does not exist" },
    { "--left " + left + " --right " + right + calib + " --mask " + Q(dir.File("empty_mask.pgm")) + out, 1,
      "mask selects no pixel" },
    { "--left " + Q(dir.File("grey.pgm")) + " --right " + Q(dir.File("grey.pgm")) + calib + out, 1,
      "no valid disparity" },
    { "--left " + left + " --right " + right + calib + out + " --num-disparities 30", 1, "multiple of 16" },
    { "--right " + right + calib + out, 2, "--left" },
    { "--left " + left + " --right " + right + calib + out + " --method magic", 2, "midpoint or opencv" },
  };
  for (const Case& c : cases)
  {
    const RunResult r = Lapnav("reconstruct " + c.Args, dir);
    EXPECT_EQ(r.ExitCode, c.Exit) << c.Args << "\n" << r.Err;
    EXPECT_NE(r.Err.find(c.Phrase), std::string::npos) << c.Args << "\n" << r.Err;
  }
}

namespace
{
/// A 4x4 as the plain text that calib.l2r.txt and pose files use.
std::string MatrixText(const Eigen::Matrix4d& m)
{
  std::ostringstream s;
  s << std::setprecision(17);
  for (int r = 0; r < 4; ++r)
  {
    s << m(r, 0) << " " << m(r, 1) << " " << m(r, 2) << " " << m(r, 3) << "\n";
  }
  return s.str();
}

std::string RowMajor(const Eigen::Matrix4d& m)
{
  std::ostringstream s;
  s << std::setprecision(17);
  for (int r = 0; r < 4; ++r)
  {
    for (int c = 0; c < 4; ++c)
    {
      s << (r + c ? " " : "") << m(r, c);
    }
  }
  return s.str();
}

std::vector<Eigen::Vector3d> ReadCloud(const std::string& path)
{
  vtkNew<vtkMRMLPointCloudNode> node;
  vtkNew<vtkMRMLPointCloudStorageNode> storage;
  std::vector<Eigen::Vector3d> points;
  if (!storage->ReadDataFromPath(node, path) || !node->GetPoints())
  {
    return points;
  }
  for (vtkIdType i = 0; i < node->GetPoints()->GetNumberOfPoints(); ++i)
  {
    double p[3];
    node->GetPoints()->GetPoint(i, p);
    points.emplace_back(p[0], p[1], p[2]);
  }
  return points;
}

double MedianAbsZ(const std::vector<Eigen::Vector3d>& points)
{
  std::vector<double> z;
  for (const Eigen::Vector3d& p : points)
  {
    z.push_back(std::abs(p.z()));
  }
  std::sort(z.begin(), z.end());
  return z.empty() ? 1e9 : z[z.size() / 2];
}
} // namespace

TEST(LapnavReconstruct, TrackedPairsCompositeAndAFrame30msFromTrackingIsSkipped)
{
  // Exact pairs of a textured plane (z = 0 in tracker space) seen from three
  // scope poses; the scope's tracking is a PLUS sequence with poses at 10.0,
  // 10.5 and 11.0 s; the frames are taken at 10.005, 10.490 and 11.030 s.
  mrmltest::TemporaryDirectory dir;
  const planestereo::Rig rig;
  Eigen::Matrix3d k = rig.Intrinsics();
  std::ostringstream intrinsics;
  intrinsics << std::setprecision(17) << k(0, 0) << " 0 " << k(0, 2) << "\n0 " << k(1, 1) << " " << k(1, 2)
             << "\n0 0 1\n";
  std::filesystem::create_directories(dir.File("calib"));
  mrmltest::WriteFile(dir.File("calib/calib.left.intrinsics.txt"), intrinsics.str());
  mrmltest::WriteFile(dir.File("calib/calib.right.intrinsics.txt"), intrinsics.str());
  mrmltest::WriteFile(dir.File("calib/calib.l2r.txt"), MatrixText(rig.LeftToRight()));
  const double height = 80.0;
  const std::vector<Eigen::Matrix4d> poses = { planestereo::LookingDown(0.0, 0.0, height, 8.0),
    planestereo::LookingDown(22.0, 6.0, height, -8.0), planestereo::LookingDown(-20.0, 10.0, height, 0.0) };
  std::string sequence = "ObjectType = Image\nNDims = 3\nDimSize = 0 0 3\n";
  std::string list = "# left right time\n";
  const double poseTimes[] = { 10.0, 10.5, 11.0 };
  const double frameTimes[] = { 10.005, 10.490, 11.030 };
  for (int i = 0; i < 3; ++i)
  {
    const auto views = planestereo::RenderPair(rig, poses[i]);
    const std::string n = std::to_string(i);
    planestereo::WritePpm(views.first, dir.File("left" + n + ".ppm"));
    planestereo::WritePpm(views.second, dir.File("right" + n + ".ppm"));
    mrmltest::WriteFile(dir.File("pose" + n + ".txt"), MatrixText(poses[i]));
    const std::string frame = "Seq_Frame000" + n + "_";
    sequence += frame + "ScopeToTrackerTransform = " + RowMajor(poses[i]) + "\n";
    sequence += frame + "ScopeToTrackerTransformStatus = OK\n";
    std::ostringstream t;
    t << std::setprecision(17) << poseTimes[i];
    sequence += frame + "Timestamp = " + t.str() + "\n";
    std::ostringstream line;
    line << "left" << i << ".ppm right" << i << ".ppm time=" << std::setprecision(17) << frameTimes[i] << "\n";
    list += line.str();
  }
  sequence += "ElementDataFile = LOCAL\n";
  mrmltest::WriteFile(dir.File("scope.igs.mha"), sequence);
  mrmltest::WriteFile(dir.File("pairs.txt"), list);
  const std::string common = " --calib " + Q(dir.File("calib")) + " --num-disparities 48 --min-depth 40 --max-depth 150 "
                                                                   "--voxel 0.5 --json";

  // One pair with its pose file.
  const RunResult one = Lapnav("reconstruct --left " + Q(dir.File("left0.ppm")) + " --right " +
      Q(dir.File("right0.ppm")) + " --camera-pose " + Q(dir.File("pose0.txt")) + " --out " + Q(dir.File("one.ply")) +
      common,
    dir);
  ASSERT_EQ(one.ExitCode, 0) << one.Err;
  // The tracked list: the third frame has no tracking within 20 ms.
  const RunResult tracked = Lapnav("reconstruct --pairs " + Q(dir.File("pairs.txt")) + " --tracking " +
      Q(dir.File("scope.igs.mha")) + " --out " + Q(dir.File("tracked.ply")) + common,
    dir);
  ASSERT_EQ(tracked.ExitCode, 0) << tracked.Err;
  const nlohmann::json j = nlohmann::json::parse(tracked.Out);
  EXPECT_EQ(j["usedFrames"].get<int>(), 2);
  EXPECT_EQ(j["skippedFrames"].get<int>(), 1);
  EXPECT_EQ(j["tool"].get<std::string>(), "ScopeToTracker");
  ASSERT_EQ(j["frames"].size(), 3u);
  EXPECT_TRUE(j["frames"][0]["used"].get<bool>());
  EXPECT_NEAR(j["frames"][1]["trackingGap"].get<double>(), 0.010, 1e-6);
  EXPECT_FALSE(j["frames"][2]["used"].get<bool>());
  EXPECT_NE(j["frames"][2]["skipped"].get<std::string>().find("30.0 ms"), std::string::npos);

  const std::vector<Eigen::Vector3d> single = ReadCloud(dir.File("one.ply"));
  const std::vector<Eigen::Vector3d> both = ReadCloud(dir.File("tracked.ply"));
  ASSERT_GT(single.size(), 1000u);
  ASSERT_GT(both.size(), single.size());
  // The rig's expected depth error at 80 mm for a quarter pixel: the single-patch bound.
  const double bound = height * height * 0.25 / (rig.Focal * rig.Baseline);
  const std::size_t singleCover = planestereo::CoveredCells(single, 1.0);
  const std::size_t compositeCover = planestereo::CoveredCells(both, 1.0);
  std::printf("[ composite ] one pair: median error %.3f mm, %zu mm^2; two tracked pairs: median error %.3f mm, "
              "%zu mm^2 (bound %.3f mm)\n",
    MedianAbsZ(single), singleCover, MedianAbsZ(both), compositeCover, bound);
  EXPECT_LT(MedianAbsZ(single), bound);
  EXPECT_LT(MedianAbsZ(both), bound);
  EXPECT_GT(static_cast<double>(compositeCover), 1.2 * static_cast<double>(singleCover));

  // The same two pairs on the command line, one pose each, give the same cloud.
  const RunResult repeated = Lapnav("reconstruct --left " + Q(dir.File("left0.ppm")) + " --right " +
      Q(dir.File("right0.ppm")) + " --left " + Q(dir.File("left1.ppm")) + " --right " + Q(dir.File("right1.ppm")) +
      " --camera-pose " + Q(dir.File("pose0.txt")) + " --camera-pose " + Q(dir.File("pose1.txt")) + " --out " +
      Q(dir.File("repeated.ply")) + common,
    dir);
  ASSERT_EQ(repeated.ExitCode, 0) << repeated.Err;
  EXPECT_EQ(ReadCloud(dir.File("repeated.ply")).size(), both.size());

  // Refusals of the new options.
  struct Case
  {
    std::string Args;
    int Exit;
    std::string Phrase;
  };
  mrmltest::WriteFile(dir.File("late.txt"), "left2.ppm right2.ppm time=11.030\n");
  mrmltest::WriteFile(dir.File("badlist.txt"), "left0.ppm right0.ppm colour=red\n");
  const std::string out = " --out " + Q(dir.File("x.ply"));
  const Case cases[] = {
    { "--pairs " + Q(dir.File("late.txt")) + " --tracking " + Q(dir.File("scope.igs.mha")) + common + out, 1,
      "no frame was used" },
    { "--pairs " + Q(dir.File("pairs.txt")) + " --tracking " + Q(dir.File("scope.igs.mha")) + " --tool Probe" + common +
        out,
      1, "no transform 'Probe'" },
    { "--pairs " + Q(dir.File("badlist.txt")) + common + out, 1, "unknown field 'colour=red'" },
    { "--left " + Q(dir.File("left0.ppm")) + " --right " + Q(dir.File("right0.ppm")) + " --tracking " +
        Q(dir.File("scope.igs.mha")) + common + out,
      2, "needs a time" },
    { "--left " + Q(dir.File("left0.ppm")) + " --left " + Q(dir.File("left1.ppm")) + " --right " +
        Q(dir.File("right0.ppm")) + common + out,
      2, "one --right per --left" },
    { "--left " + Q(dir.File("left0.ppm")) + " --right " + Q(dir.File("right0.ppm")) + " --left " +
        Q(dir.File("left1.ppm")) + " --right " + Q(dir.File("right1.ppm")) + " --left " + Q(dir.File("left2.ppm")) +
        " --right " + Q(dir.File("right2.ppm")) + " --camera-pose " + Q(dir.File("pose0.txt")) + " --camera-pose " +
        Q(dir.File("pose1.txt")) + common + out,
      2, "one --camera-pose for all pairs or one per pair" },
  };
  for (const Case& c : cases)
  {
    const RunResult r = Lapnav("reconstruct " + c.Args, dir);
    EXPECT_EQ(r.ExitCode, c.Exit) << c.Args << "\n" << r.Err;
    EXPECT_NE(r.Err.find(c.Phrase), std::string::npos) << c.Args << "\n" << r.Err;
  }
  EXPECT_FALSE(std::filesystem::exists(dir.File("x.ply")));
}

TEST(LapnavProjectedError, StoredChessboardPoseAndA1mmShift)
{
  LAPNAV_REQUIRE_SHARED_DATA(board, Board);
  mrmltest::TemporaryDirectory dir;
  WriteBoardFiles(board, dir);
  const std::string common = "projected-error --calib " + Q(board) + " --landmarks " + Q(dir.File("corners.mrk.json")) +
    " --picked " + Q(board + "/left-1095-undistorted.png.points.txt") + " --camera-pose " + Q(dir.File("pose.txt"));
  const RunResult r = Lapnav(common + " --picked-right " + Q(board + "/right-1095-undistorted.png.points.txt") +
      " --json",
    dir);
  ASSERT_EQ(r.ExitCode, 0) << r.Err;
  const nlohmann::json j = nlohmann::json::parse(r.Out);
  EXPECT_LT(j["registration"]["rmsPixels"].get<double>(), 1.0);
  EXPECT_LT(j["registration"]["rmsMillimetres"].get<double>(), 0.1);
  EXPECT_EQ(j["registration"]["landmarks"].size(), 140u);
  ASSERT_TRUE(j.contains("bestCaseRigid"));
  EXPECT_GT(j["bestCaseRigid"]["fre"].get<double>(), 0.0);

  // Moving the camera 1 mm along world x (the board's -x) shifts every
  // landmark by about 1 mm on its plane parallel to the image.
  mrmltest::TemporaryDirectory shifted;
  WriteBoardFiles(board, shifted, 1.0);
  const RunResult s = Lapnav("projected-error --calib " + Q(board) + " --landmarks " +
      Q(shifted.File("corners.mrk.json")) + " --picked " + Q(board + "/left-1095-undistorted.png.points.txt") +
      " --camera-pose " + Q(shifted.File("pose.txt")) + " --json",
    shifted);
  ASSERT_EQ(s.ExitCode, 0) << s.Err;
  const nlohmann::json k = nlohmann::json::parse(s.Out);
  EXPECT_NEAR(k["registration"]["rmsMillimetres"].get<double>(), 1.0, 0.12);

  mrmltest::WriteFile(dir.File("three.txt"), "1 2\n3 4\n5 6\n");
  const RunResult bad = Lapnav("projected-error --calib " + Q(board) + " --landmarks " +
      Q(dir.File("corners.mrk.json")) + " --picked " + Q(dir.File("three.txt")) + " --camera-pose " +
      Q(dir.File("pose.txt")),
    dir);
  EXPECT_EQ(bad.ExitCode, 1);
  EXPECT_NE(bad.Err.find("counts differ"), std::string::npos) << bad.Err;
}

TEST(LapnavOverlay, ChessboardCornersLandOnTheDetectedCorners)
{
  LAPNAV_REQUIRE_SHARED_DATA(board, Board);
  if (!HasDisplay())
  {
    GTEST_SKIP() << "no X display for off-screen rendering: run under xvfb-run";
  }
  mrmltest::TemporaryDirectory dir;
  WriteBoardFiles(board, dir);
  const RunResult r = Lapnav("overlay --image " + Q(board + "/left-1095-undistorted.png") + " --calib " + Q(board) +
      " --model " + Q(board + "/chessboard_14_10_3.vtk") + " --markups " + Q(dir.File("corners.mrk.json")) +
      " --camera-pose " + Q(dir.File("pose.txt")) + " --undistorted --out " + Q(dir.File("overlay.png")) + " --json",
    dir);
  if (r.ExitCode == 1 && r.Err.find("no X display") != std::string::npos)
  {
    GTEST_SKIP() << r.Err;
  }
  ASSERT_EQ(r.ExitCode, 0) << r.Err;
  const nlohmann::json j = nlohmann::json::parse(r.Out);
  const auto detected = ReadRows(board + "/left-1095-undistorted.png.points.txt");
  ASSERT_EQ(j["markers"].size(), detected.size());
  double sum = 0.0;
  for (std::size_t i = 0; i < detected.size(); ++i)
  {
    const auto& p = j["markers"][i]["pixel"];
    sum += std::pow(p[0].get<double>() - detected[i][0], 2) + std::pow(p[1].get<double>() - detected[i][1], 2);
    EXPECT_TRUE(j["markers"][i]["visible"].get<bool>());
  }
  EXPECT_LT(std::sqrt(sum / detected.size()), 1.0);
  // The board covers about its 39 x 27 mm at ~2000 px per 130 mm, far less than the frame.
  EXPECT_GT(j["models"][0]["coveredPixels"].get<int>(), 100000);
  EXPECT_LT(j["models"][0]["coveredPixels"].get<int>(), 600000);
  EXPECT_GT(mrmltest::ReadFile(dir.File("overlay.png")).size(), 10000u);

  const RunResult both = Lapnav("overlay --image a.png --video b.avi --calib " + Q(board) +
      " --model m.vtk --camera-pose p.txt --out o.png",
    dir);
  EXPECT_EQ(both.ExitCode, 2);
  EXPECT_NE(both.Err.find("exactly one of --image and --video"), std::string::npos) << both.Err;
}
