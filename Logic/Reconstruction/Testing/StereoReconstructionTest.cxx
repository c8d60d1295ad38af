// Reconstruction algorithms against closed forms, and the Hamlyn heart
// phantom pair (real data, no depth ground truth: a plausibility check).
#include "PointCloudFilters.h"
#include "StereoReconstruction.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <random>

namespace rec = lapnav::reconstruction;
namespace cal = lapnav::calibration;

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

cal::StereoCalibration SimpleRig(int w, int h)
{
  cal::StereoCalibration rig;
  for (cal::CameraModel* c : { &rig.Left, &rig.Right })
  {
    c->Intrinsics << 500, 0, w / 2.0, 0, 500, h / 2.0, 0, 0, 1;
  }
  rig.LeftToRight(0, 3) = -5.0;
  return rig;
}
} // namespace

TEST(TriangulateMidpoint, SkewLinesHaveTheKnownClosestApproach)
{
  // Line 1 along x through the origin; line 2 along y at z = 2, through (3, 0, 2):
  // closest points (3, 0, 0) and (3, 0, 2), midpoint (3, 0, 1), gap 2.
  const rec::RayMidpoint m = rec::TriangulateMidpoint(Eigen::Vector3d(-1, 0, 0), Eigen::Vector3d(1, 0, 0),
    Eigen::Vector3d(3, -4, 2), Eigen::Vector3d(0, 2, 0));
  ASSERT_TRUE(m.Valid);
  EXPECT_NEAR((m.Point - Eigen::Vector3d(3, 0, 1)).norm(), 0.0, 1e-12);
  EXPECT_NEAR(m.Gap, 2.0, 1e-12);
}

TEST(TriangulateMidpoint, ParallelOrBackwardRaysAreInvalid)
{
  EXPECT_FALSE(rec::TriangulateMidpoint(Eigen::Vector3d::Zero(), Eigen::Vector3d(0, 0, 1), Eigen::Vector3d(5, 0, 0),
    Eigen::Vector3d(0, 0, 2)).Valid);
  // The rays meet behind the first origin.
  EXPECT_FALSE(rec::TriangulateMidpoint(Eigen::Vector3d::Zero(), Eigen::Vector3d(0, 0, 1), Eigen::Vector3d(5, 0, 0),
    Eigen::Vector3d(-5, 0, -10)).Valid);
}

TEST(TriangulateStereoPixels, RecoversPointsProjectedByTheRig)
{
  cal::StereoCalibration rig = SimpleRig(640, 480);
  rig.Left.Distortion = { -0.1, 0.02, 0.001, -0.001, 0.0 };
  rig.Right.Distortion = { -0.08, 0.01, 0.0, 0.001, 0.0 };
  rig.LeftToRight.topLeftCorner<3, 3>() = Eigen::AngleAxisd(0.05, Eigen::Vector3d::UnitY()).toRotationMatrix();
  const std::vector<Eigen::Vector3d> truth = { { 0, 0, 80 }, { 10, -5, 60 }, { -12, 8, 120 } };
  const cal::Pixels left = rig.Left.Project(truth);
  const cal::Pixels right = rig.Right.Project(truth, rig.LeftToRight);
  const std::vector<rec::RayMidpoint> got = rec::TriangulateStereoPixels(rig, left, right);
  ASSERT_EQ(got.size(), truth.size());
  for (std::size_t i = 0; i < truth.size(); ++i)
  {
    EXPECT_TRUE(got[i].Valid);
    EXPECT_LT((got[i].Point - truth[i]).norm(), 1e-3) << i;
    EXPECT_LT(got[i].Gap, 1e-3);
  }
  ExpectThrowWith([&] { rec::TriangulateStereoPixels(rig, left, { right[0] }); }, "counts differ");
}

TEST(ExpectedDepthError, FollowsTheClosedForm)
{
  // dz = z^2 dd / (f b): 100^2 * 0.5 / (1000 * 5) = 1 mm.
  EXPECT_DOUBLE_EQ(rec::ExpectedDepthError(100.0, 1000.0, 5.0, 0.5), 1.0);
  EXPECT_DOUBLE_EQ(rec::ExpectedDepthError(200.0, 1000.0, 5.0, 0.5), 4.0);
  ExpectThrowWith([] { rec::ExpectedDepthError(100.0, 1000.0, 0.0); }, "baseline");
}

