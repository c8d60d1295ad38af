// The registration module logic on scene nodes: known poses recovered in
// world coordinates, pairing by label or order, refusals that leave the
// output alone, undo, and ICP of kidney-surface points read from the shared data.
#include "MRMLTestUtilities.h"

#include "vtkSlicerRegistrationLogic.h"

#include "RegistrationVtk.h"

#include "vtkMRMLLinearTransformNode.h"
#include "vtkMRMLMarkupsFiducialNode.h"
#include "vtkMRMLModelNode.h"
#include "vtkMRMLModelStorageNode.h"
#include "vtkMRMLPointCloudNode.h"
#include "vtkMRMLScene.h"

#include <vtkCallbackCommand.h>
#include <vtkCommand.h>
#include <vtkMatrix4x4.h>
#include <vtkNew.h>
#include <vtkPoints.h>
#include <vtkPolyData.h>

#include <gtest/gtest.h>

#include <random>

namespace reg = lapnav::registration;

namespace
{
// A pose that rotates about a non-trivial axis and translates.
Eigen::Matrix4d Pose(double degrees, const Eigen::Vector3d& axis, const Eigen::Vector3d& translation)
{
  Eigen::Matrix3d r = Eigen::AngleAxisd(degrees * M_PI / 180.0, axis.normalized()).toRotationMatrix();
  return reg::ComposeTransform(r, translation);
}

const reg::Points Fiducials = { { 10, 20, 30 }, { -40, 5, 12 }, { 25, -35, 0 }, { 0, 0, -50 }, { 60, 40, -20 } };
const std::vector<std::string> Labels = { "A", "B", "C", "D", "E" };

vtkMRMLMarkupsFiducialNode* AddList(vtkMRMLScene* scene, const std::string& name, const reg::Points& points,
  const std::vector<std::string>& labels)
{
  auto* node = vtkMRMLMarkupsFiducialNode::SafeDownCast(scene->AddNewNodeByClass("vtkMRMLMarkupsFiducialNode", name));
  for (size_t i = 0; i < points.size(); ++i)
  {
    double p[3] = { points[i].x(), points[i].y(), points[i].z() };
    node->AddControlPoint(p, labels[i]);
  }
  return node;
}

vtkMRMLLinearTransformNode* AddTransform(vtkMRMLScene* scene, const std::string& name, const Eigen::Matrix4d& m)
{
  auto* node = vtkMRMLLinearTransformNode::SafeDownCast(scene->AddNewNodeByClass("vtkMRMLLinearTransformNode", name));
  vtkNew<vtkMatrix4x4> matrix;
  reg::ToVtkMatrix(m, matrix);
  node->SetMatrixTransformToParent(matrix);
  return node;
}

Eigen::Matrix4d MatrixOf(vtkMRMLLinearTransformNode* node)
{
  return reg::FromVtkMatrix(node->GetMatrixTransformToParent());
}

double MaxDifference(const Eigen::Matrix4d& a, const Eigen::Matrix4d& b)
{
  return (a - b).cwiseAbs().maxCoeff();
}

std::string Ref(vtkMRMLNode* node, const char* role)
{
  const char* id = node->GetNodeReferenceID(role);
  return id ? id : "";
}

struct Fixture
{
  vtkNew<vtkMRMLScene> Scene;
  vtkNew<vtkSlicerRegistrationLogic> Logic;
  Fixture() { this->Logic->SetMRMLScene(this->Scene); }
};
} // namespace

