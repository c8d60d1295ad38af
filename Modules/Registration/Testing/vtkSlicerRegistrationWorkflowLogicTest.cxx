// The two-step OR workflow against the simulator's ground truth: exact
// propagation of the primary registration through noiseless fiducials, the
// Fitzpatrick prediction of the secondary registration's error, resuming from
// a saved scene, exact undo, and every bad input refused with the state unchanged.
#include "vtkSlicerRegistrationWorkflowLogic.h"
#include "RegistrationTestData.h"

#include "FiducialErrors.h"
#include "RegistrationVtk.h"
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

#include <cmath>
#include <functional>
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