TEST(VoxelGridFilter, OneMeanPointPerVoxel)
{
  rec::ColouredPoints cloud;
  cloud.Positions = { { 0.1, 0.1, 0.1 }, { 0.3, 0.5, 0.7 }, { 1.5, 0.2, 0.2 }, { 1.7, 0.4, 0.6 }, { 5.2, 5.2, 5.2 } };
  cloud.PointColours = { { 0, 0, 0 }, { 100, 200, 50 }, { 10, 10, 10 }, { 30, 30, 30 }, { 7, 8, 9 } };
  const rec::ColouredPoints out = rec::VoxelGridFilter(cloud, 1.0);
  ASSERT_EQ(out.Positions.size(), 3u);
  EXPECT_NEAR((out.Positions[0] - Eigen::Vector3d(0.2, 0.3, 0.4)).norm(), 0.0, 1e-12);
  EXPECT_NEAR((out.Positions[1] - Eigen::Vector3d(1.6, 0.3, 0.4)).norm(), 0.0, 1e-12);
  EXPECT_EQ(out.PointColours[0][0], 50);
  EXPECT_EQ(out.PointColours[0][1], 100);
  EXPECT_EQ(out.PointColours[1][0], 20);
  ExpectThrowWith([&] { rec::VoxelGridFilter(cloud, 0.0); }, "voxel size");
  ExpectThrowWith([&] { rec::VoxelGridFilter(cloud, 1e-18); }, "too small");
}

TEST(RemoveStatisticalOutliers, DropsFarPointsAndKeepsTheGrid)
{
  rec::ColouredPoints cloud;
  for (int i = 0; i < 20; ++i)
  {
    for (int j = 0; j < 20; ++j)
    {
      cloud.Positions.emplace_back(i, j, 0.0);
    }
  }
  cloud.Positions.emplace_back(10.0, 10.0, 30.0);
  cloud.Positions.emplace_back(-40.0, 3.0, 0.0);
  std::vector<unsigned char> kept;
  const rec::ColouredPoints out = rec::RemoveStatisticalOutliers(cloud, {}, &kept);
  EXPECT_EQ(out.Positions.size(), 400u);
  EXPECT_EQ(kept[400], 0);
  EXPECT_EQ(kept[401], 0);
  EXPECT_EQ(kept[0], 1);
}

TEST(RemoveStatisticalOutliers, GridSearchFindsTheKdTreesNeighbours)
{
  // A noisy curved patch on a 0.5 mm lattice (like voxel means), uniform
  // clutter around it and a few far points that need the k-d tree fallback:
  // the grid must give every point the same mean neighbour distance, hence the
  // same kept points, for any number of threads and neighbours.
  std::mt19937 random(5);
  std::normal_distribution<double> noise(0.0, 0.1);
  std::uniform_real_distribution<double> box(-10.0, 60.0);
  rec::ColouredPoints cloud;
  for (double x = 0.0; x < 50.0; x += 0.5)
  {
    for (double y = 0.0; y < 40.0; y += 0.5)
    {
      cloud.Positions.emplace_back(x + noise(random), y + noise(random),
        0.2 * x + 3.0 * std::sin(y / 7.0) + noise(random));
    }
  }
  for (int i = 0; i < 300; ++i)
  {
    cloud.Positions.emplace_back(box(random), box(random), box(random) - 25.0);
  }
  cloud.Positions.emplace_back(500.0, 0.0, 0.0);
  cloud.Positions.emplace_back(-300.0, 200.0, 90.0);
  cloud.Positions.emplace_back(500.0, 0.5, 0.0); // a far pair: each other's nearest
  for (int neighbours : { 1, 8, 16, 30 })
  {
    rec::OutlierOptions tree;
    tree.Neighbours = neighbours;
    tree.Search = rec::NeighbourSearch::KdTree;
    tree.Threads = 1;
    std::vector<unsigned char> expected;
    const rec::ColouredPoints reference = rec::RemoveStatisticalOutliers(cloud, tree, &expected);
    for (int threads : { 1, 2, 0 })
    {
      SCOPED_TRACE("k " + std::to_string(neighbours) + ", threads " + std::to_string(threads));
      rec::OutlierOptions grid = tree;
      grid.Search = rec::NeighbourSearch::Grid;
      grid.Threads = threads;
      std::vector<unsigned char> kept;
      const rec::ColouredPoints out = rec::RemoveStatisticalOutliers(cloud, grid, &kept);
      EXPECT_EQ(kept, expected);
      ASSERT_EQ(out.Positions.size(), reference.Positions.size());
    }
    // The far points are outliers whatever k is.
    EXPECT_EQ(expected[cloud.Positions.size() - 2], 0);
    // Most of the lattice survives.
    EXPECT_GT(reference.Positions.size(), 7500u);
  }
  // Coincident points (zero extent) and a flat line do not trip the grid's cell size.
  rec::ColouredPoints same;
  same.Positions.assign(50, Eigen::Vector3d(1.0, 2.0, 3.0));
  EXPECT_EQ(rec::RemoveStatisticalOutliers(same).Positions.size(), 50u);
  rec::ColouredPoints line;
  for (int i = 0; i < 100; ++i)
  {
    line.Positions.emplace_back(0.1 * i, 0.0, 0.0);
  }
  line.Positions.emplace_back(0.1 * 99 + 30.0, 0.0, 0.0);
  std::vector<unsigned char> lineKept;
  rec::RemoveStatisticalOutliers(line, {}, &lineKept);
  EXPECT_EQ(lineKept.back(), 0);
  EXPECT_EQ(lineKept.front(), 1);
  rec::OutlierOptions badThreads;
  badThreads.Threads = -1;
  ExpectThrowWith([&] { rec::RemoveStatisticalOutliers(line, badThreads); }, "threads");
}

