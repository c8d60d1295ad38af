#include "vtkSlicerRegistrationReportLogic.h"

#include "vtkSlicerRegistrationWorkflowLogic.h"
#include "RegistrationTestData.h"

#include "FiducialErrors.h"
#include "RegistrationErrors.h"
#include "StudySimulation.h"

#include "MRMLTestUtilities.h"

#include "vtkMRMLBSplineTransformNode.h"
#include "vtkMRMLLinearTransformNode.h"
#include "vtkMRMLMarkupsFiducialNode.h"
#include "vtkMRMLModelNode.h"
#include "vtkMRMLScene.h"
#include "vtkMRMLScriptedModuleNode.h"
#include "vtkMRMLTransformableNode.h"

#include <vtkCellArray.h>
#include <vtkMatrix4x4.h>
#include <vtkNew.h>
#include <vtkPoints.h>
#include <vtkPolyData.h>

#include <Eigen/Geometry>

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

namespace reg = lapnav::registration;
namespace sim = lapnav::simulation;
namespace met = lapnav::metrics;
using Report = vtkSlicerRegistrationReportLogic;
using Workflow = vtkSlicerRegistrationWorkflowLogic;
using StepReport = vtkSlicerRegistrationReportLogic::StepReport;

namespace
{
Eigen::Matrix4d Pose(double angleDegrees, const Eigen::Vector3d& axis, const Eigen::Vector3d& translation)
{
  Eigen::Affine3d a = Eigen::Translation3d(translation) * Eigen::AngleAxisd(angleDegrees * M_PI / 180.0, axis.normalized());
  return a.matrix();
}

Eigen::Matrix4d Shift(double x, double y, double z)
{
  return Pose(0.0, Eigen::Vector3d::UnitZ(), Eigen::Vector3d(x, y, z));
}

Eigen::Vector3d Apply(const Eigen::Matrix4d& m, const Eigen::Vector3d& p)
{
  return (m * p.homogeneous()).head<3>();
}

vtkMRMLLinearTransformNode* AddTransform(vtkMRMLScene* scene, const std::string& name, const Eigen::Matrix4d& m)
{
  auto* node = vtkMRMLLinearTransformNode::SafeDownCast(scene->AddNewNodeByClass("vtkMRMLLinearTransformNode", name));
  vtkNew<vtkMatrix4x4> v;
  for (int r = 0; r < 4; ++r)
  {
    for (int c = 0; c < 4; ++c)
    {
      v->SetElement(r, c, m(r, c));
    }
  }
  node->SetMatrixTransformToParent(v);
  return node;
}

vtkMRMLMarkupsFiducialNode* AddPoints(vtkMRMLScene* scene, const std::string& name, const reg::Points& points,
  const std::string& prefix)
{
  auto* node = vtkMRMLMarkupsFiducialNode::SafeDownCast(scene->AddNewNodeByClass("vtkMRMLMarkupsFiducialNode", name));
  for (size_t i = 0; i < points.size(); ++i)
  {
    node->AddControlPoint(points[i].data(), prefix + std::to_string(i + 1));
  }
  return node;
}

// A workflow parameter node built by hand with known transforms: the truth,
// IA = truth shifted by (3, 4, 0) mm (TRE 5 everywhere), ICP = truth (TRE 0),
// SR = truth after resection shifted by 1 mm (TRE 1 everywhere). Fiducials
// and landmarks on a 40 mm square in z = 0, where Fitzpatrick's formula has
// a closed form (SquarePrediction); the re-acquired fiducials are off by
// known offsets, the third the farthest.
struct HandBuiltWorkflow
{
  vtkNew<vtkMRMLScene> Scene;
  vtkMRMLScriptedModuleNode* Node = nullptr;
  const Eigen::Matrix4d TruePrimary = Pose(30.0, Eigen::Vector3d(0, 0, 1), Eigen::Vector3d(10, 20, 30));
  const Eigen::Matrix4d TrueSecondary = Pose(20.0, Eigen::Vector3d(1, 0.5, 0), Eigen::Vector3d(-5, 0, 12));
  const reg::Points Targets = { { 0, 0, 0 }, { 0, 0, 30 }, { 0, 0, -30 }, { 15, -10, 5 } };
  const reg::Points Square = { { 20, 20, 0 }, { -20, 20, 0 }, { -20, -20, 0 }, { 20, -20, 0 } };
  const reg::Points Offsets = { { 0.3, 0, 0 }, { 0, -0.4, 0 }, { 0, 0, 1.2 }, { 0.5, 0, 0 } };
  Eigen::Matrix4d Secondary;

