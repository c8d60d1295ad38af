// The two-step OR workflow against the simulator's ground truth: exact
// propagation of the primary registration through noiseless fiducials, the
// Fitzpatrick prediction of the secondary registration's error, resuming from
// a saved scene, exact undo, and every bad input refused with the state unchanged.
#include "vtkSlicerRegistrationWorkflowLogic.h"
#include "RegistrationTestData.h"

#include "FiducialErrors.h"
#include "RegistrationVtk.h"
#include "SamplePlayer.h"
#include "StudySimulation.h"

#include "MRMLTestUtilities.h"

#include "vtkMRMLLinearTransformNode.h"
#include "vtkMRMLMarkupsFiducialNode.h"
#include "vtkMRMLModelNode.h"
#include "vtkMRMLPointCloudNode.h"
#include "vtkMRMLScene.h"
#include "vtkMRMLScriptedModuleNode.h"

#include <vtkCellArray.h>
#include <vtkMatrix4x4.h>
#include <vtkNew.h>
#include <vtkPoints.h>
#include <vtkPolyData.h>

#include <gtest/gtest.h>

#include <atomic>
#include <algorithm>
#include <cmath>
#include <functional>
#include <thread>
#include <iostream>
#include <sstream>

namespace reg = lapnav::registration;
namespace sim = lapnav::simulation;
using Workflow = vtkSlicerRegistrationWorkflowLogic;

namespace
{
// A closed UV ellipsoid with outward triangles, a kidney-sized stand-in (semi-axes in mm).
reg::Surface Ellipsoid(double a = 30.0, double b = 25.0, double c = 55.0, int rings = 30, int segments = 48)
{
  return regtest::UvSurface(rings, segments, [&](double theta, double phi) {
    return Eigen::Vector3d(a * std::sin(theta) * std::cos(phi), b * std::sin(theta) * std::sin(phi), c * std::cos(theta));
  });
}

vtkSmartPointer<vtkPolyData> ToPolyData(const reg::Surface& s)
{
  vtkNew<vtkPoints> points;
  points->SetDataTypeToDouble();
  for (const Eigen::Vector3d& p : s.points)
  {
    points->InsertNextPoint(p.data());
  }
  vtkNew<vtkCellArray> cells;
  for (const auto& t : s.triangles)
  {
    vtkIdType ids[3] = { t[0], t[1], t[2] };
    cells->InsertNextCell(3, ids);
  }
  auto poly = vtkSmartPointer<vtkPolyData>::New();
  poly->SetPoints(points);
  poly->SetPolys(cells);
  return poly;
}

// Targets inside the phantom near both poles (model coordinates).
const reg::Points Targets = { { 10, 0, 40 }, { -10, 0, 40 }, { 0, 10, 38 }, { 0, -10, 38 }, { 10, 0, -40 },
  { -10, 0, -40 }, { 0, 10, -38 }, { 0, -10, -38 } };

struct Fixture
{
  vtkNew<vtkMRMLScene> Scene;
  vtkNew<Workflow> Logic;
  reg::Surface Surface = Ellipsoid();
  reg::Points Planned = sim::CharacteristicLandmarks(Surface);
  vtkMRMLModelNode* Model = nullptr;

  explicit Fixture(bool plan = true)
  {
    this->Logic->SetMRMLScene(this->Scene);
    this->Model = vtkMRMLModelNode::SafeDownCast(this->Scene->AddNewNodeByClass("vtkMRMLModelNode", "phantom"));
    this->Model->SetAndObservePolyData(ToPolyData(this->Surface));
    EXPECT_TRUE(this->Logic->StartWorkflow(this->Model)) << this->Logic->GetLastError();
    if (!plan)
    {
      return;
    }
    Workflow::Result r = this->Logic->PlanLandmarks(this->Planned, {}, 0.0);
    EXPECT_TRUE(r.Success) << r.Message;
  }
};

sim::SessionOptions Noiseless()
{
  sim::SessionOptions o;
  o.Noise.PointerFle = 0.0;
  o.Noise.BendingBias = 0.0;
  o.Noise.SlipProbability = 0.0;
  o.SurfacePoints = 230;
  return o;
}

std::vector<double> Tre(const Eigen::Matrix4d& estimated, const Eigen::Matrix4d& truth, const reg::Points& targets)
{
  std::vector<double> errors;
  for (const Eigen::Vector3d& t : targets)
  {
    errors.push_back((reg::TransformPoint(estimated, t) - reg::TransformPoint(truth, t)).norm());
  }
  return errors;
}

// Everything the workflow keeps, as text: parameters, control points with
// status and selection, surface points, matrices and the model's parent.
std::string State(Workflow* logic, int matrixDigits = 17)
{
  std::ostringstream s;
  s.precision(17);
  vtkMRMLScriptedModuleNode* p = logic->GetParameterNode();
  for (const std::string& name : p->GetParameterNames())
  {
    s << name << "=" << p->GetParameter(name) << "\n";
  }
  for (const char* role : { Workflow::PlannedLandmarksRole(), Workflow::AcquiredLandmarksRole(),
         Workflow::AcquiredFiducialsRole(), Workflow::StoredFiducialsRole(), Workflow::ReacquiredFiducialsRole() })
  {
    auto* list = vtkMRMLMarkupsFiducialNode::SafeDownCast(logic->GetNode(role));
    s << role << ":";
    for (const auto& c : list->GetControlPoints())
    {
      s << " [" << c.Label << " " << c.Position[0] << " " << c.Position[1] << " " << c.Position[2] << " "
        << c.PositionStatus << " " << c.Selected << " " << c.Description << "]";
    }
    s << "\n";
  }
  auto* cloud = vtkMRMLPointCloudNode::SafeDownCast(logic->GetNode(Workflow::SurfacePointsRole()));
  s << "surface:";
  for (vtkIdType i = 0; i < cloud->GetNumberOfPoints(); ++i)
  {
    double q[3];
    cloud->GetPoint(i, q);
    s << " " << q[0] << "," << q[1] << "," << q[2] << "@" << cloud->GetTimestamp(i);
  }
  s << "\n";
  for (const Eigen::Matrix4d& m :
    { logic->GetInitialAlignment(), logic->GetPrimaryRegistration(), logic->GetSecondaryRegistration() })
  {
    // A scene file stores matrices through ITK's LPS files: equal to the last bits only in memory.
    s << Eigen::Matrix4d(m.array() + 0.0).format(Eigen::IOFormat(matrixDigits)) << "\n"; // -0 prints as 0
  }
  vtkMRMLTransformNode* parent = logic->GetModelNode()->GetParentTransformNode();
  s << "model parent " << (parent ? parent->GetName() : "none") << "\n";
  return s.str();
}
} // namespace