TEST(VoxelGridFilter, ManyPointsOfOneSurfaceGiveOneMeanPerOccupiedVoxel)
{
  // 160 x 160 points on the plane z = 0.25, 0.125 mm apart (exact in binary),
  // in 1 mm voxels from the minimum corner: 20 x 20 voxels, each the mean of
  // its 8 x 8 points, at the voxel centres (k + 0.5, l + 0.5).
  rec::ColouredPoints cloud;
  for (int i = 0; i < 160; ++i)
  {
    for (int j = 0; j < 160; ++j)
    {
      cloud.Positions.emplace_back(0.0625 + 0.125 * i, 0.0625 + 0.125 * j, 0.25);
    }
  }
  const rec::ColouredPoints out = rec::VoxelGridFilter(cloud, 1.0);
  ASSERT_EQ(out.Positions.size(), 400u);
  // First met first: the voxel of point 0, then along j.
  EXPECT_NEAR((out.Positions[0] - Eigen::Vector3d(0.5, 0.5, 0.25)).norm(), 0.0, 1e-9);
  EXPECT_NEAR((out.Positions[1] - Eigen::Vector3d(0.5, 1.5, 0.25)).norm(), 0.0, 1e-9);
  for (const Eigen::Vector3d& p : out.Positions)
  {
    EXPECT_NEAR(p.x() - std::floor(p.x()), 0.5, 1e-9);
    EXPECT_NEAR(p.y() - std::floor(p.y()), 0.5, 1e-9);
  }
}

TEST(ReconstructStereoPair, TextureLessPairHasNoValidDisparity)
{
  // Wide enough for the disparity range, but nothing to match.
  const cal::StereoCalibration rig = SimpleRig(160, 48);
  const rec::Image grey = rec::MakeImage(160, 48, 3, 100);
  ExpectThrowWith([&] { rec::ReconstructStereoPair(rig, grey, grey, rec::Image()); }, "no valid disparity");
  // Narrower than MinDisparity + NumDisparities: refused before matching.
  const cal::StereoCalibration narrowRig = SimpleRig(64, 48);
  const rec::Image narrow = rec::MakeImage(64, 48, 3, 100);
  ExpectThrowWith([&] { rec::ReconstructStereoPair(narrowRig, narrow, narrow, rec::Image()); },
    "not wider than MinDisparity + NumDisparities = 64");
}

TEST(ProjectOntoLocalPlanes, FlattensNoiseOnAPlane)
{
  std::mt19937 random(3);
  std::normal_distribution<double> noise(0.0, 0.2);
  rec::ColouredPoints cloud;
  for (int i = 0; i < 30; ++i)
  {
    for (int j = 0; j < 30; ++j)
    {
      cloud.Positions.emplace_back(i, j, 10.0 + noise(random));
    }
  }
  double before = 0.0;
  double after = 0.0;
  const rec::ColouredPoints out = rec::ProjectOntoLocalPlanes(cloud, 25);
  for (std::size_t i = 0; i < cloud.Positions.size(); ++i)
  {
    before += std::pow(cloud.Positions[i].z() - 10.0, 2);
    after += std::pow(out.Positions[i].z() - 10.0, 2);
  }
  // Averaging 25 neighbours divides the variance by about 25.
  EXPECT_LT(after, before / 8.0);
}