TEST(RegistrationLogic, PairedRecoversKnownPoseAndSetsReferences)
{
  Fixture f;
  const Eigen::Matrix4d truth = Pose(37.0, { 1, -2, 0.5 }, { 12.5, -7.0, 30.0 });
  auto* moving = AddList(f.Scene, "Image", Fiducials, Labels);
  auto* fixed = AddList(f.Scene, "Patient", reg::TransformPoints(truth, Fiducials), Labels);

  auto result = f.Logic->RegisterPairedPoints(moving, fixed, nullptr);
  ASSERT_TRUE(result.Success) << result.ErrorMessage;
  ASSERT_NE(result.OutputTransform, nullptr);
  EXPECT_TRUE(result.OutputTransformCreated);
  EXPECT_EQ(f.Scene->GetNodeByID(result.OutputTransform->GetID()), result.OutputTransform);
  EXPECT_LT(MaxDifference(MatrixOf(result.OutputTransform), truth), 1e-9);
  EXPECT_LT(result.Fre, 1e-9);
  EXPECT_EQ(result.PairedBy, vtkSlicerRegistrationLogic::Pairing::ByLabel);
  ASSERT_EQ(result.Residuals.size(), 5u);
  EXPECT_EQ(result.LeaveOneOutErrors.size(), 5u);
  EXPECT_EQ(result.Suspect, -1);
  EXPECT_EQ(Ref(result.OutputTransform, "spatialRegistrationMoving"), moving->GetID());
  EXPECT_EQ(Ref(result.OutputTransform, "spatialRegistrationFixed"), fixed->GetID());
  // A created node has no earlier state to go back to.
  EXPECT_FALSE(f.Logic->Undo(result.OutputTransform));
}

TEST(RegistrationLogic, PairedUsesWorldCoordinatesOfBothLists)
{
  Fixture f;
  const Eigen::Matrix4d truth = Pose(-20.0, { 0, 1, 1 }, { -5, 8, 2 });
  const Eigen::Matrix4d movingParent = Pose(50.0, { 1, 0, 0 }, { 100, 0, -40 });
  const Eigen::Matrix4d fixedParent = Pose(-15.0, { 0, 0, 1 }, { 0, 30, 0 });
  // Stored positions are local; world = parent * local.
  auto* moving = AddList(f.Scene, "Image", Fiducials, Labels);
  moving->SetAndObserveTransformNodeID(AddTransform(f.Scene, "ImageParent", movingParent)->GetID());
  const reg::Points movingWorld = reg::TransformPoints(movingParent, Fiducials);
  auto* fixed = AddList(f.Scene, "Patient",
    reg::TransformPoints(fixedParent.inverse() * truth, movingWorld), Labels);
  fixed->SetAndObserveTransformNodeID(AddTransform(f.Scene, "PatientParent", fixedParent)->GetID());

  auto result = f.Logic->RegisterPairedPoints(moving, fixed, nullptr);
  ASSERT_TRUE(result.Success) << result.ErrorMessage;
  EXPECT_LT(MaxDifference(result.Transform, truth), 1e-9);
  EXPECT_LT(MaxDifference(MatrixOf(result.OutputTransform), truth), 1e-9);
}

TEST(RegistrationLogic, PairsByLabelWhenLabelsMatchElseByOrder)
{
  Fixture f;
  const Eigen::Matrix4d truth = Pose(25.0, { 3, 1, -1 }, { 4, 5, 6 });
  const reg::Points fixedPoints = reg::TransformPoints(truth, Fiducials);
  auto* moving = AddList(f.Scene, "Image", Fiducials, Labels);
  // The same labels in another order: the labels say which is which.
  const std::vector<int> order = { 3, 0, 4, 1, 2 };
  reg::Points shuffled;
  std::vector<std::string> shuffledLabels;
  for (int i : order)
  {
    shuffled.push_back(fixedPoints[i]);
    shuffledLabels.push_back(Labels[i]);
  }
  auto* byLabel = AddList(f.Scene, "Shuffled", shuffled, shuffledLabels);
  auto labelResult = f.Logic->RegisterPairedPoints(moving, byLabel, nullptr);
  ASSERT_TRUE(labelResult.Success) << labelResult.ErrorMessage;
  EXPECT_EQ(labelResult.PairedBy, vtkSlicerRegistrationLogic::Pairing::ByLabel);
  EXPECT_LT(MaxDifference(labelResult.Transform, truth), 1e-9);
  EXPECT_EQ(labelResult.FixedIndices, std::vector<int>({ 1, 3, 4, 0, 2 }));

  // Other labels, same order: paired by order, still right.
  auto* byOrder = AddList(f.Scene, "Renamed", fixedPoints, { "P1", "P2", "P3", "P4", "P5" });
  auto orderResult = f.Logic->RegisterPairedPoints(moving, byOrder, nullptr);
  ASSERT_TRUE(orderResult.Success) << orderResult.ErrorMessage;
  EXPECT_EQ(orderResult.PairedBy, vtkSlicerRegistrationLogic::Pairing::ByOrder);
  EXPECT_LT(MaxDifference(orderResult.Transform, truth), 1e-9);

  // Shuffled with other labels: paired by order, hence wrongly, and the FRE shows it.
  auto* wrong = AddList(f.Scene, "ShuffledRenamed", shuffled, { "P1", "P2", "P3", "P4", "P5" });
  auto wrongResult = f.Logic->RegisterPairedPoints(moving, wrong, nullptr);
  ASSERT_TRUE(wrongResult.Success) << wrongResult.ErrorMessage;
  EXPECT_EQ(wrongResult.PairedBy, vtkSlicerRegistrationLogic::Pairing::ByOrder);
  EXPECT_GT(wrongResult.Fre, 5.0);
}