TEST(RegistrationWorkflow, WithoutPointerNoiseTheSecondaryTreEqualsThePrimaryTre)
{
  // Landmark identification error keeps the primary registration imperfect;
  // without pointer noise the fiducials carry it unchanged to the secondary.
  for (std::uint64_t seed : { 1u, 2u, 3u })
  {
    SCOPED_TRACE(seed);
    Fixture f;
    sim::SessionOptions options = Noiseless();
    options.Seed = seed;
    sim::Session session = sim::SimulateSession(f.Surface, f.Planned, options);
    Workflow::SessionReport report = f.Logic->PlaySimulatedSession(session);
    ASSERT_TRUE(report.Success) << report.Message;
    EXPECT_EQ(f.Logic->GetCurrentStep(), Workflow::Complete);
    std::vector<double> primary = Tre(f.Logic->GetPrimaryRegistration(), session.ModelToTracker, Targets);
    std::vector<double> secondary = Tre(f.Logic->GetSecondaryRegistration(), session.ModelToTrackerSecondary, Targets);
    double largest = 0.0;
    for (size_t i = 0; i < Targets.size(); ++i)
    {
      EXPECT_NEAR(secondary[i], primary[i], 1e-6) << "target " << i;
      largest = std::max(largest, primary[i]);
    }
    EXPECT_GT(largest, 1e-3); // the primary registration really is imperfect
    EXPECT_NEAR(f.Logic->GetResult("secondaryFre"), 0.0, 1e-6);
    // TCT: the simulated clock, step by step.
    EXPECT_NEAR(f.Logic->GetTaskCompletionTime(Workflow::SecondaryRegistration),
      session.FiducialReacquisitions.back().Timestamp - session.SecondaryStart, 1e-9);
    EXPECT_NEAR(f.Logic->GetTaskCompletionTime(Workflow::LandmarkAcquisition),
      session.Landmarks.back().Timestamp - session.LandmarkStart, 1e-9);
  }
}

TEST(RegistrationWorkflow, SecondaryErrorOver500RunsMatchesTheFitzpatrickPrediction)
{
  // Error of the secondary registration against the ideal one that carries
  // the primary registration over exactly (T2 T1^-1 P): only the storage and
  // re-acquisition noise cause it, FLE^2 = 2 * 3 sigma^2 (both sets noisy).
  const double sigma = 0.5;
  double squaredErrors = 0.0;
  double sumErrors = 0.0;
  double predictedSquared = 0.0;
  int count = 0;
  for (int run = 0; run < 500; ++run)
  {
    Fixture f; // a fresh scene per participant
    sim::SessionOptions options;
    options.Noise.PointerFle = sigma;
    options.Seed = 1000 + run;
    sim::Session session = sim::SimulateSession(f.Surface, f.Planned, options);
    Workflow::SessionReport report = f.Logic->PlaySimulatedSession(session);
    ASSERT_TRUE(report.Success) << "run " << run << ": " << report.Message;
    const Eigen::Matrix4d ideal =
      session.ModelToTrackerSecondary * session.ModelToTracker.inverse() * f.Logic->GetPrimaryRegistration();
    std::vector<double> errors = Tre(f.Logic->GetSecondaryRegistration(), ideal, Targets);
    auto* stored = vtkMRMLMarkupsFiducialNode::SafeDownCast(f.Logic->GetNode(Workflow::StoredFiducialsRole()));
    reg::Points fiducials;
    for (const auto& c : stored->GetControlPoints())
    {
      fiducials.push_back(Eigen::Vector3d(c.Position[0], c.Position[1], c.Position[2]));
    }
    std::vector<double> predicted = reg::ExpectedTre(fiducials, Targets, std::sqrt(6.0) * sigma);
    for (size_t i = 0; i < errors.size(); ++i)
    {
      squaredErrors += errors[i] * errors[i];
      sumErrors += errors[i];
      predictedSquared += predicted[i] * predicted[i];
      ++count;
    }
  }
  const double rms = std::sqrt(squaredErrors / count);
  const double prediction = std::sqrt(predictedSquared / count);
  std::cout << "[ Fitzpatrick ] 500 runs x 8 targets: secondary error RMS " << rms << " mm, mean " << sumErrors / count
            << " mm; predicted RMS " << prediction << " mm\n";
  EXPECT_NEAR(rms / prediction, 1.0, 0.10) << "RMS " << rms << " mm, predicted " << prediction << " mm, mean "
                                           << sumErrors / count << " mm";
  // The mean of a 3-D Gaussian error's length is between sqrt(2/pi) and
  // sqrt(8/(3 pi)) of its RMS: the mean comes within 10 % of the RMS prediction too.
  EXPECT_NEAR((sumErrors / count) / prediction, 0.92, 0.10);
}

TEST(RegistrationWorkflow, ResumesFromASavedScene)
{
  mrmltest::TemporaryDirectory dir;
  sim::SessionOptions options;
  options.Seed = 77;
  Eigen::Matrix4d uninterrupted;
  sim::Session session;
  {
    Fixture f;
    session = sim::SimulateSession(f.Surface, f.Planned, options);
    ASSERT_TRUE(f.Logic->PlaySimulatedSession(session).Success);
    uninterrupted = f.Logic->GetSecondaryRegistration();
  }
  Fixture f;
  ASSERT_TRUE(f.Logic->PlaySimulatedSession(session, Workflow::FiducialStorage).Success);
  const std::string before = State(f.Logic, 12);
  ASSERT_TRUE(f.Scene->Commit(dir.File("session.mrml"))) << f.Scene->GetErrorMessage();

  vtkNew<vtkMRMLScene> reloaded;
  ASSERT_TRUE(reloaded->Connect(dir.File("session.mrml"))) << reloaded->GetErrorMessage();
  vtkNew<Workflow> logic;
  logic->SetMRMLScene(reloaded);
  ASSERT_TRUE(logic->SetParameterNode(Workflow::FindParameterNode(reloaded))) << logic->GetLastError();
  EXPECT_EQ(logic->GetCurrentStep(), Workflow::SecondaryRegistration);
  EXPECT_EQ(State(logic, 12), before);
  EXPECT_EQ(logic->GetNextFiducialLabel(), "F1");
  ASSERT_TRUE(logic->StartStep(session.SecondaryStart).Success);
  for (const auto& sample : session.FiducialReacquisitions)
  {
    Workflow::Result r = logic->ReacquireFiducial(sample.Tip, sample.Timestamp);
    ASSERT_TRUE(r.Success) << r.Message;
  }
  ASSERT_TRUE(logic->RegisterSecondary(session.FiducialReacquisitions.back().Timestamp).Success);
  EXPECT_LT((logic->GetSecondaryRegistration() - uninterrupted).cwiseAbs().maxCoeff(), 1e-6);
  EXPECT_EQ(std::string(logic->GetModelNode()->GetParentTransformNode()->GetName()), "SecondaryRegistration");
}