  explicit HandBuiltWorkflow(const std::string& step = "complete", bool truth = true)
  {
    this->Node =
      vtkMRMLScriptedModuleNode::SafeDownCast(this->Scene->AddNewNodeByClass("vtkMRMLScriptedModuleNode", "wf"));
    this->Node->SetModuleName(Workflow::GetModuleName());
    this->Node->SetParameter("step", step);
    this->Secondary = Shift(0, 0, 1) * this->TrueSecondary;
    auto set = [&](const char* role, vtkMRMLNode* n) { this->Node->SetNodeReferenceID(role, n->GetID()); };
    set(Workflow::InitialAlignmentRole(), AddTransform(this->Scene, "IA", Shift(3, 4, 0) * this->TruePrimary));
    set(Workflow::PrimaryRegistrationRole(), AddTransform(this->Scene, "ICP", this->TruePrimary));
    set(Workflow::SecondaryRegistrationRole(), AddTransform(this->Scene, "SR", this->Secondary));
    if (truth)
    {
      set(Workflow::TruePrimaryRole(), AddTransform(this->Scene, "TruthP", this->TruePrimary));
      set(Workflow::TrueSecondaryRole(), AddTransform(this->Scene, "TruthS", this->TrueSecondary));
    }
    set(Workflow::TargetsRole(), AddPoints(this->Scene, "Targets", this->Targets, "T"));
    reg::Points acquiredLandmarks, reacquired;
    for (size_t i = 0; i < this->Square.size(); ++i)
    {
      acquiredLandmarks.push_back(Apply(this->TruePrimary, this->Square[i]));
      reacquired.push_back(Apply(this->Secondary, this->Square[i]) + this->Offsets[i]);
    }
    set(Workflow::PlannedLandmarksRole(), AddPoints(this->Scene, "Plan", this->Square, "L"));
    set(Workflow::AcquiredLandmarksRole(), AddPoints(this->Scene, "Acquired", acquiredLandmarks, "L"));
    set(Workflow::StoredFiducialsRole(), AddPoints(this->Scene, "Stored", this->Square, "F"));
    set(Workflow::ReacquiredFiducialsRole(), AddPoints(this->Scene, "Reacquired", reacquired, "F"));
    this->Node->SetParameter("initialAlignmentFre", "5");
    this->Node->SetParameter("primaryRms", "0.75");
    this->Node->SetParameter("secondaryFre", "0.9");
  }
};

// Fitzpatrick's E[TRE^2] for four fiducials at (+-20, +-20, 0): the principal
// axes are x, y, z with f_x^2 = f_y^2 = 400, f_z^2 = 800 mm^2, so
// TRE^2 = FLE^2 / 4 (1 + (y^2 + z^2) / 1200 + (x^2 + z^2) / 1200 + (x^2 + y^2) / 2400).
double SquarePrediction(const Eigen::Vector3d& t, double fle)
{
  const double x2 = t.x() * t.x(), y2 = t.y() * t.y(), z2 = t.z() * t.z();
  return std::sqrt(fle * fle / 4.0 * (1.0 + (y2 + z2) / 1200.0 + (x2 + z2) / 1200.0 + (x2 + y2) / 2400.0));
}

std::vector<std::vector<std::string>> ParseCsv(const std::string& text)
{
  std::vector<std::vector<std::string>> rows;
  std::istringstream in(text);
  std::string line;
  while (std::getline(in, line))
  {
    std::vector<std::string> cells;
    std::string cell;
    std::istringstream l(line);
    while (std::getline(l, cell, ','))
    {
      cells.push_back(cell);
    }
    if (!line.empty() && line.back() == ',')
    {
      cells.push_back("");
    }
    rows.push_back(cells);
  }
  return rows;
}
} // namespace

