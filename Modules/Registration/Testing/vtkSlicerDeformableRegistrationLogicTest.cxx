// Scene-level FFD: the result node holds the Logic's grid as its transform to
// parent, nodes hardened under it land where the Logic's grid maps them, and
// the node survives an ITK .h5/.tfm round trip; bad input is refused.
#include "MRMLTestUtilities.h"

#include "vtkSlicerDeformableRegistrationLogic.h"

#include "DeformationSimulation.h"

#include "vtkLapNavBSplineTransform.h"
#include "vtkMRMLBSplineTransformNode.h"
#include "vtkMRMLMarkupsFiducialNode.h"
#include "vtkMRMLModelNode.h"
#include "vtkMRMLScene.h"
#include "vtkMRMLTransformStorageNode.h"

#include <vtkNew.h>
#include <vtkPoints.h>
#include <vtkPolyData.h>

#include <gtest/gtest.h>

namespace def = lapnav::deformable;

namespace
{
vtkMRMLModelNode* AddModel(vtkMRMLScene* scene, const def::Points3& points, const std::string& name)
{
  vtkNew<vtkPoints> vtkpoints;
  vtkpoints->SetDataTypeToDouble();
  for (const auto& p : points)
    vtkpoints->InsertNextPoint(p.data());
  vtkNew<vtkPolyData> polyData;
  polyData->SetPoints(vtkpoints);
  auto* model = vtkMRMLModelNode::SafeDownCast(scene->AddNewNodeByClass("vtkMRMLModelNode", name));
  model->SetAndObservePolyData(polyData);
  return model;
}

def::Points3 Lattice(int n, double step)
{
  def::Points3 points;
  for (int k = 0; k < n; ++k)
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i)
        points.emplace_back(10 + step * i, -20 + step * j, 5 + step * k);
  return points;
}

struct Registered
{
  vtkNew<vtkMRMLScene> scene;
  vtkNew<vtkSlicerDeformableRegistrationLogic> logic;
  def::Points3 moving;
  vtkSlicerDeformableRegistrationLogic::FfdResult result;

  Registered()
  {
    moving = Lattice(9, 4.0);
    def::GaussianDeformation<3> bump;
    bump.centre = moving[moving.size() / 2];
    bump.displacement = Eigen::Vector3d(0.5, -0.3, 1.5);
    bump.sigma = 8;
    logic->SetMRMLScene(scene);
    vtkMRMLModelNode* movingNode = AddModel(scene, moving, "Kidney");
    vtkMRMLModelNode* fixedNode = AddModel(scene, bump.Apply(moving), "Cloud");
    def::FfdOptions options;
    options.grid.controlPoints = 8;
    result = logic->RegisterFfd(movingNode, fixedNode, nullptr, options);
  }
};
} // namespace

TEST(DeformableRegistrationLogic, ResultNodeIsTheLogicGrid)
{
  Registered r;
  ASSERT_TRUE(r.result.Success) << r.result.ErrorMessage;
  ASSERT_NE(r.result.OutputTransform, nullptr);
  EXPECT_TRUE(r.result.OutputTransformCreated);
  EXPECT_GT(r.result.Ffd.relativeRmseReduction, 0.5);
  vtkMRMLBSplineTransformNode* node = r.result.OutputTransform;
  EXPECT_FALSE(node->GetGridIsTransformFromParent());
  int size[3];
  node->GetGridSize(size);
  for (int a = 0; a < 3; ++a)
    EXPECT_EQ(size[a], 8);
  EXPECT_EQ(node->GetCoefficients(), r.result.Ffd.grid.coefficients);
  ASSERT_NE(node->GetNodeReference("spatialRegistrationMoving"), nullptr);
  EXPECT_STREQ(node->GetNodeReference("spatialRegistrationMoving")->GetName(), "Kidney");
  EXPECT_STREQ(node->GetNodeReference("spatialRegistrationFixed")->GetName(), "Cloud");
}