TEST(RegistrationWorkflow, UndoRestoresEveryEarlierStateExactly)
{
  Fixture f;
  sim::SessionOptions options;
  options.Seed = 5;
  sim::Session session = sim::SimulateSession(f.Surface, f.Planned, options);
  // Record the state before each action of a whole session.
  std::vector<std::string> states = { State(f.Logic) };
  std::vector<std::function<Workflow::Result()>> actions;
  for (const auto& s : session.Landmarks)
  {
    actions.push_back([&f, s] { return f.Logic->AcquireLandmark(s.Tip, s.Timestamp); });
  }
  actions.push_back([&] { return f.Logic->RegisterInitialAlignment(session.Landmarks.back().Timestamp); });
  for (const auto& stroke : session.Strokes)
  {
    actions.push_back([&f, &stroke] {
      reg::Points tips;
      std::vector<double> times;
      for (const auto& s : stroke)
      {
        tips.push_back(s.Tip);
        times.push_back(s.Timestamp);
      }
      return f.Logic->AddSurfaceStroke(tips, times);
    });
  }
  actions.push_back([&] { return f.Logic->RegisterPrimary(session.Strokes.back().back().Timestamp); });
  for (const auto& s : session.FiducialRecordings)
  {
    actions.push_back([&f, s] { return f.Logic->AcquireFiducial(s.Tip, s.Timestamp); });
  }
  actions.push_back([&] { return f.Logic->StoreAcquiredFiducials(session.FiducialRecordings.back().Timestamp); });
  actions.push_back([&] { return f.Logic->StartStep(session.SecondaryStart); });
  for (size_t i = 0; i < session.FiducialReacquisitions.size(); ++i)
  {
    const auto& s = session.FiducialReacquisitions[i];
    if (i == 2)
    {
      actions.push_back([&f, s] { return f.Logic->SkipFiducial(s.Timestamp); });
    }
    else
    {
      actions.push_back([&f, s] { return f.Logic->ReacquireFiducial(s.Tip, s.Timestamp); });
    }
  }
  actions.push_back([&] { return f.Logic->RegisterSecondary(session.FiducialReacquisitions.back().Timestamp); });
  const int undoBefore = f.Logic->GetNumberOfUndoSteps();
  for (auto& action : actions)
  {
    Workflow::Result r = action();
    ASSERT_TRUE(r.Success) << r.Message;
    states.push_back(State(f.Logic));
  }
  EXPECT_EQ(f.Logic->GetCurrentStep(), Workflow::Complete);
  EXPECT_EQ(f.Logic->GetResult("secondaryFiducialsUsed"), 3.0);
  ASSERT_EQ(f.Logic->GetNumberOfUndoSteps(), undoBefore + static_cast<int>(actions.size()));
  for (size_t k = actions.size(); k-- > 0;)
  {
    ASSERT_TRUE(f.Logic->Undo());
    ASSERT_EQ(State(f.Logic), states[k]) << "after undoing action " << k;
  }
  EXPECT_EQ(f.Logic->GetCurrentStep(), Workflow::LandmarkAcquisition);
  EXPECT_EQ(f.Logic->GetNextLandmarkIndex(), 0);
}

namespace
{
// Drives a noiseless session with an identity true pose far enough for each case.
struct Staged
{
  Fixture F;
  sim::Session Session;
  explicit Staged(Workflow::Step upTo)
    : F(upTo != Workflow::Planning)
  {
    sim::SessionOptions options = Noiseless();
    options.Noise.LandmarkIdentification = 0.0;
    options.Seed = 9;
    this->Session = sim::SimulateSession(this->F.Surface, this->F.Planned, options);
    if (upTo > Workflow::LandmarkAcquisition)
    {
      Workflow::SessionReport r = this->F.Logic->PlaySimulatedSession(this->Session, static_cast<Workflow::Step>(upTo - 1));
      EXPECT_TRUE(r.Success) << r.Message;
    }
    if (upTo == Workflow::SecondaryRegistration)
    {
      EXPECT_TRUE(this->F.Logic->StartStep(this->Session.SecondaryStart).Success);
    }
    EXPECT_EQ(this->F.Logic->GetCurrentStep(), upTo);
  }
  Eigen::Vector3d ToTracker(const Eigen::Vector3d& model) const
  {
    return reg::TransformPoint(this->Session.ModelToTracker, model);
  }
};
} // namespace