TEST(RegistrationReport, HandBuiltScenesKnownTransformsGiveTheirExactTre)
{
  HandBuiltWorkflow w;
  w.Node->SetParameter("reportFle", "2");
  vtkNew<Report> logic;
  const Report::Report r = logic->Compute(w.Node);
  EXPECT_EQ(r.GroundTruth, "transforms");
  ASSERT_EQ(r.Steps.size(), 3u); // no refinement in this workflow
  EXPECT_EQ(r.Steps[0].Definition.Key, "IA");
  EXPECT_EQ(r.Steps[1].Definition.Key, "ICP");
  EXPECT_EQ(r.Steps[2].Definition.Key, "SR");
  ASSERT_EQ(r.TargetLabels, (std::vector<std::string>{ "T1", "T2", "T3", "T4" }));
  const double expected[3] = { 5.0, 0.0, 1.0 };
  for (int s = 0; s < 3; ++s)
  {
    SCOPED_TRACE(r.Steps[s].Definition.Key);
    ASSERT_TRUE(r.Steps[s].HasTre);
    for (double tre : r.Steps[s].Tre)
    {
      EXPECT_NEAR(tre, expected[s], 1e-9);
    }
    EXPECT_NEAR(r.Steps[s].TreSummary.Mean, expected[s], 1e-9);
    EXPECT_NEAR(r.Steps[s].TreSummary.Maximum, expected[s], 1e-9);
    EXPECT_NEAR(r.Steps[s].TreSummary.StandardDeviation, 0.0, 1e-9);
  }
  // The storage error is SR - ICP: 1 mm at every target.
  ASSERT_EQ(r.TreIncrease.size(), 4u);
  for (double d : r.TreIncrease)
  {
    EXPECT_NEAR(d, 1.0, 1e-9);
  }
  EXPECT_NEAR(r.TreIncreaseSummary.Mean, 1.0, 1e-9);

  // Recorded errors, residuals and the worst fiducial.
  EXPECT_DOUBLE_EQ(r.Steps[0].Error, 5.0);
  EXPECT_DOUBLE_EQ(r.Steps[1].Error, 0.75);
  EXPECT_DOUBLE_EQ(r.Steps[2].Error, 0.9);
  EXPECT_EQ(r.Steps[1].Definition.ErrorName, "RMS");
  EXPECT_TRUE(r.Steps[1].Residuals.empty());
  EXPECT_TRUE(r.Steps[1].PredictedTre.empty());
  const StepReport& sr = r.Steps[2];
  ASSERT_EQ(sr.Residuals.size(), 4u);
  for (size_t i = 0; i < 4; ++i)
  {
    EXPECT_NEAR(sr.Residuals[i], w.Offsets[i].norm(), 1e-9);
    EXPECT_NEAR(r.Steps[0].Residuals[i], 5.0, 1e-9);
  }
  EXPECT_EQ(sr.WorstFiducial, 2);
  EXPECT_EQ(sr.FiducialLabels[2], "F3");
  EXPECT_NEAR(sr.ResidualRms, std::sqrt((0.09 + 0.16 + 1.44 + 0.25) / 4.0), 1e-9);

  // Fitzpatrick with the FLE setting (2 mm), against the closed form.
  for (int s : { 0, 2 })
  {
    EXPECT_EQ(r.Steps[s].FleSource, "reportFle setting");
    ASSERT_EQ(r.Steps[s].PredictedTre.size(), 4u);
    for (size_t t = 0; t < 4; ++t)
    {
      EXPECT_NEAR(r.Steps[s].PredictedTre[t], SquarePrediction(w.Targets[t], 2.0), 1e-9) << "target " << t;
    }
  }
  EXPECT_NEAR(sr.PredictedTre[0], 1.0, 1e-9);            // at the centroid: FLE / sqrt(N)
  EXPECT_NEAR(sr.PredictedTre[1], std::sqrt(2.5), 1e-9); // 30 mm off the plane
}