TEST(RegistrationLogic, PairedLeavesOutUndefinedPointsAndFlagsAMovedOne)
{
  Fixture f;
  const Eigen::Matrix4d truth = Pose(10.0, { 0, 0, 1 }, { 1, 2, 3 });
  reg::Points more = Fiducials;
  more.push_back({ -30, -30, 40 });
  more.push_back({ 45, -10, 35 });
  std::vector<std::string> labels = { "A", "B", "C", "D", "E", "F", "G" };
  reg::Points fixedPoints = reg::TransformPoints(truth, more);
  fixedPoints[2] += Eigen::Vector3d(0, 15, 0); // C was knocked
  auto* moving = AddList(f.Scene, "Image", more, labels);
  auto* fixed = AddList(f.Scene, "Patient", fixedPoints, labels);
  fixed->UnsetNthControlPointPosition(6);
  auto result = f.Logic->RegisterPairedPoints(moving, fixed, nullptr);
  ASSERT_TRUE(result.Success) << result.ErrorMessage;
  EXPECT_EQ(result.MovingIndices.size(), 6u);
  EXPECT_EQ(result.Suspect, 2);
  EXPECT_EQ(result.WorstPair, 2);
  EXPECT_EQ(result.Labels[static_cast<size_t>(result.Suspect)], "C");
}

struct RefusalCase
{
  std::string Name;
  reg::Points Moving;
  reg::Points Fixed;
  std::string Phrase;
};

class RegistrationLogicRefuses : public ::testing::TestWithParam<RefusalCase>
{
};

TEST_P(RegistrationLogicRefuses, LeavingTheOutputUntouched)
{
  const RefusalCase& c = GetParam();
  Fixture f;
  std::vector<std::string> labels;
  for (size_t i = 0; i < std::max(c.Moving.size(), c.Fixed.size()); ++i)
  {
    labels.push_back("L" + std::to_string(i));
  }
  auto* moving = AddList(f.Scene, "Moving", c.Moving, labels);
  auto* fixed = AddList(f.Scene, "Fixed", c.Fixed, labels);
  const Eigen::Matrix4d before = Pose(5.0, { 1, 1, 1 }, { 9, 8, 7 });
  auto* output = AddTransform(f.Scene, "Output", before);
  const int nodesBefore = f.Scene->GetNumberOfNodes();
  auto result = f.Logic->RegisterPairedPoints(moving, fixed, output);
  EXPECT_FALSE(result.Success);
  EXPECT_NE(result.ErrorMessage.find(c.Phrase), std::string::npos) << result.ErrorMessage;
  EXPECT_EQ(MatrixOf(output), before);
  EXPECT_EQ(Ref(output, "spatialRegistrationMoving"), "");
  EXPECT_EQ(f.Logic->GetNumberOfUndoSteps(output), 0);
  EXPECT_EQ(f.Scene->GetNumberOfNodes(), nodesBefore);
}

INSTANTIATE_TEST_SUITE_P(BadInput, RegistrationLogicRefuses,
  ::testing::Values(
    RefusalCase{ "Collinear", { { 0, 0, 0 }, { 10, 0, 0 }, { 20, 0, 0 }, { 30, 0.01, 0 } },
      { { 1, 0, 0 }, { 11, 0, 0 }, { 21, 0, 0 }, { 31, 0, 0 } }, "collinear" },
    RefusalCase{ "TwoPairs", { { 0, 0, 0 }, { 10, 0, 0 } }, { { 0, 0, 0 }, { 10, 0, 0 } }, "fewer than three" },
    RefusalCase{ "CountsDiffer", { { 0, 0, 0 }, { 10, 0, 0 }, { 0, 10, 0 } },
      { { 0, 0, 0 }, { 10, 0, 0 }, { 0, 10, 0 }, { 0, 0, 10 } }, "counts differ" }),
  [](const ::testing::TestParamInfo<RefusalCase>& info) { return info.param.Name; });