TEST(TransformCloud, PlacesAPatchThroughTheHandEye)
{
  Eigen::Matrix4d markerToTracker = Eigen::Matrix4d::Identity();
  markerToTracker.topLeftCorner<3, 3>() = Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  markerToTracker.topRightCorner<3, 1>() = Eigen::Vector3d(100, 0, 0);
  Eigen::Matrix4d cameraToMarker = Eigen::Matrix4d::Identity();
  cameraToMarker.topRightCorner<3, 1>() = Eigen::Vector3d(0, 0, 50);
  rec::ColouredPoints cloud;
  cloud.Positions = { { 1, 0, 0 } };
  const rec::ColouredPoints out = rec::TransformCloud(cloud, rec::CameraToTracker(markerToTracker, cameraToMarker));
  // (1, 0, 0) -> marker (1, 0, 50) -> tracker: rotate 90 deg about z -> (0, 1, 50) + (100, 0, 0).
  EXPECT_NEAR((out.Positions[0] - Eigen::Vector3d(100, 1, 50)).norm(), 0.0, 1e-12);
  Eigen::Matrix4d scaled = 2.0 * Eigen::Matrix4d::Identity();
  scaled(3, 3) = 1.0;
  ExpectThrowWith([&] { rec::TransformCloud(cloud, scaled); }, "not a rigid");
}

TEST(Composite, ConcatenatesPatchesAndKeepsColoursOnlyWhenAllHaveThem)
{
  rec::ColouredPoints a;
  a.Positions = { { 0, 0, 0 }, { 1, 0, 0 } };
  a.PointColours = { { 1, 2, 3 }, { 4, 5, 6 } };
  rec::ColouredPoints b;
  b.Positions = { { 0, 1, 0 } };
  b.PointColours = { { 7, 8, 9 } };
  const rec::ColouredPoints ab = rec::Composite({ a, b });
  ASSERT_EQ(ab.Positions.size(), 3u);
  ASSERT_EQ(ab.PointColours.size(), 3u);
  EXPECT_EQ(ab.PointColours[2][0], 7);
  b.PointColours.clear();
  EXPECT_TRUE(rec::Composite({ a, b }).PointColours.empty());
  b.PointColours = { { 1, 1, 1 }, { 2, 2, 2 } };
  ExpectThrowWith([&] { rec::Composite({ a, b }); }, "2 colours for 1 points");
}

struct PoseCase
{
  double FrameTime;
  bool Found;
  double PoseTime;
};

TEST(PoseForFrame, UsesOnlyTrackingWithin20Milliseconds)
{
  std::vector<rec::TimedPose> poses(3);
  poses[0].Time = 1.000;
  poses[1].Time = 1.050;
  poses[2].Time = 1.100;
  const PoseCase cases[] = { { 1.000, true, 1.000 }, { 1.019, true, 1.000 }, { 1.025, false, 0 },
    { 1.031, true, 1.050 }, { 1.121, false, 0 }, { 0.5, false, 0 } };
  for (const PoseCase& c : cases)
  {
    const auto pose = rec::PoseForFrame(poses, c.FrameTime);
    EXPECT_EQ(pose.has_value(), c.Found) << c.FrameTime;
    if (pose && c.Found)
    {
      EXPECT_DOUBLE_EQ(pose->Time, c.PoseTime);
    }
  }
  EXPECT_FALSE(rec::PoseForFrame({}, 1.0).has_value());
  ExpectThrowWith([&] { rec::PoseForFrame(poses, 1.0, -0.01); }, "tolerance");
}