TEST(RegistrationReport, TheFleComesFromOptionsSettingSimulationOrTheFre)
{
  HandBuiltWorkflow w;
  vtkNew<Report> logic;
  // Nothing set: estimated from each step's FRE, FLE = FRE / sqrt(1 - 2/N).
  w.Node->SetParameter("initialAlignmentFre", "1.4142135623730951"); // sqrt(2)
  Report::Report r = logic->Compute(w.Node);
  EXPECT_EQ(r.Steps[0].FleSource, "estimated from the initial alignment FRE");
  EXPECT_NEAR(r.Steps[0].Fle, 2.0, 1e-9);
  EXPECT_NEAR(r.Steps[0].PredictedTre[0], 1.0, 1e-9);
  EXPECT_EQ(r.Steps[2].FleSource, "estimated from the secondary FRE");
  EXPECT_NEAR(r.Steps[2].Fle, 0.9 * std::sqrt(2.0), 1e-9);
  // A simulated session: sqrt(6) sigma for the secondary (both sets touched), not for the IA.
  w.Node->SetParameter("simulatedPointerFle", "0.5");
  r = logic->Compute(w.Node);
  EXPECT_EQ(r.Steps[2].FleSource, "simulated pointer FLE, both fiducial sets");
  EXPECT_NEAR(r.Steps[2].Fle, std::sqrt(6.0) * 0.5, 1e-12);
  EXPECT_EQ(r.Steps[0].FleSource, "estimated from the initial alignment FRE");
  // The setting wins over the simulation, the options over both.
  w.Node->SetParameter("reportFle", "1.5");
  r = logic->Compute(w.Node);
  EXPECT_NEAR(r.Steps[2].Fle, 1.5, 1e-12);
  Report::Options options;
  options.Fle = 4.0;
  r = logic->Compute(w.Node, options);
  EXPECT_EQ(r.Steps[2].FleSource, "given FLE");
  EXPECT_NEAR(r.Steps[2].PredictedTre[0], 2.0, 1e-9);
}

TEST(RegistrationReport, WithoutGroundTruthTheTreIsNaNAndThePredictionStays)
{
  HandBuiltWorkflow w("complete", false);
  w.Node->SetParameter("reportFle", "2");
  vtkNew<Report> logic;
  const Report::Report r = logic->Compute(w.Node);
  EXPECT_EQ(r.GroundTruth, "none");
  ASSERT_EQ(r.Steps.size(), 3u);
  for (const StepReport& s : r.Steps)
  {
    EXPECT_FALSE(s.HasTre);
    ASSERT_EQ(s.Tre.size(), 4u);
    for (double t : s.Tre)
    {
      EXPECT_TRUE(std::isnan(t));
    }
  }
  EXPECT_TRUE(r.TreIncrease.empty());
  ASSERT_EQ(r.Steps[2].PredictedTre.size(), 4u);
  EXPECT_NEAR(r.Steps[2].PredictedTre[0], 1.0, 1e-9);
  EXPECT_EQ(r.Steps[2].WorstFiducial, 2);
  // The CSV leaves the TRE cells empty and keeps the prediction.
  const auto rows = ParseCsv(Report::ToCsv(r));
  ASSERT_EQ(rows.size(), 1u + 4u * 3u);
  for (size_t i = 1; i < rows.size(); ++i)
  {
    ASSERT_EQ(rows[i].size(), 7u) << i;
    EXPECT_EQ(rows[i][2], "") << i;
  }
  EXPECT_NEAR(std::stod(rows[3][3]), 1.0, 1e-12); // T1, SR
}

TEST(RegistrationReport, OnlyTheStepsDoneAppear)
{
  const struct
  {
    const char* Step;
    std::vector<std::string> Keys;
  } cases[] = {
    { "planning", {} },
    { "landmarkAcquisition", {} },
    { "surfaceAcquisition", { "IA" } },
    { "fiducialStorage", { "IA", "ICP" } },
    { "secondaryRegistration", { "IA", "ICP" } },
    { "complete", { "IA", "ICP", "SR" } },
  };
  vtkNew<Report> logic;
  for (const auto& c : cases)
  {
    SCOPED_TRACE(c.Step);
    HandBuiltWorkflow w(c.Step);
    const Report::Report r = logic->Compute(w.Node);
    std::vector<std::string> keys;
    for (const StepReport& s : r.Steps)
    {
      keys.push_back(s.Definition.Key);
    }
    EXPECT_EQ(keys, c.Keys);
    EXPECT_EQ(r.WorkflowStep, c.Step);
    EXPECT_TRUE(r.TreIncrease.empty() || std::string(c.Step) == "complete");
  }
}