TEST(RegistrationWorkflow, RefusesBadInputAtEveryStepAndChangesNothing)
{
  const reg::Surface surface = Ellipsoid();
  auto vertexAbove = [&](int i, double height) {
    // Vertex i pushed `height` outwards along the ellipsoid's normal.
    Eigen::Vector3d p = surface.points[i];
    Eigen::Vector3d n(p.x() / (30.0 * 30.0), p.y() / (25.0 * 25.0), p.z() / (55.0 * 55.0));
    return Eigen::Vector3d(p + height * n.normalized());
  };
  using Act = std::function<Workflow::Result(Staged&)>;
  auto nothing = [](Staged&) { return Workflow::Result{ true, "" }; };
  struct Case
  {
    const char* Name;
    Workflow::Step Step;
    Act Prepare; ///< accepted calls that lead up to the refused one
    Act Refused;
    const char* Phrase;
  };
  const Case cases[] = {
    { "three landmarks", Workflow::Planning, nothing,
      [](Staged& s) {
        reg::Points three(s.F.Planned.begin(), s.F.Planned.begin() + 3);
        return s.F.Logic->PlanLandmarks(three, {}, 0.0);
      },
      "at least 4 landmarks, got 3" },
    { "collinear landmarks", Workflow::Planning, nothing,
      [](Staged& s) {
        return s.F.Logic->PlanLandmarks({ { 0, 0, 55 }, { 0, 0, -55 }, { 0, 0, 20 }, { 0, 0, -20 } }, {}, 0.0);
      },
      "collinear" },
    { "landmark 20 mm off the model", Workflow::Planning, nothing,
      [&](Staged& s) {
        reg::Points p = s.F.Planned;
        p[2] = vertexAbove(500, 20.0);
        return s.F.Logic->PlanLandmarks(p, {}, 0.0);
      },
      "is 20.0 mm from the model surface" },
    { "duplicate landmark", Workflow::Planning, nothing,
      [](Staged& s) {
        reg::Points p = s.F.Planned;
        p[3] = p[1] + Eigen::Vector3d(0.1, 0, 0);
        return s.F.Logic->PlanLandmarks(p, {}, 0.0);
      },
      "duplicate" },
    { "a missing landmark", Workflow::LandmarkAcquisition,
      [](Staged& s) {
        Workflow::Result r{ true, "" };
        for (int i = 0; i < 3 && r.Success; ++i)
        {
          r = s.F.Logic->AcquireLandmark(s.Session.Landmarks[i].Tip, s.Session.Landmarks[i].Timestamp);
        }
        return r;
      },
      [](Staged& s) { return s.F.Logic->RegisterInitialAlignment(40.0); },
      "'L4' has not been acquired (3 of 4)" },
    { "landmark touched twice", Workflow::LandmarkAcquisition,
      [](Staged& s) { return s.F.Logic->AcquireLandmark(s.Session.Landmarks[0].Tip, 1.0); },
      [](Staged& s) { return s.F.Logic->AcquireLandmark(s.Session.Landmarks[0].Tip + Eigen::Vector3d(0.2, 0, 0), 2.0); },
      "duplicate" },
    { "NaN pointer position", Workflow::LandmarkAcquisition, nothing,
      [](Staged& s) { return s.F.Logic->AcquireLandmark(Eigen::Vector3d(std::nan(""), 0, 0), 1.0); },
      "NaN or infinite" },
    { "150 surface points", Workflow::SurfaceAcquisition,
      [&](Staged& s) {
        reg::Points tips;
        std::vector<double> times;
        // Rings 10 to 13 of the phantom: neighbours about 3 mm apart, all kept.
        for (int i = 1 + 9 * 48; tips.size() < 150; ++i)
        {
          tips.push_back(s.ToTracker(surface.points[i]));
          times.push_back(100.0 + i);
        }
        Workflow::Result r = s.F.Logic->AddSurfaceStroke(tips, times);
        EXPECT_EQ(s.F.Logic->GetNumberOfSurfacePoints(), 150);
        return r;
      },
      [](Staged& s) { return s.F.Logic->RegisterPrimary(300.0); }, "at least 200 surface points, got 150" },
    { "surface points 20 mm off", Workflow::SurfaceAcquisition, nothing,
      [&](Staged& s) {
        reg::Points tips;
        std::vector<double> times;
        // Along the equator (3.6 mm apart); the last ten 20 mm above the surface.
        for (int i = 1; i <= 40; ++i)
        {
          tips.push_back(s.ToTracker(vertexAbove(14 * 48 + i, i > 30 ? 20.0 : 0.0)));
          times.push_back(100.0 + i);
        }
        return s.F.Logic->AddSurfaceStroke(tips, times);
      },
      "10 of the stroke's 40 points are more than 10.0 mm from the model under the initial alignment (farthest 20.0 mm)" },
    { "three of four fiducials", Workflow::FiducialStorage,
      [](Staged& s) {
        Workflow::Result r{ true, "" };
        for (int i = 0; i < 3 && r.Success; ++i)
        {
          r = s.F.Logic->AcquireFiducial(s.Session.FiducialRecordings[i].Tip, 1000.0 + i);
        }
        return r;
      },
      [](Staged& s) { return s.F.Logic->StoreAcquiredFiducials(1010.0); }, "needs 4 fiducials, got 3" },
    { "three collinear fiducials", Workflow::FiducialStorage,
      [&](Staged& s) {
        Workflow::Settings settings = s.F.Logic->GetSettings();
        settings.FiducialCount = 3;
        Workflow::Result r = s.F.Logic->SetSettings(settings);
        // On the long axis near the upper pole: within 5 mm of the surface, and on one line.
        for (double z : { 50.0, 52.0, 54.0 })
        {
          if (r.Success)
          {
            r = s.F.Logic->AcquireFiducial(s.ToTracker({ 0.0, 0.0, z }), 1000.0 + z);
          }
        }
        return r;
      },
      [](Staged& s) { return s.F.Logic->StoreAcquiredFiducials(1100.0); }, "collinear" },
    { "fiducial 20 mm off", Workflow::FiducialStorage, nothing,
      [&](Staged& s) { return s.F.Logic->AcquireFiducial(s.ToTracker(vertexAbove(700, 20.0)), 1000.0); },
      "is 20.0 mm from the model under the primary registration" },
    { "fiducial not re-acquired", Workflow::SecondaryRegistration,
      [](Staged& s) {
        Workflow::Result r{ true, "" };
        for (int i = 0; i < 3 && r.Success; ++i)
        {
          r = s.F.Logic->ReacquireFiducial(s.Session.FiducialReacquisitions[i].Tip, 3000.0 + i);
        }
        return r;
      },
      [](Staged& s) { return s.F.Logic->RegisterSecondary(3010.0); },
      "'F4' has neither been re-acquired nor marked missing (3 of 4)" },
    { "two fiducials lost", Workflow::SecondaryRegistration,
      [](Staged& s) {
        Workflow::Result r = s.F.Logic->ReacquireFiducial(s.Session.FiducialReacquisitions[0].Tip, 3000.0);
        for (auto step : { 1, 2 })
        {
          if (r.Success)
          {
            r = s.F.Logic->SkipFiducial(3000.0 + step);
          }
        }
        return r.Success ? s.F.Logic->ReacquireFiducial(s.Session.FiducialReacquisitions[3].Tip, 3003.0) : r;
      },
      [](Staged& s) { return s.F.Logic->RegisterSecondary(3010.0); }, "at least 3 re-acquired fiducials, got 2" },
    { "wrong step", Workflow::SurfaceAcquisition, nothing,
      [](Staged& s) { return s.F.Logic->ReacquireFiducial(Eigen::Vector3d(0, 0, 0), 1.0); },
      "belongs to the step 'secondaryRegistration' but the workflow is at 'surfaceAcquisition'" },
  };
  for (const Case& c : cases)
  {
    SCOPED_TRACE(c.Name);
    Staged staged(c.Step);
    Workflow::Result prepared = c.Prepare(staged);
    ASSERT_TRUE(prepared.Success) << prepared.Message;
    Workflow* logic = staged.F.Logic;
    const std::string before = State(logic);
    const int undoBefore = logic->GetNumberOfUndoSteps();
    Workflow::Result r = c.Refused(staged);
    EXPECT_FALSE(r.Success);
    EXPECT_NE(r.Message.find(c.Phrase), std::string::npos) << r.Message;
    EXPECT_EQ(logic->GetLastError(), r.Message);
    EXPECT_EQ(logic->GetCurrentStep(), c.Step);
    EXPECT_EQ(State(logic), before);
    EXPECT_EQ(logic->GetNumberOfUndoSteps(), undoBefore);
  }
}