TEST(ReconstructStereoPair, RefusesBadInput)
{
  const cal::StereoCalibration rig = SimpleRig(64, 48);
  const rec::Image left = rec::MakeImage(64, 48, 3, 100);
  const rec::Image right = rec::MakeImage(64, 40, 3, 100);
  ExpectThrowWith([&] { rec::ReconstructStereoPair(rig, left, right, rec::Image()); }, "sizes differ");
  ExpectThrowWith([&] { rec::ReconstructStereoPair(rig, left, left, rec::MakeImage(64, 48, 1, 0)); },
    "mask selects no pixel");
  ExpectThrowWith([&] { rec::ReconstructStereoPair(rig, left, left, rec::MakeImage(32, 48, 1, 255)); },
    "mask size");
  // A blank pair has nothing to match.
  ExpectThrowWith([&] { rec::ReconstructStereoPair(rig, left, left, rec::Image()); }, "no valid disparity");
  rec::ReconstructionOptions bad;
  bad.Disparity.NumDisparities = 20;
  ExpectThrowWith([&] { rec::ReconstructStereoPair(rig, left, left, rec::Image(), bad); }, "multiple of 16");
  cal::StereoCalibration noBaseline = rig;
  noBaseline.LeftToRight = Eigen::Matrix4d::Identity();
  ExpectThrowWith([&] { rec::ReconstructStereoPair(noBaseline, left, left, rec::Image()); }, "baseline");
  cal::StereoCalibration sized = rig;
  sized.Left.Width = 640;
  sized.Left.Height = 480;
  ExpectThrowWith([&] { rec::ReconstructStereoPair(sized, left, left, rec::Image()); }, "calibrated for 640x480");
  ExpectThrowWith([] { rec::ReadImage("/nonexistent/left.png"); }, "does not exist");
}

TEST(ReconstructStereoPair, MissingCalibrationFolderIsAClearError)
{
  const std::filesystem::path empty = std::filesystem::temp_directory_path() / "lapnav-recon-empty-calib";
  std::filesystem::create_directories(empty);
  try
  {
    cal::ReadStereoCalibration(empty.string());
    ADD_FAILURE() << "no exception for an empty calibration folder";
  }
  catch (const std::exception& e)
  {
    EXPECT_NE(std::string(e.what()).find("calib"), std::string::npos) << e.what();
  }
  std::filesystem::remove_all(empty);
}

TEST(HamlynHeartPhantom, ReconstructsAPlausibleSurface)
{
  const std::string folder = Data("hamlyn_heart_phantom_stereo");
  if (!std::filesystem::exists(folder))
  {
    GTEST_SKIP() << "shared data missing: " << folder;
  }
  const cal::StereoCalibration rig = cal::ReadStereoCalibration(folder);
  EXPECT_NEAR(rig.Baseline(), 5.52, 0.01);
  const rec::Image left = rec::ReadImage(folder + "/f7_dynamic_deint_L_0100.png");
  const rec::Image right = rec::ReadImage(folder + "/f7_dynamic_deint_R_0100.png");
  const rec::Image mask = rec::ReadImage(folder + "/f7_dynamic_deint_mask_0100.png", 1);
  for (rec::TriangulationMethod method : { rec::TriangulationMethod::Midpoint, rec::TriangulationMethod::OpenCV })
  {
    rec::ReconstructionOptions options;
    options.Triangulation = method;
    const rec::StereoPatch patch = rec::ReconstructStereoPair(rig, left, right, mask, options);
    ASSERT_GT(patch.PointsInCamera.size(), 5000u);
    // Most of the organ matched, and depths of a phantom a few cm from the scope.
    EXPECT_GT(static_cast<double>(patch.ValidDisparities) / patch.MaskPixels, 0.5);
    std::vector<double> depth;
    for (const Eigen::Vector3d& p : patch.PointsInCamera)
    {
      depth.push_back(p.z());
    }
    std::nth_element(depth.begin(), depth.begin() + depth.size() / 2, depth.end());
    const double median = depth[depth.size() / 2];
    EXPECT_GT(median, 30.0);
    EXPECT_LT(median, 200.0);
  }
  // Both triangulations agree on the same disparities (the midpoint of two
  // rays that meet is their intersection, which Q computes).
  rec::ReconstructionOptions a;
  rec::ReconstructionOptions b;
  b.Triangulation = rec::TriangulationMethod::OpenCV;
  const rec::StereoPatch pa = rec::ReconstructStereoPair(rig, left, right, mask, a);
  const rec::StereoPatch pb = rec::ReconstructStereoPair(rig, left, right, mask, b);
  ASSERT_EQ(pa.PointsInCamera.size(), pb.PointsInCamera.size());
  double worst = 0.0;
  for (std::size_t i = 0; i < pa.PointsInCamera.size(); ++i)
  {
    worst = std::max(worst, (pa.PointsInCamera[i] - pb.PointsInCamera[i]).norm());
  }
  EXPECT_LT(worst, 1e-2);
}