TEST(RegistrationReport, TheRefinedSecondaryAppearsWhenTheWorkflowHasItAndComposesWithTheSecondary)
{
  HandBuiltWorkflow w;
  // As the workflow keeps it: the refinement above the SR (the SR's parent).
  // R * SR = the true secondary pose, so the refined TRE is 0 while the SR's
  // own TRE stays 1 mm (the report does not follow the SR up to world).
  vtkMRMLLinearTransformNode* refined = AddTransform(w.Scene, "Refined", Shift(0, 0, -1));
  vtkMRMLTransformableNode::SafeDownCast(w.Node->GetNodeReference(Workflow::SecondaryRegistrationRole()))
    ->SetAndObserveTransformNodeID(refined->GetID());
  w.Node->SetNodeReferenceID(Report::RefinedSecondaryRole(), refined->GetID());
  w.Node->SetParameter("refinementRmseAfter", "0.25");
  vtkNew<Report> logic;
  Report::Report report = logic->Compute(w.Node);
  ASSERT_EQ(report.Steps.size(), 4u);
  EXPECT_EQ(report.Steps[3].Definition.Key, "SR+FFD");
  for (size_t t = 0; t < 4; ++t)
  {
    EXPECT_NEAR(report.Steps[3].Tre[t], 0.0, 1e-9);
    EXPECT_NEAR(report.Steps[2].Tre[t], 1.0, 1e-9);
  }
  EXPECT_DOUBLE_EQ(report.Steps[3].Error, 0.25);
  // The list of steps is data: keep only the ICP.
  std::vector<Report::StepDefinition> steps = Report::DefaultSteps();
  logic->SetSteps({ steps[1] });
  report = logic->Compute(w.Node);
  ASSERT_EQ(report.Steps.size(), 1u);
  EXPECT_EQ(report.Steps[0].Definition.Key, "ICP");
}

TEST(RegistrationReport, ANonLinearRefinementIsFollowedPointByPoint)
{
  // A B-spline grid with every control point displaced by the same d moves
  // every point inside it by d (the cubic B-splines sum to one). Above the
  // SR, d = (0, 0, -1) cancels the SR's 1 mm error exactly: TRE 0.
  HandBuiltWorkflow w;
  vtkNew<vtkMRMLBSplineTransformNode> grid;
  w.Scene->AddNode(grid);
  const double origin[3] = { -90, -90, -90 }, spacing[3] = { 20, 20, 20 };
  const double direction[3][3] = { { 1, 0, 0 }, { 0, 1, 0 }, { 0, 0, 1 } };
  const int size[3] = { 10, 10, 10 };
  grid->SetGrid(origin, spacing, direction, size);
  const Eigen::Vector3d d(0, 0, -1);
  for (int i = 0; i < 10; ++i)
  {
    for (int j = 0; j < 10; ++j)
    {
      for (int k = 0; k < 10; ++k)
      {
        grid->SetDisplacementAt(i, j, k, d.x(), d.y(), d.z());
      }
    }
  }
  vtkMRMLTransformableNode::SafeDownCast(w.Node->GetNodeReference(Workflow::SecondaryRegistrationRole()))
    ->SetAndObserveTransformNodeID(grid->GetID());
  w.Node->SetNodeReferenceID(Report::RefinedSecondaryRole(), grid->GetID());
  vtkNew<Report> logic;
  const Report::Report r = logic->Compute(w.Node);
  ASSERT_EQ(r.Steps.size(), 4u);
  ASSERT_TRUE(r.Steps[3].HasTre);
  for (double t : r.Steps[3].Tre)
  {
    EXPECT_NEAR(t, 0.0, 1e-6);
  }
  for (double t : r.Steps[2].Tre)
  {
    EXPECT_NEAR(t, 1.0, 1e-9);
  }
}