TEST(RegistrationLogic, UndoRestoresEachPreviousMatrixExactly)
{
  Fixture f;
  const Eigen::Matrix4d original = Pose(33.3, { 1, 2, 3 }, { -1.25, 0.1, 1e3 / 3.0 });
  auto* output = AddTransform(f.Scene, "Output", original);
  auto* moving = AddList(f.Scene, "Image", Fiducials, Labels);
  const Eigen::Matrix4d first = Pose(12.0, { 0, 1, 0 }, { 1, 1, 1 });
  const Eigen::Matrix4d second = Pose(-48.0, { 1, 0, 1 }, { 0, -3, 7 });
  auto* fixed1 = AddList(f.Scene, "Fixed1", reg::TransformPoints(first, Fiducials), Labels);
  auto* fixed2 = AddList(f.Scene, "Fixed2", reg::TransformPoints(second, Fiducials), Labels);

  ASSERT_TRUE(f.Logic->RegisterPairedPoints(moving, fixed1, output).Success);
  const Eigen::Matrix4d afterFirst = MatrixOf(output);
  ASSERT_TRUE(f.Logic->RegisterPairedPoints(moving, fixed2, output).Success);
  EXPECT_LT(MaxDifference(MatrixOf(output), second), 1e-9);
  EXPECT_EQ(Ref(output, "spatialRegistrationFixed"), fixed2->GetID());
  EXPECT_EQ(f.Logic->GetNumberOfUndoSteps(output), 2);

  ASSERT_TRUE(f.Logic->Undo(output));
  EXPECT_EQ(MatrixOf(output), afterFirst);
  EXPECT_EQ(Ref(output, "spatialRegistrationFixed"), fixed1->GetID());
  ASSERT_TRUE(f.Logic->Undo(output));
  EXPECT_EQ(MatrixOf(output), original);
  EXPECT_EQ(Ref(output, "spatialRegistrationMoving"), "");
  EXPECT_EQ(Ref(output, "spatialRegistrationFixed"), "");
  EXPECT_FALSE(f.Logic->Undo(output));
  EXPECT_EQ(MatrixOf(output), original);
}

TEST(RegistrationLogic, RegistersAMovingNodeUnderTheOutputInItsFrameBelowIt)
{
  // Slicer's layout: the image-space list sits under the transform that the
  // registration writes; whatever that transform held before must not matter.
  Fixture f;
  const Eigen::Matrix4d truth = Pose(20.0, Eigen::Vector3d(1, 2, 3), Eigen::Vector3d(10, -5, 7));
  for (const Eigen::Matrix4d& before : { Eigen::Matrix4d(Eigen::Matrix4d::Identity()),
         Pose(-35.0, Eigen::Vector3d(0, 1, 1), Eigen::Vector3d(-40, 3, 12)) })
  {
    auto* output = AddTransform(f.Scene, "Output", before);
    auto* moving = AddList(f.Scene, "Image", Fiducials, Labels);
    moving->SetAndObserveTransformNodeID(output->GetID());
    auto* fixed = AddList(f.Scene, "Patient", reg::TransformPoints(truth, Fiducials), Labels);
    auto result = f.Logic->RegisterPairedPoints(moving, fixed, output);
    ASSERT_TRUE(result.Success) << result.ErrorMessage;
    EXPECT_LT(MaxDifference(MatrixOf(output), truth), 1e-9);
    for (int i = 0; i < moving->GetNumberOfControlPoints(); ++i)
    {
      double p[3];
      double q[3];
      moving->GetNthControlPointPositionWorld(i, p);
      fixed->GetNthControlPointPositionWorld(i, q);
      EXPECT_LT((Eigen::Vector3d(p[0], p[1], p[2]) - Eigen::Vector3d(q[0], q[1], q[2])).norm(), 1e-9);
    }
  }
}