TEST(RegistrationWorkflow, HiddenSurfaceRemovalKeepsTheNoiselessPrimaryRegistrationExact)
{
  // The camera looks down the tracker's z axis at the exposed side: matching
  // only the faces turned towards it must still find the true pose.
  Fixture f;
  Workflow::Settings settings = f.Logic->GetSettings();
  settings.HiddenSurfaceRemoval = true;
  settings.Viewpoint = Eigen::Vector3d(0.0, 0.0, 1000.0);
  ASSERT_TRUE(f.Logic->SetSettings(settings).Success);
  EXPECT_STREQ(f.Logic->GetParameterNode()->GetParameter("hiddenSurfaceRemoval"), "1");
  sim::SessionOptions options = Noiseless();
  options.Noise.LandmarkIdentification = 1.0;
  options.Seed = 21;
  sim::Session session = sim::SimulateSession(f.Surface, f.Planned, options);
  Workflow::SessionReport report = f.Logic->PlaySimulatedSession(session, Workflow::SurfaceAcquisition);
  ASSERT_TRUE(report.Success) << report.Message;
  for (double e : Tre(f.Logic->GetPrimaryRegistration(), session.ModelToTracker, Targets))
  {
    EXPECT_LT(e, 0.2);
  }
  EXPECT_LT(f.Logic->GetResult("primaryRms"), 0.05);
}

namespace
{
// A workflow at surface acquisition with every stroke of a default session
// recorded (the spare strokes left for the tests to add).
struct AtSurface
{
  Fixture F;
  sim::Session Session;
  explicit AtSurface(std::uint64_t seed)
  {
    sim::SessionOptions options;
    options.Seed = seed;
    this->Session = sim::SimulateSession(this->F.Surface, this->F.Planned, options);
    Workflow::SessionReport r = this->F.Logic->PlaySimulatedSession(this->Session, Workflow::LandmarkAcquisition);
    EXPECT_TRUE(r.Success) << r.Message;
    for (const auto& stroke : this->Session.Strokes)
    {
      this->AddStroke(stroke);
    }
    EXPECT_GE(this->F.Logic->GetNumberOfSurfacePoints(), 200);
  }
  Workflow::Result AddStroke(const std::vector<sim::PointerSample>& stroke)
  {
    reg::Points tips;
    std::vector<double> times;
    for (const auto& s : stroke)
    {
      tips.push_back(s.Tip);
      times.push_back(s.Timestamp);
    }
    return this->F.Logic->AddSurfaceStroke(tips, times);
  }
  double LastTime() const { return this->Session.Strokes.back().back().Timestamp; }
};
} // namespace

TEST(RegistrationWorkflow, SplitPrimaryRegistrationEqualsRegisterPrimary)
{
  for (std::uint64_t seed : { 3u, 8u })
  {
    SCOPED_TRACE(seed);
    AtSurface whole(seed);
    AtSurface split(seed);
    ASSERT_EQ(State(whole.F.Logic), State(split.F.Logic));
    Workflow::Result r = whole.F.Logic->RegisterPrimary(whole.LastTime());
    ASSERT_TRUE(r.Success) << r.Message;

    Workflow::Result refusal;
    std::shared_ptr<Workflow::PrimaryJob> job = split.F.Logic->PreparePrimary(split.LastTime(), refusal);
    ASSERT_TRUE(job) << refusal.Message;
    // Preparing changes nothing: still at surface acquisition, no undo step.
    EXPECT_EQ(split.F.Logic->GetCurrentStep(), Workflow::SurfaceAcquisition);
    std::vector<double> fractions;
    Workflow::ComputePrimaryJob(*job, [&](double f) { fractions.push_back(f); });
    // 0 first, one step per ICP iteration (bounded by the iteration limit), 1 last.
    ASSERT_EQ(fractions.size(), static_cast<size_t>(job->Icp.iterations) + 2);
    EXPECT_EQ(fractions.front(), 0.0);
    EXPECT_EQ(fractions.back(), 1.0);
    EXPECT_TRUE(std::is_sorted(fractions.begin(), fractions.end()));
    EXPECT_LT(fractions[fractions.size() - 2], 1.0);
    EXPECT_TRUE(job->Error.empty()) << job->Error;
    Workflow::Result applied = split.F.Logic->ApplyPrimary(*job);
    ASSERT_TRUE(applied.Success) << applied.Message;
    EXPECT_EQ(applied.Message, r.Message);

    EXPECT_LT((split.F.Logic->GetPrimaryRegistration() - whole.F.Logic->GetPrimaryRegistration()).cwiseAbs().maxCoeff(),
      1e-12);
    EXPECT_EQ(State(split.F.Logic), State(whole.F.Logic));
    EXPECT_EQ(split.F.Logic->GetCurrentStep(), Workflow::FiducialStorage);
    EXPECT_EQ(split.F.Logic->GetUndoDescription(), "register the primary registration (ICP)");
    // The applied job is spent: the step has moved on.
    Workflow::Result again = split.F.Logic->ApplyPrimary(*job);
    EXPECT_FALSE(again.Success);
    EXPECT_NE(again.Message.find("belongs to the step 'surfaceAcquisition'"), std::string::npos) << again.Message;
    // Undo takes the split result back as it does RegisterPrimary's.
    ASSERT_TRUE(split.F.Logic->Undo());
    ASSERT_TRUE(whole.F.Logic->Undo());
    EXPECT_EQ(State(split.F.Logic), State(whole.F.Logic));
    EXPECT_EQ(split.F.Logic->GetCurrentStep(), Workflow::SurfaceAcquisition);
  }
}