TEST(RegistrationReport, PhantomTargetsMeasuredInTrackerSpaceArePairedByLabel)
{
  HandBuiltWorkflow w("complete", false);
  // Measured before the resection, listed in reverse order, T2 not measured.
  auto* measured =
    vtkMRMLMarkupsFiducialNode::SafeDownCast(w.Scene->AddNewNodeByClass("vtkMRMLMarkupsFiducialNode", "Measured"));
  for (int i : { 3, 2, 0 })
  {
    measured->AddControlPoint(Apply(w.TruePrimary, w.Targets[i]).data(), "T" + std::to_string(i + 1));
  }
  w.Node->SetNodeReferenceID(Report::MeasuredTargetsRole(), measured->GetID());
  vtkNew<Report> logic;
  Report::Report r = logic->Compute(w.Node);
  EXPECT_EQ(r.GroundTruth, "measured targets");
  EXPECT_NEAR(r.Steps[0].Tre[0], 5.0, 1e-9);
  EXPECT_TRUE(std::isnan(r.Steps[0].Tre[1]));
  EXPECT_NEAR(r.Steps[1].Tre[3], 0.0, 1e-9);
  EXPECT_TRUE(r.Steps[0].HasTre);
  EXPECT_EQ(r.Steps[0].TreSummary.Count, 3u);
  ASSERT_EQ(r.TreIncrease.size(), 4u); // SR - ICP only where both are measured
  EXPECT_TRUE(std::isnan(r.TreIncrease[1]));
  EXPECT_EQ(r.TreIncreaseSummary.Count, 3u);
  // Without "measuredTargetsSecondary" the SR is compared with the same
  // (unmoved) positions: |SR t - truthP t| is not 1 mm.
  EXPECT_GT(std::abs(r.Steps[2].Tre[0] - 1.0), 1.0);
  // After the resection the phantom's targets are measured again.
  reg::Points after;
  for (const Eigen::Vector3d& t : w.Targets)
  {
    after.push_back(Apply(w.TrueSecondary, t));
  }
  w.Node->SetNodeReferenceID(Report::MeasuredTargetsSecondaryRole(), AddPoints(w.Scene, "After", after, "T")->GetID());
  r = logic->Compute(w.Node);
  for (double t : r.Steps[2].Tre)
  {
    EXPECT_NEAR(t, 1.0, 1e-9);
  }
}

TEST(RegistrationReport, TrueTargetPositionsWinOverTheRigidTruth)
{
  // A deformed organ: the targets are 0.5 mm off where the rigid truth puts them.
  HandBuiltWorkflow w;
  reg::Points after;
  for (const Eigen::Vector3d& t : w.Targets)
  {
    after.push_back(Apply(w.TrueSecondary, t) + Eigen::Vector3d(0.5, 0, 0));
  }
  w.Node->SetNodeReferenceID(Report::MeasuredTargetsSecondaryRole(), AddPoints(w.Scene, "After", after, "T")->GetID());
  vtkNew<Report> logic;
  const Report::Report r = logic->Compute(w.Node);
  EXPECT_EQ(r.GroundTruth, "measured targets and transforms");
  for (size_t t = 0; t < 4; ++t)
  {
    EXPECT_NEAR(r.Steps[0].Tre[t], 5.0, 1e-9);               // IA: the rigid truth
    EXPECT_NEAR(r.Steps[2].Tre[t], std::sqrt(1.25), 1e-9);   // SR: |(0, 0, 1) - (0.5, 0, 0)|
  }
}