TEST(RegistrationLogic, RefusesAnOutputAboveTheFixedNode)
{
  Fixture f;
  auto* output = AddTransform(f.Scene, "Output", Eigen::Matrix4d::Identity());
  auto* moving = AddList(f.Scene, "Image", Fiducials, Labels);
  auto* fixed = AddList(f.Scene, "Patient", Fiducials, Labels);
  fixed->SetAndObserveTransformNodeID(output->GetID());
  auto result = f.Logic->RegisterPairedPoints(moving, fixed, output);
  EXPECT_FALSE(result.Success);
  EXPECT_NE(result.ErrorMessage.find("is under the output transform"), std::string::npos) << result.ErrorMessage;
}

namespace
{
// Points sampled uniformly on the triangles of `surface` whose centroid
// satisfies `keep`, with isotropic Gaussian noise.
template <typename Keep>
reg::Points SampleSurface(const reg::Surface& surface, int count, double sigma, std::mt19937_64& random, Keep keep)
{
  std::vector<int> triangles;
  std::vector<double> areas;
  for (size_t t = 0; t < surface.triangles.size(); ++t)
  {
    const auto& tri = surface.triangles[t];
    const Eigen::Vector3d& a = surface.points[tri[0]];
    const Eigen::Vector3d& b = surface.points[tri[1]];
    const Eigen::Vector3d& c = surface.points[tri[2]];
    if (keep((a + b + c) / 3.0))
    {
      triangles.push_back(static_cast<int>(t));
      areas.push_back(0.5 * (b - a).cross(c - a).norm());
    }
  }
  std::discrete_distribution<int> pick(areas.begin(), areas.end());
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  std::normal_distribution<double> noise(0.0, sigma);
  reg::Points points;
  for (int i = 0; i < count; ++i)
  {
    const auto& tri = surface.triangles[triangles[pick(random)]];
    double u = uniform(random);
    double v = uniform(random);
    if (u + v > 1.0)
    {
      u = 1.0 - u;
      v = 1.0 - v;
    }
    Eigen::Vector3d p = surface.points[tri[0]] + u * (surface.points[tri[1]] - surface.points[tri[0]]) +
      v * (surface.points[tri[2]] - surface.points[tri[0]]);
    points.push_back(p + Eigen::Vector3d(noise(random), noise(random), noise(random)));
  }
  return points;
}

// RMS distance between where two transforms put the targets.
double TargetError(const Eigen::Matrix4d& a, const Eigen::Matrix4d& b, const reg::Points& targets)
{
  double sum = 0.0;
  for (const auto& t : targets)
  {
    sum += (reg::TransformPoint(a, t) - reg::TransformPoint(b, t)).squaredNorm();
  }
  return std::sqrt(sum / static_cast<double>(targets.size()));
}
} // namespace