TEST(RegistrationWorkflow, ApplyPrimaryRefusesWhenTheWorkflowChangedSincePrepare)
{
  struct Case
  {
    const char* Name;
    std::function<void(AtSurface&)> Change;
    const char* Phrase;
  };
  const Case cases[] = {
    { "undo of the last stroke", [](AtSurface& a) { ASSERT_TRUE(a.F.Logic->Undo()); }, "changed since" },
    { "a new surface stroke",
      [](AtSurface& a) {
        Workflow::Result r = a.AddStroke(a.Session.SpareStrokes.at(0));
        ASSERT_TRUE(r.Success) << r.Message;
      },
      "changed since" },
    { "new settings",
      [](AtSurface& a) {
        Workflow::Settings s = a.F.Logic->GetSettings();
        s.MaximumIcpIterations = 7;
        ASSERT_TRUE(a.F.Logic->SetSettings(s).Success);
      },
      "changed since" },
    { "a surface point moved in the scene",
      [](AtSurface& a) {
        auto* cloud = vtkMRMLPointCloudNode::SafeDownCast(a.F.Logic->GetNode(Workflow::SurfacePointsRole()));
        cloud->GetPoints()->SetPoint(0, 1.0, 2.0, 3.0);
        cloud->GetPoints()->Modified();
      },
      "changed since" },
  };
  for (const Case& c : cases)
  {
    SCOPED_TRACE(c.Name);
    AtSurface a(4);
    Workflow::Result refusal;
    std::shared_ptr<Workflow::PrimaryJob> job = a.F.Logic->PreparePrimary(a.LastTime(), refusal);
    ASSERT_TRUE(job) << refusal.Message;
    Workflow::ComputePrimaryJob(*job, nullptr);
    ASSERT_TRUE(job->Error.empty()) << job->Error;
    c.Change(a);
    const std::string before = State(a.F.Logic);
    const int undoBefore = a.F.Logic->GetNumberOfUndoSteps();
    Workflow::Result r = a.F.Logic->ApplyPrimary(*job);
    EXPECT_FALSE(r.Success);
    EXPECT_NE(r.Message.find(c.Phrase), std::string::npos) << r.Message;
    EXPECT_EQ(a.F.Logic->GetLastError(), r.Message);
    EXPECT_EQ(State(a.F.Logic), before);
    EXPECT_EQ(a.F.Logic->GetNumberOfUndoSteps(), undoBefore);
    EXPECT_EQ(a.F.Logic->GetCurrentStep(), Workflow::SurfaceAcquisition);
  }
}

TEST(RegistrationWorkflow, PreparePrimaryRefusesBadInputAndApplyRefusesAnUncomputedOrForeignJob)
{
  AtSurface a(6);
  const std::string before = State(a.F.Logic);
  Workflow::Result refusal;
  EXPECT_FALSE(a.F.Logic->PreparePrimary(std::nan(""), refusal));
  EXPECT_NE(refusal.Message.find("timestamp must be finite"), std::string::npos) << refusal.Message;
  // Too few points: undo strokes until fewer than 200 remain.
  AtSurface few(6);
  while (few.F.Logic->GetNumberOfSurfacePoints() >= 200)
  {
    ASSERT_TRUE(few.F.Logic->Undo());
  }
  EXPECT_FALSE(few.F.Logic->PreparePrimary(few.LastTime(), refusal));
  EXPECT_NE(refusal.Message.find("ICP needs at least 200 surface points"), std::string::npos) << refusal.Message;

  std::shared_ptr<Workflow::PrimaryJob> job = a.F.Logic->PreparePrimary(a.LastTime(), refusal);
  ASSERT_TRUE(job) << refusal.Message;
  Workflow::Result r = a.F.Logic->ApplyPrimary(*job);
  EXPECT_FALSE(r.Success);
  EXPECT_NE(r.Message.find("has not been computed"), std::string::npos) << r.Message;
  Workflow::ComputePrimaryJob(*job, nullptr);
  // Another workflow (same scene contents, another logic) does not take it.
  AtSurface other(6);
  r = other.F.Logic->ApplyPrimary(*job);
  EXPECT_FALSE(r.Success);
  EXPECT_NE(r.Message.find("another workflow"), std::string::npos) << r.Message;
  EXPECT_EQ(other.F.Logic->GetCurrentStep(), Workflow::SurfaceAcquisition);
  EXPECT_EQ(State(a.F.Logic), before);
  // A job whose ICP failed is refused with the ICP's reason.
  Workflow::PrimaryJob broken = *job;
  broken.Computed = false;
  broken.SurfacePoints[0] = Eigen::Vector3d(std::nan(""), 0.0, 0.0);
  Workflow::ComputePrimaryJob(broken, nullptr);
  r = a.F.Logic->ApplyPrimary(broken);
  EXPECT_FALSE(r.Success);
  EXPECT_NE(r.Message.find("ICP refused its input"), std::string::npos) << r.Message;
  EXPECT_EQ(State(a.F.Logic), before);
  EXPECT_TRUE(a.F.Logic->ApplyPrimary(*job).Success);
}

TEST(RegistrationWorkflow, ComputePrimaryJobRunsOnAThreadWhileTheSceneIsRead)
{
  AtSurface whole(11);
  AtSurface split(11);
  ASSERT_TRUE(whole.F.Logic->RegisterPrimary(whole.LastTime()).Success);
  Workflow::Result refusal;
  std::shared_ptr<Workflow::PrimaryJob> job = split.F.Logic->PreparePrimary(split.LastTime(), refusal);
  ASSERT_TRUE(job) << refusal.Message;
  const std::string before = State(split.F.Logic);
  std::atomic<bool> done{ false };
  std::thread worker([job, &done] {
    Workflow::ComputePrimaryJob(*job, nullptr);
    done = true;
  });
  // The GUI thread keeps reading the scene and the workflow meanwhile.
  int reads = 0;
  bool unchanged = true;
  do
  {
    unchanged = unchanged && State(split.F.Logic) == before;
    unchanged = unchanged && split.F.Logic->GetCurrentStep() == Workflow::SurfaceAcquisition;
    ++reads;
  } while (!done);
  worker.join();
  EXPECT_TRUE(unchanged);
  EXPECT_GE(reads, 1);
  ASSERT_TRUE(job->Computed);
  Workflow::Result r = split.F.Logic->ApplyPrimary(*job);
  ASSERT_TRUE(r.Success) << r.Message;
  EXPECT_LT((split.F.Logic->GetPrimaryRegistration() - whole.F.Logic->GetPrimaryRegistration()).cwiseAbs().maxCoeff(),
    1e-12);
}

