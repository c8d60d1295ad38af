// The Reconstruction module logic on exact synthetic pairs of a textured
// plane (PlaneStereo.h): two tracked patches composite into one cloud that is
// as accurate as one patch and covers more; the 20 ms rule; the camera as a
// transform node of the scene; progress events; bad input leaves the scene
// unchanged.
#include "vtkSlicerReconstructionLogic.h"

#include "PlaneStereo.h"

#include "vtkMRMLLinearTransformNode.h"
#include "vtkMRMLPointCloudNode.h"
#include "vtkMRMLScene.h"

#include <vtkCallbackCommand.h>
#include <vtkCommand.h>
#include <vtkMatrix4x4.h>
#include <vtkNew.h>
#include <vtkPoints.h>
#include <vtkUnsignedCharArray.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <functional>
#include <string>
#include <vector>

namespace rec = lapnav::reconstruction;
using Logic = vtkSlicerReconstructionLogic;

namespace
{
const planestereo::Rig TheRig;
const double Height = 80.0; // mm above the plane

lapnav::calibration::StereoCalibration Calibration()
{
  lapnav::calibration::StereoCalibration stereo;
  for (lapnav::calibration::CameraModel* c : { &stereo.Left, &stereo.Right })
  {
    c->Intrinsics = TheRig.Intrinsics();
    c->Distortion = { 0.0, 0.0, 0.0, 0.0, 0.0 };
  }
  stereo.LeftToRight = TheRig.LeftToRight();
  return stereo;
}

rec::Image ToImage(const planestereo::Picture& picture)
{
  rec::Image image = rec::MakeImage(picture.Width, picture.Height, 3);
  for (int y = 0; y < picture.Height; ++y)
  {
    std::memcpy(image.Row(y), &picture.Rgb[static_cast<std::size_t>(y) * picture.Width * 3],
      static_cast<std::size_t>(picture.Width) * 3);
  }
  return image;
}

Logic::Frame MakeFrame(const Eigen::Matrix4d& cameraToTracker, const std::string& name, double time = NAN)
{
  const auto views = planestereo::RenderPair(TheRig, cameraToTracker);
  Logic::Frame frame;
  frame.Name = name;
  frame.Left = ToImage(views.first);
  frame.Right = ToImage(views.second);
  frame.Pose = cameraToTracker;
  frame.Time = time;
  return frame;
}

Logic::Options PlaneOptions()
{
  Logic::Options options;
  options.Reconstruction.Disparity.NumDisparities = 48;
  options.Reconstruction.MinimumDepth = 40.0;
  options.Reconstruction.MaximumDepth = 150.0;
  options.Filter.VoxelSize = 0.5;
  return options;
}

std::vector<Eigen::Vector3d> NodePoints(vtkMRMLPointCloudNode* node)
{
  std::vector<Eigen::Vector3d> points;
  vtkPoints* p = node->GetPoints();
  for (vtkIdType i = 0; p && i < p->GetNumberOfPoints(); ++i)
  {
    double x[3];
    p->GetPoint(i, x);
    points.emplace_back(x[0], x[1], x[2]);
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
  std::nth_element(z.begin(), z.begin() + static_cast<std::ptrdiff_t>(z.size() / 2), z.end());
  return z[z.size() / 2];
}

/// The bound for one patch: the rig's expected depth error at the
/// working distance for a quarter-pixel disparity error.
double SinglePatchBound()
{
  return rec::ExpectedDepthError(Height, TheRig.Focal, TheRig.Baseline, 0.25);
}

void ExpectThrowWith(const std::function<void()>& f, const std::string& phrase)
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
} // namespace

TEST(ReconstructionLogic, TwoTrackedPatchesCompositeAccuratelyAndCoverMore)
{
  const Eigen::Matrix4d first = planestereo::LookingDown(0.0, 0.0, Height, 8.0);
  const Eigen::Matrix4d second = planestereo::LookingDown(22.0, 6.0, Height, -8.0);
  vtkNew<vtkMRMLScene> scene;
  vtkNew<Logic> logic;
  const Logic::Result one = logic->Reconstruct(scene, Calibration(), { MakeFrame(first, "first") }, PlaneOptions());
  const Logic::Result two =
    logic->Reconstruct(scene, Calibration(), { MakeFrame(first, "first"), MakeFrame(second, "second") }, PlaneOptions());
  ASSERT_NE(one.Node, nullptr);
  ASSERT_NE(two.Node, nullptr);
  EXPECT_EQ(scene->GetNodesByClass("vtkMRMLPointCloudNode").size(), 2u);
  EXPECT_EQ(two.UsedFrames, 2);
  EXPECT_EQ(two.SkippedFrames, 0);
  const std::vector<Eigen::Vector3d> single = NodePoints(one.Node);
  const std::vector<Eigen::Vector3d> both = NodePoints(two.Node);
  ASSERT_GT(single.size(), 1000u);
  const double bound = SinglePatchBound();
  const double singleError = MedianAbsZ(single);
  const double compositeError = MedianAbsZ(both);
  const std::size_t singleCover = planestereo::CoveredCells(single, 1.0);
  const std::size_t compositeCover = planestereo::CoveredCells(both, 1.0);
  std::printf("[ composite ] one patch: %zu points, median error %.3f mm, %zu mm^2 covered; two patches: %zu points, "
              "median error %.3f mm, %zu mm^2 covered (single-patch bound %.3f mm)\n",
    single.size(), singleError, singleCover, both.size(), compositeError, compositeCover, bound);
  EXPECT_LT(singleError, bound);
  EXPECT_LT(compositeError, bound);
  // The second view adds the plane's strip the first did not see.
  EXPECT_GT(static_cast<double>(compositeCover), 1.2 * static_cast<double>(singleCover));
  // Video colours as the node's RGB array: the texture's tint (red >= green >= blue).
  vtkUnsignedCharArray* colours = two.Node->GetColors();
  ASSERT_NE(colours, nullptr);
  ASSERT_EQ(colours->GetNumberOfTuples(), static_cast<vtkIdType>(both.size()));
  EXPECT_STREQ(colours->GetName(), vtkMRMLPointCloudNode::GetColorArrayName());
  int tinted = 0;
  for (vtkIdType i = 0; i < colours->GetNumberOfTuples(); ++i)
  {
    tinted += colours->GetValue(3 * i) >= colours->GetValue(3 * i + 1) &&
      colours->GetValue(3 * i + 1) >= colours->GetValue(3 * i + 2);
  }
  EXPECT_GT(tinted, 0.95 * colours->GetNumberOfTuples());
}

TEST(ReconstructionLogic, FramesWithoutTrackingWithin20msAreSkipped)
{
  // Tracked poses at 0 s and 1 s; frames at 5 ms (used) and 1.030 s (skipped).
  const Eigen::Matrix4d first = planestereo::LookingDown(0.0, 0.0, Height, 0.0);
  const Eigen::Matrix4d second = planestereo::LookingDown(20.0, 0.0, Height, 0.0);
  Logic::Options options = PlaneOptions();
  options.TrackedPoses = { { 0.0, first }, { 1.0, second } };
  // The frames' own poses are wrong on purpose: the tracked ones must be used.
  Logic::Frame a = MakeFrame(first, "a", 0.005);
  a.Pose = Eigen::Matrix4d::Identity();
  Logic::Frame b = MakeFrame(second, "b", 1.030);
  vtkNew<vtkMRMLScene> scene;
  vtkNew<Logic> logic;
  const Logic::Result result = logic->Reconstruct(scene, Calibration(), { a, b }, options);
  EXPECT_EQ(result.UsedFrames, 1);
  EXPECT_EQ(result.SkippedFrames, 1);
  ASSERT_EQ(result.Frames.size(), 2u);
  EXPECT_TRUE(result.Frames[0].Used);
  EXPECT_NEAR(result.Frames[0].TrackingGap, 0.005, 1e-9);
  EXPECT_FALSE(result.Frames[1].Used);
  EXPECT_NEAR(result.Frames[1].TrackingGap, 0.030, 1e-9);
  EXPECT_NE(result.Frames[1].Skipped.find("30.0 ms"), std::string::npos) << result.Frames[1].Skipped;
  EXPECT_LT(MedianAbsZ(NodePoints(result.Node)), SinglePatchBound());
  // Every frame too far from its tracking: an error, and no node.
  Logic::Options late = options;
  late.TrackedPoses = { { 0.5, first } };
  const int before = scene->GetNumberOfNodes();
  ExpectThrowWith([&] { logic->Reconstruct(scene, Calibration(), { a, b }, late); }, "no frame was used");
  EXPECT_EQ(scene->GetNumberOfNodes(), before);
}

TEST(ReconstructionLogic, CameraTransformNodeAndHandEyeGiveThePose)
{
  // MarkerToTracker in a transform node, CameraToMarker from the hand-eye.
  const Eigen::Matrix4d cameraToTracker = planestereo::LookingDown(5.0, -3.0, Height, 5.0);
  Eigen::Matrix4d cameraToMarker = Eigen::Matrix4d::Identity();
  cameraToMarker.topLeftCorner<3, 3>() =
    Eigen::AngleAxisd(0.4, Eigen::Vector3d(1.0, 2.0, 0.5).normalized()).toRotationMatrix();
  cameraToMarker.topRightCorner<3, 1>() = Eigen::Vector3d(10.0, -20.0, 150.0);
  const Eigen::Matrix4d markerToTracker = cameraToTracker * cameraToMarker.inverse();
  vtkNew<vtkMRMLScene> scene;
  vtkNew<vtkMRMLLinearTransformNode> camera;
  vtkNew<vtkMatrix4x4> m;
  for (int r = 0; r < 4; ++r)
  {
    for (int c = 0; c < 4; ++c)
    {
      m->SetElement(r, c, markerToTracker(r, c));
    }
  }
  camera->SetMatrixTransformToParent(m);
  scene->AddNode(camera);
  Logic::Options options = PlaneOptions();
  options.CameraTransformNodeID = camera->GetID();
  options.CameraToMarker = cameraToMarker;
  Logic::Frame frame = MakeFrame(cameraToTracker, "still");
  frame.Pose = Eigen::Matrix4d::Identity();
  // Into a node the caller gave: its points are replaced.
  vtkNew<vtkMRMLPointCloudNode> output;
  scene->AddNode(output);
  output->AddPoint(1.0, 2.0, 3.0, 0.0);
  vtkNew<Logic> logic;
  std::vector<double> fractions;
  vtkNew<vtkCallbackCommand> observer;
  observer->SetClientData(&fractions);
  observer->SetCallback([](vtkObject*, unsigned long, void* client, void* call) {
    static_cast<std::vector<double>*>(client)->push_back(*static_cast<double*>(call));
  });
  logic->AddObserver(vtkCommand::ProgressEvent, observer);
  const Logic::Result result = logic->Reconstruct(scene, Calibration(), { frame }, options, output);
  EXPECT_EQ(result.Node, output.GetPointer());
  ASSERT_EQ(result.Frames.size(), 1u);
  EXPECT_LT((result.Frames[0].CameraToTracker - cameraToTracker).norm(), 1e-9);
  const std::vector<Eigen::Vector3d> points = NodePoints(output);
  ASSERT_GT(points.size(), 1000u);
  EXPECT_LT(MedianAbsZ(points), SinglePatchBound());
  ASSERT_GE(fractions.size(), 3u);
  EXPECT_TRUE(std::is_sorted(fractions.begin(), fractions.end()));
  EXPECT_DOUBLE_EQ(fractions.front(), 0.0);
  EXPECT_DOUBLE_EQ(fractions.back(), 1.0);
}

TEST(ReconstructionLogic, BadInputIsRefusedAndLeavesTheSceneUnchanged)
{
  const Eigen::Matrix4d pose = planestereo::LookingDown(0.0, 0.0, Height, 0.0);
  const Logic::Frame good = MakeFrame(pose, "good");
  Logic::Frame narrow = good;
  narrow.Name = "narrow";
  narrow.Right = rec::MakeImage(200, 240, 3, 90);
  Logic::Frame blank = good;
  blank.Name = "blank";
  blank.Left = rec::MakeImage(320, 240, 3, 90);
  blank.Right = blank.Left;
  Logic::Frame emptyMask = good;
  emptyMask.Name = "masked";
  emptyMask.Mask = rec::MakeImage(320, 240, 1, 0);
  Logic::Frame bent = good;
  bent.Name = "bent";
  bent.Pose(0, 0) = 2.0;
  Logic::Frame untimed = good;
  lapnav::calibration::StereoCalibration noBaseline = Calibration();
  noBaseline.LeftToRight = Eigen::Matrix4d::Identity();

  vtkNew<vtkMRMLScene> scene;
  vtkNew<vtkMRMLPointCloudNode> existing;
  scene->AddNode(existing);
  existing->AddPoint(1.0, 2.0, 3.0, 0.0);
  vtkNew<vtkMRMLPointCloudNode> elsewhere;
  Logic::Options unknownNode = PlaneOptions();
  unknownNode.CameraTransformNodeID = "vtkMRMLLinearTransformNode99";
  Logic::Options tracked = PlaneOptions();
  tracked.TrackedPoses = { { 0.0, pose } };
  Logic::Options badTolerance = PlaneOptions();
  badTolerance.TrackingTolerance = -0.01;
  struct Case
  {
    const char* Name;
    std::function<void(Logic*)> Run;
    const char* Phrase;
  };
  const Logic::Options plain = PlaneOptions();
  const std::vector<Case> cases = {
    { "no scene", [&](Logic* l) { l->Reconstruct(nullptr, Calibration(), { good }, plain); }, "needs a scene" },
    { "no frames", [&](Logic* l) { l->Reconstruct(scene, Calibration(), {}, plain); }, "at least one stereo pair" },
    { "sizes differ", [&](Logic* l) { l->Reconstruct(scene, Calibration(), { good, narrow }, plain); },
      "narrow: stereo image sizes differ" },
    { "nothing to match", [&](Logic* l) { l->Reconstruct(scene, Calibration(), { good, blank }, plain); },
      "blank: no valid disparity" },
    { "empty mask", [&](Logic* l) { l->Reconstruct(scene, Calibration(), { emptyMask }, plain); },
      "masked: the organ mask selects no pixel" },
    { "not rigid", [&](Logic* l) { l->Reconstruct(scene, Calibration(), { bent }, plain); }, "bent: the camera pose is not a rigid" },
    { "no baseline", [&](Logic* l) { l->Reconstruct(scene, noBaseline, { good }, plain); }, "baseline is zero" },
    { "unknown camera node", [&](Logic* l) { l->Reconstruct(scene, Calibration(), { good }, unknownNode); },
      "vtkMRMLLinearTransformNode99" },
    { "no time stamp", [&](Logic* l) { l->Reconstruct(scene, Calibration(), { untimed }, tracked); }, "no time stamp" },
    { "negative tolerance", [&](Logic* l) { l->Reconstruct(scene, Calibration(), { good }, badTolerance); },
      "tolerance" },
    { "output elsewhere", [&](Logic* l) { l->Reconstruct(scene, Calibration(), { good }, plain, elsewhere); },
      "not in the scene" },
    { "existing output kept on error",
      [&](Logic* l) { l->Reconstruct(scene, Calibration(), { good, blank }, plain, existing); }, "no valid disparity" },
  };
  vtkNew<Logic> logic;
  for (const Case& c : cases)
  {
    SCOPED_TRACE(c.Name);
    const int before = scene->GetNumberOfNodes();
    ExpectThrowWith([&] { c.Run(logic); }, c.Phrase);
    EXPECT_EQ(scene->GetNumberOfNodes(), before);
    ASSERT_NE(existing->GetPoints(), nullptr);
    EXPECT_EQ(existing->GetPoints()->GetNumberOfPoints(), 1);
  }
}