TEST(RegistrationLogic, IcpRecoversKidneyPoseInWorldCoordinates)
{
  LAPNAV_REQUIRE_SHARED_DATA(path, "sksvtk_kidney/kidney.vtk");
  Fixture f;
  auto* kidney = vtkMRMLModelNode::SafeDownCast(f.Scene->AddNewNodeByClass("vtkMRMLModelNode", "Kidney"));
  vtkNew<vtkMRMLModelStorageNode> storage;
  storage->SetFileName(path);
  ASSERT_TRUE(storage->ReadData(kidney)) << storage->GetErrorMessage();
  ASSERT_GT(kidney->GetNumberOfPoints(), 1000);
  // The model sits under a transform: the logic must register to where it is drawn.
  const Eigen::Matrix4d kidneyParent = Pose(30.0, { 0, 1, 0 }, { 20, -10, 5 });
  kidney->SetAndObserveTransformNodeID(AddTransform(f.Scene, "KidneyToWorld", kidneyParent)->GetID());

  reg::Surface local = reg::SurfaceFromPolyData(kidney->GetPolyData());
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  for (const auto& p : local.points)
  {
    centre += p / static_cast<double>(local.points.size());
  }
  std::mt19937_64 random(20240);
  // One half of the organ (x below its centre) is exposed; the rest is under the cloth.
  const reg::Points exposed =
    SampleSurface(local, 200, 0.5, random, [&](const Eigen::Vector3d& p) { return p.x() < centre.x(); });
  const reg::Points exposedWorld = reg::TransformPoints(kidneyParent, exposed);
  // Where the tracked points arrive: the truth fixed <- moving is `truth`.
  const Eigen::Matrix4d truth = Pose(8.0, { 1, 2, -1 }, { 3.0, -4.0, 2.5 });
  Eigen::Vector3d worldCentre = reg::TransformPoint(kidneyParent, centre);
  Eigen::Matrix4d aboutCentre = Eigen::Matrix4d::Identity();
  aboutCentre.topRightCorner<3, 1>() = worldCentre - truth.topLeftCorner<3, 3>() * worldCentre;
  // Rotated about the organ's centre, so that 8 degrees do not swing it far away.
  Eigen::Matrix4d pose = aboutCentre;
  pose.topLeftCorner<3, 3>() = truth.topLeftCorner<3, 3>();
  pose.topRightCorner<3, 1>() += truth.topRightCorner<3, 1>();
  const reg::Points movingPoints = reg::TransformPoints(pose.inverse(), exposedWorld);

  auto* cloud = vtkMRMLPointCloudNode::SafeDownCast(f.Scene->AddNewNodeByClass("vtkMRMLPointCloudNode", "Trace"));
  vtkNew<vtkPoints> points;
  for (const auto& p : movingPoints)
  {
    points->InsertNextPoint(p.x(), p.y(), p.z());
  }
  cloud->SetPoints(points);

  std::vector<double> progress;
  vtkNew<vtkCallbackCommand> observer;
  observer->SetClientData(&progress);
  observer->SetCallback([](vtkObject*, unsigned long, void* clientData, void* callData) {
    static_cast<std::vector<double>*>(clientData)->push_back(*static_cast<double*>(callData));
  });
  f.Logic->AddObserver(vtkCommand::ProgressEvent, observer);

  reg::IcpOptions options;
  options.method = reg::IcpMethod::PointToPlane;
  auto result = f.Logic->RegisterIcp(cloud, kidney, nullptr, options);
  ASSERT_TRUE(result.Success) << result.ErrorMessage;
  EXPECT_EQ(result.NumberOfMovingPoints, 200);
  EXPECT_EQ(Ref(result.OutputTransform, "spatialRegistrationMoving"), cloud->GetID());
  EXPECT_EQ(Ref(result.OutputTransform, "spatialRegistrationFixed"), kidney->GetID());
  EXPECT_GT(result.Icp.inlierFraction, 0.99);
  EXPECT_LT(result.Icp.rms, 1.0);
  // TRE at the model's vertices (all of them, the hidden half too), in world.
  const reg::Points targets = reg::TransformPoints(kidneyParent, local.points);
  const double tre = TargetError(MatrixOf(result.OutputTransform), pose, targets);
  std::printf("[ ICP      ] kidney, 200 noisy points from one half: TRE %.3f mm, RMS %.3f mm, %d iterations, %s\n", tre,
    result.Icp.rms, result.Icp.iterations, result.Icp.message.c_str());
  EXPECT_LT(tre, 0.5);
  ASSERT_GE(progress.size(), 2u);
  EXPECT_EQ(progress.front(), 0.0);
  EXPECT_EQ(progress.back(), 1.0);
}

TEST(RegistrationLogic, IcpRefusesWrongNodeTypesAndEmptyInput)
{
  Fixture f;
  auto* markups = AddList(f.Scene, "Points", Fiducials, Labels);
  auto* model = vtkMRMLModelNode::SafeDownCast(f.Scene->AddNewNodeByClass("vtkMRMLModelNode", "Empty"));
  auto* output = AddTransform(f.Scene, "Output", Eigen::Matrix4d::Identity());
  auto asFixed = f.Logic->RegisterIcp(model, markups, output);
  EXPECT_FALSE(asFixed.Success);
  EXPECT_NE(asFixed.ErrorMessage.find("must be a model or point cloud"), std::string::npos) << asFixed.ErrorMessage;
  auto empty = f.Logic->RegisterIcp(markups, model, output);
  EXPECT_FALSE(empty.Success);
  EXPECT_NE(empty.ErrorMessage.find("has no points"), std::string::npos) << empty.ErrorMessage;
  EXPECT_EQ(MatrixOf(output), Eigen::Matrix4d::Identity());
  EXPECT_EQ(f.Logic->GetNumberOfUndoSteps(output), 0);
}