TEST(RegistrationWorkflow, OpenIGTLinkSessionGivesTheSameTresAsTheInProcessSession)
{
  // The OR path (server -> loopback socket -> client -> workflow) against the
  // in-process source: TRANSFORM messages carry float32, so tips move by up to
  // |tip| * 2^-24 (~2e-5 mm here); the registrations, and the TREs, follow
  // within 1e-4 mm.
  for (std::uint64_t seed : { 2u, 7u })
  {
    SCOPED_TRACE(seed);
    Fixture plain;
    Fixture wire;
    sim::SessionOptions options;
    options.Seed = seed;
    const sim::Session session = sim::SimulateSession(plain.Surface, plain.Planned, options);
    Workflow::SessionReport a = plain.Logic->PlaySimulatedSession(session);
    ASSERT_TRUE(a.Success) << a.Message;
    sim::OpenIGTLinkSamplePlayer player;
    Workflow::SessionReport b = wire.Logic->PlaySession(session, player);
    ASSERT_TRUE(b.Success) << b.Message;
    EXPECT_EQ(b.RefusedStrokes, a.RefusedStrokes);
    EXPECT_EQ(wire.Logic->GetNumberOfSurfacePoints(), plain.Logic->GetNumberOfSurfacePoints());
    EXPECT_EQ(player.MessagesReceived(), player.MessagesSent());
    EXPECT_GT(player.MessagesSent(), static_cast<std::uint64_t>(plain.Logic->GetNumberOfSurfacePoints()));
    const std::pair<Eigen::Matrix4d, Eigen::Matrix4d> registrations[] = {
      { plain.Logic->GetInitialAlignment(), wire.Logic->GetInitialAlignment() },
      { plain.Logic->GetPrimaryRegistration(), wire.Logic->GetPrimaryRegistration() },
      { plain.Logic->GetSecondaryRegistration(), wire.Logic->GetSecondaryRegistration() } };
    const Eigen::Matrix4d truths[] = { session.ModelToTracker, session.ModelToTracker, session.ModelToTrackerSecondary };
    for (int k = 0; k < 3; ++k)
    {
      std::vector<double> ta = Tre(registrations[k].first, truths[k], Targets);
      std::vector<double> tb = Tre(registrations[k].second, truths[k], Targets);
      for (size_t i = 0; i < Targets.size(); ++i)
      {
        EXPECT_NEAR(tb[i], ta[i], 1e-4) << "registration " << k << " target " << i;
      }
    }
    EXPECT_NEAR(wire.Logic->GetTaskCompletionTime(Workflow::SurfaceAcquisition),
      plain.Logic->GetTaskCompletionTime(Workflow::SurfaceAcquisition), 1e-6);
  }
}

TEST(RegistrationWorkflow, AStoppedTrackerConnectionEndsTheSessionWithAClearMessage)
{
  Fixture f;
  sim::SessionOptions options;
  options.Seed = 3;
  const sim::Session session = sim::SimulateSession(f.Surface, f.Planned, options);
  sim::OpenIGTLinkSamplePlayer player;
  player.Stop();
  Workflow::SessionReport r = f.Logic->PlaySession(session, player);
  EXPECT_FALSE(r.Success);
  EXPECT_NE(r.Message.find("the tracker connection failed"), std::string::npos) << r.Message;
  EXPECT_NE(r.Message.find("closed"), std::string::npos) << r.Message;
  EXPECT_EQ(f.Logic->GetCurrentStep(), Workflow::LandmarkAcquisition);
  EXPECT_EQ(f.Logic->GetNextLandmarkIndex(), 0);
}

namespace
{
// A complete session with an optional post-resection push and trace.
struct Refinable
{
  Fixture F;
  sim::Session Session;
  Refinable(double amplitude, std::uint64_t seed, int tracePoints = 400)
  {
    sim::SessionOptions options;
    options.Seed = seed;
    options.Deformation.Amplitude = amplitude;
    options.Deformation.TracePoints = tracePoints;
    this->Session = sim::SimulateSession(this->F.Surface, this->F.Planned, options);
    Workflow::SessionReport r = this->F.Logic->PlaySimulatedSession(this->Session);
    EXPECT_TRUE(r.Success) << r.Message;
  }
  reg::Points Trace() const
  {
    reg::Points points;
    for (const auto& s : this->Session.PostResectionTrace)
    {
      points.push_back(s.Tip);
    }
    return points;
  }
  double MeanTre(const reg::Points& placed) const
  {
    const reg::Points truth = sim::TrueSecondaryPositions(this->Session, Targets);
    double sum = 0.0;
    for (size_t i = 0; i < Targets.size(); ++i)
    {
      sum += (placed[i] - truth[i]).norm();
    }
    return sum / static_cast<double>(Targets.size());
  }
};
} // namespace