TEST(RegistrationReport, ASimulatedSessionMatchesLapnavMetricsCalledDirectly)
{
  const reg::Surface surface = regtest::UvSurface(30, 48, [](double theta, double phi) {
    return Eigen::Vector3d(30 * std::sin(theta) * std::cos(phi), 25 * std::sin(theta) * std::sin(phi), 55 * std::cos(theta));
  });
  vtkNew<vtkPoints> points;
  for (const Eigen::Vector3d& p : surface.points)
  {
    points->InsertNextPoint(p.data());
  }
  vtkNew<vtkCellArray> cells;
  for (const auto& t : surface.triangles)
  {
    vtkIdType ids[3] = { t[0], t[1], t[2] };
    cells->InsertNextCell(3, ids);
  }
  vtkNew<vtkPolyData> poly;
  poly->SetPoints(points);
  poly->SetPolys(cells);
  vtkNew<vtkMRMLScene> scene;
  auto* model = vtkMRMLModelNode::SafeDownCast(scene->AddNewNodeByClass("vtkMRMLModelNode", "phantom"));
  model->SetAndObservePolyData(poly);
  vtkNew<Workflow> workflow;
  workflow->SetMRMLScene(scene);
  vtkMRMLScriptedModuleNode* node = workflow->StartWorkflow(model);
  ASSERT_NE(node, nullptr) << workflow->GetLastError();
  const reg::Points planned = sim::CharacteristicLandmarks(surface);
  ASSERT_TRUE(workflow->PlanLandmarks(planned, {}, 0.0).Success);
  sim::SessionOptions options;
  options.Seed = 7;
  const sim::Session session = sim::SimulateSession(surface, planned, options);
  const reg::Points targets = { { 10, 0, 40 }, { -10, 0, 40 }, { 0, 10, -38 }, { 0, -10, -38 } };
  node->SetNodeReferenceID(Workflow::TargetsRole(), AddPoints(scene, "Targets", targets, "T")->GetID());
  node->SetNodeReferenceID(Workflow::TruePrimaryRole(), AddTransform(scene, "TP", session.ModelToTracker)->GetID());
  node->SetNodeReferenceID(
    Workflow::TrueSecondaryRole(), AddTransform(scene, "TS", session.ModelToTrackerSecondary)->GetID());
  node->SetParameter("simulatedPointerFle", std::to_string(options.Noise.PointerFle));
  const Workflow::SessionReport played = workflow->PlaySimulatedSession(session);
  ASSERT_TRUE(played.Success) << played.Message;

  vtkNew<Report> logic;
  const Report::Report r = logic->Compute(node);
  ASSERT_EQ(r.Steps.size(), 3u);
  const std::vector<double> expected[3] = {
    met::TargetRegistrationErrors(workflow->GetInitialAlignment(), session.ModelToTracker, targets),
    met::TargetRegistrationErrors(workflow->GetPrimaryRegistration(), session.ModelToTracker, targets),
    met::TargetRegistrationErrors(workflow->GetSecondaryRegistration(), session.ModelToTrackerSecondary, targets)
  };
  const char* results[3] = { "initialAlignmentFre", "primaryRms", "secondaryFre" };
  for (int s = 0; s < 3; ++s)
  {
    SCOPED_TRACE(r.Steps[s].Definition.Key);
    ASSERT_EQ(r.Steps[s].Tre.size(), targets.size());
    for (size_t t = 0; t < targets.size(); ++t)
    {
      EXPECT_NEAR(r.Steps[s].Tre[t], expected[s][t], 1e-9);
    }
    EXPECT_DOUBLE_EQ(r.Steps[s].Error, workflow->GetResult(results[s]));
    EXPECT_NEAR(r.Steps[s].TreSummary.Mean, met::Mean(expected[s]), 1e-9);
  }
  // The residuals' RMS is the FRE the registration logic recorded.
  EXPECT_NEAR(r.Steps[0].ResidualRms, workflow->GetResult("initialAlignmentFre"), 1e-6);
  EXPECT_NEAR(r.Steps[2].ResidualRms, workflow->GetResult("secondaryFre"), 1e-6);
  const std::vector<double> storage = met::FiducialStorageErrors(expected[1], expected[2]);
  for (size_t t = 0; t < targets.size(); ++t)
  {
    EXPECT_NEAR(r.TreIncrease[t], storage[t], 1e-9);
  }
  // Fitzpatrick on the stored fiducials with the simulated FLE of both sets.
  reg::Points stored;
  auto* storedList = vtkMRMLMarkupsFiducialNode::SafeDownCast(workflow->GetNode(Workflow::StoredFiducialsRole()));
  for (const auto& c : storedList->GetControlPoints())
  {
    stored.push_back(Eigen::Vector3d(c.Position[0], c.Position[1], c.Position[2]));
  }
  const std::vector<double> predicted = reg::ExpectedTre(stored, targets, std::sqrt(6.0) * options.Noise.PointerFle);
  for (size_t t = 0; t < targets.size(); ++t)
  {
    EXPECT_NEAR(r.Steps[2].PredictedTre[t], predicted[t], 1e-6);
  }
}