TEST(DeformableRegistrationLogic, HardenedNodesLandWhereTheLogicSays)
{
  Registered r;
  ASSERT_TRUE(r.result.Success) << r.result.ErrorMessage;
  const def::BSplineGrid3& grid = r.result.Ffd.grid;
  // Another model (a few lattice points and points between them) and targets.
  def::Points3 others = { r.moving[5], r.moving[300], { 21.3, -7.7, 17.1 }, { 30.2, 1.5, 22.4 } };
  vtkMRMLModelNode* model = AddModel(r.scene, others, "Tumour");
  auto* targets =
    vtkMRMLMarkupsFiducialNode::SafeDownCast(r.scene->AddNewNodeByClass("vtkMRMLMarkupsFiducialNode", "Targets"));
  const def::Points3 targetPoints = { { 20, -10, 15 }, { 26.5, -4.25, 21 }, { 14, -16, 9 } };
  for (const auto& p : targetPoints)
    targets->AddControlPoint(p.data(), "T");
  ASSERT_TRUE(model->SetAndObserveTransformNodeID(r.result.OutputTransform->GetID()));
  ASSERT_TRUE(targets->SetAndObserveTransformNodeID(r.result.OutputTransform->GetID()));
  ASSERT_TRUE(model->HardenTransform());
  ASSERT_TRUE(targets->HardenTransform());
  double moved = 0;
  for (size_t i = 0; i < others.size(); ++i)
  {
    double p[3];
    model->GetPolyData()->GetPoint(static_cast<vtkIdType>(i), p);
    const Eigen::Vector3d expected = grid.Transform(others[i]);
    for (int a = 0; a < 3; ++a)
      EXPECT_NEAR(p[a], expected[a], 1e-9);
    moved = std::max(moved, (expected - others[i]).norm());
  }
  EXPECT_GT(moved, 0.3) << "the test must move points to mean anything";
  for (int i = 0; i < 3; ++i)
  {
    double p[3];
    targets->GetNthControlPointPosition(i, p);
    const Eigen::Vector3d expected = grid.Transform(targetPoints[static_cast<size_t>(i)]);
    for (int a = 0; a < 3; ++a)
      EXPECT_NEAR(p[a], expected[a], 1e-9);
  }
}

TEST(DeformableRegistrationLogic, SavedTransformReadsBackExactly)
{
  Registered r;
  ASSERT_TRUE(r.result.Success) << r.result.ErrorMessage;
  mrmltest::TemporaryDirectory dir;
  for (const char* name : { "ffd.h5", "ffd.tfm" })
  {
    vtkNew<vtkMRMLTransformStorageNode> storage;
    ASSERT_TRUE(storage->WriteDataToPath(r.result.OutputTransform, dir.File(name))) << name;
    vtkNew<vtkMRMLBSplineTransformNode> read;
    ASSERT_TRUE(storage->ReadDataFromPath(read, dir.File(name))) << name;
    EXPECT_FALSE(read->GetGridIsTransformFromParent()) << name;
    const std::vector<double>& a = read->GetCoefficients();
    const std::vector<double>& b = r.result.Ffd.grid.coefficients;
    ASSERT_EQ(a.size(), b.size());
    for (size_t i = 0; i < a.size(); ++i)
      ASSERT_NEAR(a[i], b[i], 1e-12) << name;
    for (const auto& p : { r.moving[10], r.moving[200], Eigen::Vector3d(22.2, -9.9, 14.4) })
    {
      double in[3] = { p.x(), p.y(), p.z() };
      double out[3];
      read->GetTransformToParent()->TransformPoint(in, out);
      const Eigen::Vector3d expected = r.result.Ffd.grid.Transform(p);
      for (int c = 0; c < 3; ++c)
        EXPECT_NEAR(out[c], expected[c], 1e-9) << name;
    }
  }
}

TEST(DeformableRegistrationLogic, BadInputIsRefused)
{
  vtkNew<vtkMRMLScene> scene;
  vtkNew<vtkSlicerDeformableRegistrationLogic> logic;
  logic->SetMRMLScene(scene);
  vtkMRMLModelNode* moving = AddModel(scene, Lattice(5, 4.0), "Moving");
  vtkMRMLModelNode* empty = AddModel(scene, {}, "Empty");
  auto* markups =
    vtkMRMLMarkupsFiducialNode::SafeDownCast(scene->AddNewNodeByClass("vtkMRMLMarkupsFiducialNode", "Points"));
  def::Points3 flat;
  for (int j = 0; j < 5; ++j)
    for (int i = 0; i < 5; ++i)
      flat.emplace_back(i, j, 0.0);
  vtkMRMLModelNode* flatModel = AddModel(scene, flat, "Flat");

  auto expectRefusal = [&](vtkMRMLNode* m, vtkMRMLNode* f, const std::string& phrase) {
    const auto result = logic->RegisterFfd(m, f, nullptr);
    EXPECT_FALSE(result.Success) << phrase;
    EXPECT_NE(result.ErrorMessage.find(phrase), std::string::npos) << result.ErrorMessage;
  };
  expectRefusal(moving, empty, "has no points");
  expectRefusal(empty, moving, "has no points");
  expectRefusal(moving, markups, "fixed node must be a model");
  expectRefusal(nullptr, moving, "needs a moving and a fixed node");
  expectRefusal(flatModel, moving, "flat");
  EXPECT_EQ(scene->GetNodesByClass("vtkMRMLBSplineTransformNode").size(), 0u) << "nothing written on refusal";
}