TEST(RegistrationWorkflow, FfdRefinementOfTheSecondaryRegistrationFollowsADeformation)
{
  // An 8 mm tool-like push at the incision (sigma 25 mm) moves the markers
  // with the organ, so the rigid secondary registration is off; the FFD of
  // the model onto a 400-point trace of the deformed surface must bring the
  // true targets (deformed with the organ) closer: the mean TRE over three
  // sessions at least 8 % lower. Without a push it must not raise the TRE of
  // any session by more than 0.25 mm (the documented bound).
  double rigidSum = 0.0;
  double refinedSum = 0.0;
  for (std::uint64_t seed : { 1u, 2u, 3u })
  {
    SCOPED_TRACE(seed);
    for (double amplitude : { 8.0, 0.0 })
    {
      Refinable r(amplitude, seed);
      const double before = r.MeanTre(reg::TransformPoints(r.F.Logic->GetSecondaryRegistration(), Targets));
      ASSERT_TRUE(r.F.Logic->StartStep(r.Session.RefinementStart).Success);
      const double end = r.Session.PostResectionTrace.back().Timestamp;
      Workflow::Result refined = r.F.Logic->RefineSecondary(r.Trace(), end);
      ASSERT_TRUE(refined.Success) << refined.Message;
      const double after = r.MeanTre(r.F.Logic->GetModelPointsInTracker(Targets));
      if (amplitude > 0.0)
      {
        rigidSum += before;
        refinedSum += after;
      }
      else
      {
        EXPECT_LE(after, before + 0.25);
      }
      EXPECT_LT(r.F.Logic->GetResult("refinementRmseAfter"), r.F.Logic->GetResult("refinementRmseBefore"));
      EXPECT_GT(r.F.Logic->GetResult("refinementMinimumJacobian"), 0.0); // no fold
      EXPECT_EQ(r.F.Logic->GetResult("refinementSurfacePoints"), 400.0);
      EXPECT_NEAR(r.F.Logic->GetResult("tct.secondaryRefinement"), end - r.Session.RefinementStart, 1e-9);
      // The model and the targets' transform hang under the refinement.
      vtkMRMLNode* bspline = r.F.Logic->GetNode(Workflow::SecondaryRefinementRole());
      ASSERT_NE(bspline, nullptr);
      vtkMRMLTransformNode* parent =
        vtkMRMLTransformNode::SafeDownCast(r.F.Logic->GetNode(Workflow::SecondaryRegistrationRole()))
          ->GetParentTransformNode();
      EXPECT_EQ(parent, bspline);
      EXPECT_EQ(r.F.Logic->GetUndoDescription(), "refine the secondary registration (FFD)");
    }
  }
  EXPECT_LT(refinedSum, 0.92 * rigidSum) << "rigid " << rigidSum / 3 << " mm, refined " << refinedSum / 3 << " mm";
}

TEST(RegistrationWorkflow, FfdRefinementRefusesBadInputAndUndoesExactly)
{
  Refinable r(8.0, 4);
  const reg::Points trace = r.Trace();
  const double t = r.Session.PostResectionTrace.back().Timestamp;
  const std::string before = State(r.F.Logic);
  const int nodes = r.F.Scene->GetNumberOfNodes();
  const int undo = r.F.Logic->GetNumberOfUndoSteps();
  reg::Points withNan = trace;
  withNan[17].y() = std::nan("");
  reg::Points far = trace;
  // 20 mm above the organ, along the tracker's up (the camera's side).
  far[5] += Eigen::Vector3d(0.0, 0.0, 20.0) + (far[5] - reg::TransformPoint(r.Session.ModelToTrackerSecondary,
                                                      Eigen::Vector3d::Zero())).normalized() * 20.0;
  const struct
  {
    reg::Points Points;
    double Time;
    const char* Phrase;
  } cases[] = {
    { reg::Points(trace.begin(), trace.begin() + 60), t, "needs at least 100 surface points, got 60" },
    { withNan, t, "surface point 17 is NaN or infinite" },
    { far, t, "from the model under the secondary registration" },
    { trace, std::nan(""), "timestamp must be finite" },
  };
  for (const auto& c : cases)
  {
    SCOPED_TRACE(c.Phrase);
    Workflow::Result res = r.F.Logic->RefineSecondary(c.Points, c.Time);
    EXPECT_FALSE(res.Success);
    EXPECT_NE(res.Message.find(c.Phrase), std::string::npos) << res.Message;
    EXPECT_EQ(State(r.F.Logic), before);
    EXPECT_EQ(r.F.Scene->GetNumberOfNodes(), nodes);
    EXPECT_EQ(r.F.Logic->GetNumberOfUndoSteps(), undo);
  }
  // Before the secondary registration: refused too.
  {
    AtSurface early(4);
    Workflow::Result res = early.F.Logic->RefineSecondary(trace, t);
    EXPECT_FALSE(res.Success);
    EXPECT_NE(res.Message.find("belongs to the step 'complete'"), std::string::npos) << res.Message;
  }
  ASSERT_TRUE(r.F.Logic->RefineSecondary(trace, t).Success);
  EXPECT_GT(r.F.Scene->GetNumberOfNodes(), nodes);
  Workflow::Result twice = r.F.Logic->RefineSecondary(trace, t);
  EXPECT_FALSE(twice.Success);
  EXPECT_NE(twice.Message.find("refined already"), std::string::npos) << twice.Message;
  // Undo: the B-spline and the trace leave the scene, the hierarchy is as before.
  ASSERT_TRUE(r.F.Logic->Undo());
  EXPECT_EQ(State(r.F.Logic), before);
  EXPECT_EQ(r.F.Scene->GetNumberOfNodes(), nodes);
  EXPECT_EQ(r.F.Logic->GetNode(Workflow::SecondaryRefinementRole()), nullptr);
  EXPECT_EQ(vtkMRMLTransformNode::SafeDownCast(r.F.Logic->GetNode(Workflow::SecondaryRegistrationRole()))
              ->GetParentTransformNode(),
    nullptr);
  EXPECT_LT((r.F.Logic->GetModelPointsInTracker(Targets)[0] -
              reg::TransformPoint(r.F.Logic->GetSecondaryRegistration(), Targets[0]))
              .norm(),
    1e-9);
}

TEST(RegistrationWorkflow, RecomputeRefitsTheFfdRefinementFromItsStoredTrace)
{
  Refinable r(8.0, 5);
  ASSERT_TRUE(r.F.Logic->RefineSecondary(r.Trace(), r.Session.PostResectionTrace.back().Timestamp).Success);
  const reg::Points placed = r.F.Logic->GetModelPointsInTracker(Targets);
  const double rmse = r.F.Logic->GetResult("refinementRmseAfter");
  // A rerun refits the refinement from the stored trace: the same result.
  Workflow::Result re = r.F.Logic->Recompute(Workflow::SecondaryRegistration);
  ASSERT_TRUE(re.Success) << re.Message;
  // Reruns of the FFD agree to about 1e-4 mm (measured; not to the last bit):
  // the bound is a regression tolerance, far below the TRE it changes.
  EXPECT_NEAR(r.F.Logic->GetResult("refinementRmseAfter"), rmse, 1e-6);
  const reg::Points again = r.F.Logic->GetModelPointsInTracker(Targets);
  for (size_t i = 0; i < Targets.size(); ++i)
  {
    EXPECT_LT((again[i] - placed[i]).norm(), 1e-3) << i;
  }
  EXPECT_EQ(vtkMRMLTransformNode::SafeDownCast(r.F.Logic->GetNode(Workflow::SecondaryRegistrationRole()))
              ->GetParentTransformNode(),
    r.F.Logic->GetNode(Workflow::SecondaryRefinementRole()));
}