TEST(RegistrationReport, CsvRoundTripAndAtomicWrite)
{
  HandBuiltWorkflow w;
  w.Node->SetParameter("reportFle", "2");
  vtkNew<Report> logic;
  const Report::Report r = logic->Compute(w.Node);
  mrmltest::TemporaryDirectory dir;
  const std::string path = (std::filesystem::path(dir.Path()) / "report.csv").string();
  {
    std::ofstream old(path);
    old << "old contents\n";
  }
  Report::WriteCsv(r, path);
  std::ifstream in(path);
  std::stringstream text;
  text << in.rdbuf();
  const auto rows = ParseCsv(text.str());
  ASSERT_EQ(rows.size(), 1u + 4u * 3u);
  EXPECT_EQ(rows[0], (std::vector<std::string>{ "target", "step", "tre_mm", "predicted_tre_mm",
                       "tre_increase_from_primary_mm", "step_error_mm", "step_error_kind" }));
  size_t row = 1;
  for (size_t t = 0; t < 4; ++t)
  {
    for (const StepReport& s : r.Steps)
    {
      SCOPED_TRACE(row);
      EXPECT_EQ(rows[row][0], r.TargetLabels[t]);
      EXPECT_EQ(rows[row][1], s.Definition.Key);
      EXPECT_DOUBLE_EQ(std::stod(rows[row][2]), s.Tre[t]);
      if (s.PredictedTre.empty())
      {
        EXPECT_EQ(rows[row][3], "");
      }
      else
      {
        EXPECT_DOUBLE_EQ(std::stod(rows[row][3]), s.PredictedTre[t]);
      }
      EXPECT_EQ(rows[row][4].empty(), s.Definition.Key != "SR");
      EXPECT_DOUBLE_EQ(std::stod(rows[row][5]), s.Error);
      EXPECT_EQ(rows[row][6], s.Definition.ErrorName);
      ++row;
    }
  }
  // Nothing else left in the folder (no temporary file).
  int files = 0;
  for (const auto& e : std::filesystem::directory_iterator(dir.Path()))
  {
    (void)e;
    ++files;
  }
  EXPECT_EQ(files, 1);
  // A path that cannot be written is an error naming it.
  const std::string bad = path + "/inside-a-file.csv";
  try
  {
    Report::WriteCsv(r, bad);
    FAIL() << "no exception";
  }
  catch (const std::runtime_error& e)
  {
    EXPECT_NE(std::string(e.what()).find("cannot write " + bad), std::string::npos) << e.what();
  }
  std::ifstream again(path);
  std::string first;
  std::getline(again, first);
  EXPECT_EQ(first.rfind("target,step", 0), 0u);
}

TEST(RegistrationReport, BadInputIsRefusedWithAReason)
{
  vtkNew<Report> logic;
  auto expectThrow = [&](vtkMRMLScriptedModuleNode* node, const Report::Options& options, const std::string& phrase) {
    try
    {
      logic->Compute(node, options);
      ADD_FAILURE() << "no exception for " << phrase;
    }
    catch (const std::invalid_argument& e)
    {
      EXPECT_NE(std::string(e.what()).find(phrase), std::string::npos) << e.what();
    }
  };
  expectThrow(nullptr, Report::Options(), "no workflow parameter node");
  HandBuiltWorkflow w;
  Report::Options negative;
  negative.Fle = -1.0;
  expectThrow(w.Node, negative, "the FLE must be finite and >= 0 mm");
  Report::Options infinite;
  infinite.Fle = std::numeric_limits<double>::infinity();
  expectThrow(w.Node, infinite, "the FLE must be finite");
  w.Node->SetModuleName("Segmentation");
  expectThrow(w.Node, Report::Options(), "is not a registration workflow (module 'Segmentation'");
  vtkNew<vtkMRMLScriptedModuleNode> loose;
  loose->SetModuleName(Workflow::GetModuleName());
  expectThrow(loose, Report::Options(), "not in a scene");
}
