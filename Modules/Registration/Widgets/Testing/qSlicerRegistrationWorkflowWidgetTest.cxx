// The registration wizard panel driven through its slots by a simulated OR
// session (Logic/Simulation), each shown number checked against a reference
// workflow logic that plays the same session on its own scene
// (PlaySimulatedSession): FRE, RMS, TCT and the counts as displayed, the
// logic's refusals verbatim with the step unchanged, undo, resuming from a
// saved scene, and the event loop running while the ICP does.
#include "qSlicerRegistrationWorkflowWidget.h"

#include "qLapNavTaskRunner.h"
#include "qMRMLNodeComboBox.h"
#include "qMRMLWidgetsTestEnvironment.h"
#include "vtkSlicerRegistrationWorkflowLogic.h"

#include "RegistrationVtk.h"
#include "SimulatedToolSource.h"
#include "StudySimulation.h"

#include "vtkMRMLMarkupsFiducialNode.h"
#include "vtkMRMLModelNode.h"
#include "vtkMRMLScene.h"
#include "vtkMRMLScriptedModuleNode.h"

#include <QDir>
#include <QImage>
#include <QProgressBar>
#include <QPushButton>
#include <QTemporaryDir>
#include <QTest>
#include <QTimer>

#include <vtkCellArray.h>
#include <vtkNew.h>
#include <vtkPoints.h>
#include <vtkPolyData.h>

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <thread>

namespace reg = lapnav::registration;
namespace sim = lapnav::simulation;
using Logic = vtkSlicerRegistrationWorkflowLogic;
using Panel = qSlicerRegistrationWorkflowWidget;

namespace
{
// A kidney-sized closed ellipsoid (semi-axes in mm) with outward triangles:
// poles on z, `rings` latitude bands, `segments` longitudes.
vtkSmartPointer<vtkPolyData> Ellipsoid(double a = 30.0, double b = 25.0, double c = 55.0, int rings = 30,
  int segments = 48)
{
  vtkNew<vtkPoints> points;
  points->SetDataTypeToDouble();
  points->InsertNextPoint(0, 0, c);
  for (int i = 1; i < rings; ++i)
  {
    const double theta = M_PI * i / rings;
    for (int j = 0; j < segments; ++j)
    {
      const double phi = 2.0 * M_PI * j / segments;
      points->InsertNextPoint(
        a * std::sin(theta) * std::cos(phi), b * std::sin(theta) * std::sin(phi), c * std::cos(theta));
    }
  }
  const vtkIdType south = points->InsertNextPoint(0, 0, -c);
  auto at = [&](int ring, int j) -> vtkIdType { return 1 + (ring - 1) * segments + (j % segments); };
  vtkNew<vtkCellArray> cells;
  for (int j = 0; j < segments; ++j)
  {
    const vtkIdType top[3] = { 0, at(1, j), at(1, j + 1) };
    cells->InsertNextCell(3, top);
    for (int i = 1; i + 1 < rings; ++i)
    {
      const vtkIdType t1[3] = { at(i, j), at(i + 1, j), at(i, j + 1) };
      const vtkIdType t2[3] = { at(i + 1, j), at(i + 1, j + 1), at(i, j + 1) };
      cells->InsertNextCell(3, t1);
      cells->InsertNextCell(3, t2);
    }
    const vtkIdType bottom[3] = { at(rings - 1, j), south, at(rings - 1, j + 1) };
    cells->InsertNextCell(3, bottom);
  }
  auto poly = vtkSmartPointer<vtkPolyData>::New();
  poly->SetPoints(points);
  poly->SetPolys(cells);
  return poly;
}

vtkMRMLModelNode* AddModel(vtkMRMLScene* scene)
{
  auto* model = vtkMRMLModelNode::SafeDownCast(scene->AddNewNodeByClass("vtkMRMLModelNode", "Kidney"));
  model->SetAndObservePolyData(Ellipsoid());
  model->CreateDefaultDisplayNodes();
  return model;
}

// A markups list "Plan" holding the planner's landmarks of the model.
vtkMRMLMarkupsFiducialNode* AddPlan(vtkMRMLScene* scene, const reg::Points& points,
  const std::vector<std::string>& labels)
{
  auto* plan = vtkMRMLMarkupsFiducialNode::SafeDownCast(scene->AddNewNodeByClass("vtkMRMLMarkupsFiducialNode", "Plan"));
  for (size_t i = 0; i < points.size(); ++i)
  {
    plan->AddControlPoint(points[i].data(), labels.empty() ? std::string() : labels[i]);
  }
  return plan;
}

QString Fixed(double value, int decimals)
{
  return QString::number(value, 'f', decimals);
}

QString Tct(Logic* logic, Logic::Step step)
{
  // Non-breaking spaces: the panel keeps the time on one line.
  return QString::fromUtf8("TCT\u00a0%1\u00a0s").arg(Fixed(logic->GetTaskCompletionTime(step), 1));
}

void SaveScreenshot(QWidget& widget, const QString& name, const QTemporaryDir& dir)
{
  qmrmltest::ProcessEvents();
  const QImage image = widget.grab().toImage();
  EXPECT_FALSE(image.isNull());
  EXPECT_TRUE(image.save(dir.filePath(name)));
  const QByteArray target = qgetenv("LAPNAV_SCREENSHOT_DIR");
  if (!target.isEmpty())
  {
    EXPECT_TRUE(image.save(QDir(QString::fromLocal8Bit(target)).filePath(name)));
  }
}

// The simulated participant: the model, its plan and one session, and a
// reference logic playing that session on a scene of its own.
struct Study
{
  vtkNew<vtkMRMLScene> Scene;
  vtkMRMLModelNode* Model = nullptr;
  reg::Surface Surface;
  std::vector<std::string> Labels;
  reg::Points Planned;
  sim::Session Session;
  sim::SimulatedToolSource Source;

  vtkNew<vtkMRMLScene> ReferenceScene;
  vtkNew<Logic> Reference;
  Logic::SessionReport ReferenceReport;

  explicit Study(std::uint64_t seed = 7)
  {
    this->Model = AddModel(this->Scene);
    this->Surface = reg::SurfaceFromPolyData(this->Model->GetPolyData());
    this->Planned = sim::CharacteristicLandmarks(this->Surface, &this->Labels);
    sim::SessionOptions options;
    options.Seed = seed;
    this->Session = sim::SimulateSession(this->Surface, this->Planned, options);

    this->Reference->SetMRMLScene(this->ReferenceScene);
    vtkMRMLModelNode* model = AddModel(this->ReferenceScene);
    EXPECT_TRUE(this->Reference->StartWorkflow(model)) << this->Reference->GetLastError();
    EXPECT_TRUE(this->Reference->PlanLandmarks(this->Planned, this->Labels, 0.0).Success);
    this->ReferenceReport = this->Reference->PlaySimulatedSession(this->Session);
    EXPECT_TRUE(this->ReferenceReport.Success) << this->ReferenceReport.Message;
  }

  // The tracker's clock reads `t` (the pointer out of view).
  void Tick(double t)
  {
    sim::PointerSample s;
    s.Tip = Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
    s.Timestamp = t;
    this->Source.Queue({ s });
    this->Source.Advance();
  }
  void Touch(const sim::PointerSample& sample)
  {
    this->Source.Queue({ sample });
    this->Source.Advance();
  }
  // Pedal down, the stroke's samples as the tracker delivers them, pedal up.
  void Trace(Panel& panel, const std::vector<sim::PointerSample>& stroke)
  {
    this->Source.Queue(stroke);
    panel.setPedalDown(true);
    while (this->Source.Advance())
    {
      panel.samplePointer();
    }
    panel.setPedalDown(false);
  }
};

QString SurfaceCounts(int n, int minimum)
{
  return QString("%1 / %2 surface points (ICP from %2)").arg(n).arg(minimum);
}
} // namespace

TEST(RegistrationWorkflowPanel, SimulatedSessionThroughThePanelShowsTheLogicsNumbers)
{
  Study study;
  Panel panel;
  panel.resize(460, 620);
  panel.show();
  panel.setMRMLScene(study.Scene);
  panel.setToolSource(&study.Source);
  std::vector<QString> signalledLabels;
  std::vector<Eigen::Vector3d> signalledPoints;
  QObject::connect(&panel, &Panel::pointToAcquireChanged, [&](const QString& label, double r, double a, double s) {
    signalledLabels.push_back(label);
    signalledPoints.emplace_back(r, a, s);
  });
  EXPECT_EQ(panel.shownStep(), -1);
  panel.modelSelector()->setCurrentNode(study.Model);
  QTest::mouseClick(panel.startButton(), Qt::LeftButton);
  Logic* logic = panel.logic();
  ASSERT_NE(logic->GetParameterNode(), nullptr) << panel.messageText().toStdString();
  EXPECT_EQ(panel.shownStep(), Logic::Planning);
  EXPECT_TRUE(panel.stepText(Logic::Planning).contains("Planning"));

  // 1. Plan the landmarks from a list picked on the model.
  panel.landmarksSelector()->setCurrentNode(AddPlan(study.Scene, study.Planned, study.Labels));
  ASSERT_TRUE(panel.planLandmarks()) << panel.messageText().toStdString();
  EXPECT_EQ(logic->GetCurrentStep(), Logic::LandmarkAcquisition);
  EXPECT_EQ(panel.shownStep(), Logic::LandmarkAcquisition);
  EXPECT_TRUE(panel.isStepTicked(Logic::Planning));
  EXPECT_TRUE(panel.stepText(Logic::Planning).startsWith(QString::fromUtf8("\u2713")));

  // 2. Landmarks: the point due is shown and signalled (the planned point on
  // the model, which is not moved yet).
  study.Tick(study.Session.LandmarkStart);
  ASSERT_TRUE(panel.startStepTiming());
  const int landmarks = static_cast<int>(study.Planned.size());
  for (int i = 0; i < landmarks; ++i)
  {
    EXPECT_EQ(panel.pointToAcquireText(), QString("Touch landmark %1 of %2: %3")
                                            .arg(i + 1)
                                            .arg(landmarks)
                                            .arg(QString::fromStdString(logic->GetNextLandmarkLabel())));
    EXPECT_EQ(panel.countsText(), QString("%1 / %2 landmarks acquired").arg(i).arg(landmarks));
    ASSERT_FALSE(signalledLabels.empty());
    EXPECT_EQ(signalledLabels.back().toStdString(), study.Labels[i]);
    EXPECT_LT((signalledPoints.back() - study.Planned[i]).norm(), 1e-9);
    study.Touch(study.Session.Landmarks[i]);
    ASSERT_TRUE(panel.recordPoint()) << panel.messageText().toStdString();
    EXPECT_FALSE(panel.messageIsRefusal());
  }
  EXPECT_TRUE(panel.registerStep()) << panel.messageText().toStdString();
  ASSERT_EQ(logic->GetCurrentStep(), Logic::SurfaceAcquisition);
  const double iaFre = study.Reference->GetResult("initialAlignmentFre");
  ASSERT_TRUE(std::isfinite(iaFre));
  EXPECT_NEAR(logic->GetResult("initialAlignmentFre"), iaFre, 1e-9);
  EXPECT_EQ(panel.resultText(Logic::LandmarkAcquisition),
    QString("Initial alignment: FRE %1 mm, %2").arg(Fixed(iaFre, 2), Tct(study.Reference, Logic::LandmarkAcquisition)));
  EXPECT_TRUE(panel.stepText(Logic::LandmarkAcquisition).endsWith(QString("(%1)").arg(Tct(study.Reference, Logic::LandmarkAcquisition))))
    << panel.stepText(Logic::LandmarkAcquisition).toStdString();
  EXPECT_TRUE(signalledLabels.back().isEmpty()); // no point is due while tracing

  // 3. Surface: strokes with the pedal held until the workflow has enough points.
  const int minimum = logic->GetSettings().MinimumSurfacePoints;
  EXPECT_EQ(panel.countsText(), SurfaceCounts(0, minimum));
  std::vector<std::string> refusals;
  bool triedEarly = false;
  bool shotTaken = false;
  auto trace = [&](const std::vector<sim::PointerSample>& stroke) {
    const int before = logic->GetNumberOfSurfacePoints();
    study.Trace(panel, stroke);
    if (panel.messageIsRefusal())
    {
      refusals.push_back(panel.messageText().toStdString());
      EXPECT_EQ(logic->GetNumberOfSurfacePoints(), before);
    }
    EXPECT_EQ(panel.countsText(), SurfaceCounts(logic->GetNumberOfSurfacePoints(), minimum));
    const int n = logic->GetNumberOfSurfacePoints();
    if (!triedEarly && n > 0 && n < minimum)
    {
      // Too few points: the logic's refusal, in red, and the step stays.
      triedEarly = true;
      EXPECT_FALSE(panel.registerStep());
      EXPECT_TRUE(panel.messageIsRefusal());
      EXPECT_TRUE(panel.messageText().contains(QString("at least %1 surface points, got %2").arg(minimum).arg(n)))
        << panel.messageText().toStdString();
      EXPECT_EQ(logic->GetCurrentStep(), Logic::SurfaceAcquisition);
      EXPECT_EQ(panel.shownStep(), Logic::SurfaceAcquisition);
      EXPECT_EQ(panel.countsText(), SurfaceCounts(n, minimum));
    }
    if (!shotTaken && n > minimum / 2 && n < minimum)
    {
      shotTaken = true;
      QTemporaryDir shots;
      SaveScreenshot(panel, "gui-workflow.png", shots);
    }
  };
  for (size_t k = 0; k < study.Session.Strokes.size(); ++k)
  {
    trace(study.Session.Strokes[k]);
    if (k == 0)
    {
      // The tip lifted off the organ for a whole stroke: refused as the
      // logic says it, in red, and nothing is recorded.
      std::vector<sim::PointerSample> lifted = study.Session.Strokes[0];
      reg::Points tips;
      std::vector<double> times;
      for (sim::PointerSample& s : lifted)
      {
        s.Tip.z() += 150.0;
        s.Timestamp += 0.5 * (study.Session.Strokes[1].front().Timestamp - study.Session.Strokes[0].back().Timestamp);
        tips.push_back(s.Tip);
        times.push_back(s.Timestamp);
      }
      const int before = logic->GetNumberOfSurfacePoints();
      const size_t undoSteps = logic->GetNumberOfUndoSteps();
      study.Trace(panel, lifted);
      EXPECT_TRUE(panel.messageIsRefusal());
      EXPECT_EQ(logic->GetNumberOfSurfacePoints(), before);
      EXPECT_EQ(static_cast<size_t>(logic->GetNumberOfUndoSteps()), undoSteps);
      const Logic::Result again = logic->AddSurfaceStroke(tips, times);
      ASSERT_FALSE(again.Success);
      EXPECT_TRUE(QString::fromStdString(again.Message).contains("nothing was recorded"));
      EXPECT_EQ(panel.messageText().toStdString(), again.Message);
      EXPECT_EQ(panel.countsText(), SurfaceCounts(before, minimum));
    }
  }
  for (size_t k = 0; k < study.Session.SpareStrokes.size() && logic->GetNumberOfSurfacePoints() < minimum; ++k)
  {
    trace(study.Session.SpareStrokes[k]);
  }
  EXPECT_TRUE(triedEarly);
  EXPECT_EQ(logic->GetNumberOfSurfacePoints(), study.Reference->GetResult("primarySurfacePoints"));
  // The refused strokes are the reference's, message for message.
  std::vector<std::string> referenceRefusals = study.ReferenceReport.Refusals;
  EXPECT_EQ(refusals, referenceRefusals);
  ASSERT_TRUE(panel.registerStep()) << panel.messageText().toStdString();
  ASSERT_TRUE(panel.taskRunner()->waitForFinished(30000));
  ASSERT_EQ(logic->GetCurrentStep(), Logic::FiducialStorage) << panel.messageText().toStdString();
  const double rms = study.Reference->GetResult("primaryRms");
  EXPECT_NEAR(logic->GetResult("primaryRms"), rms, 1e-9);
  EXPECT_EQ(panel.resultText(Logic::SurfaceAcquisition),
    QString("Primary registration (ICP): RMS %1 mm on %2 points, %3 iterations, %4")
      .arg(Fixed(rms, 2))
      .arg(logic->GetNumberOfSurfacePoints())
      .arg(Fixed(study.Reference->GetResult("primaryIterations"), 0))
      .arg(Tct(study.Reference, Logic::SurfaceAcquisition)));

  // 4. Fiducials: record the markers, store them.
  study.Tick(study.Session.FiducialStart);
  ASSERT_TRUE(panel.startStepTiming());
  const int fiducials = static_cast<int>(study.Session.FiducialRecordings.size());
  for (int i = 0; i < fiducials; ++i)
  {
    EXPECT_EQ(panel.countsText(), QString("%1 / %2 fiducials recorded").arg(i).arg(fiducials));
    study.Touch(study.Session.FiducialRecordings[i]);
    ASSERT_TRUE(panel.recordPoint()) << panel.messageText().toStdString();
  }
  ASSERT_TRUE(panel.storeFiducials()) << panel.messageText().toStdString();
  EXPECT_EQ(panel.resultText(Logic::FiducialStorage),
    QString("Fiducials: %1 stored, farthest %2 mm from the model, %3")
      .arg(fiducials)
      .arg(Fixed(study.Reference->GetResult("storedFiducialMaximumDistance"), 2))
      .arg(Tct(study.Reference, Logic::FiducialStorage)));

  // 5. After the resection: re-acquire in order, register.
  study.Tick(study.Session.SecondaryStart);
  ASSERT_TRUE(panel.startStepTiming());
  auto* stored = vtkMRMLMarkupsFiducialNode::SafeDownCast(logic->GetNode(Logic::StoredFiducialsRole()));
  for (int i = 0; i < fiducials; ++i)
  {
    EXPECT_EQ(panel.pointToAcquireText(), QString("Touch fiducial %1 of %2: %3")
                                            .arg(i + 1)
                                            .arg(fiducials)
                                            .arg(QString::fromStdString(stored->GetNthControlPointLabel(i))));
    EXPECT_EQ(signalledLabels.back().toStdString(), stored->GetNthControlPointLabel(i));
    // Signalled on the model as drawn: the stored position through the primary registration.
    double p[3];
    stored->GetNthControlPointPosition(i, p);
    const Eigen::Vector3d onModel = (logic->GetPrimaryRegistration() * Eigen::Vector4d(p[0], p[1], p[2], 1.0)).head<3>();
    EXPECT_LT((signalledPoints.back() - onModel).norm(), 1e-6);
    study.Touch(study.Session.FiducialReacquisitions[i]);
    ASSERT_TRUE(panel.recordPoint()) << panel.messageText().toStdString();
  }
  EXPECT_EQ(panel.countsText(), QString("%1 / %1 fiducials re-acquired").arg(fiducials));
  ASSERT_TRUE(panel.registerStep()) << panel.messageText().toStdString();
  EXPECT_EQ(logic->GetCurrentStep(), Logic::Complete);
  const double secondaryFre = study.Reference->GetResult("secondaryFre");
  EXPECT_NEAR(logic->GetResult("secondaryFre"), secondaryFre, 1e-9);
  EXPECT_EQ(panel.resultText(Logic::SecondaryRegistration),
    QString("Secondary registration: FRE %1 mm on %2 fiducials, %3")
      .arg(Fixed(secondaryFre, 2))
      .arg(fiducials)
      .arg(Tct(study.Reference, Logic::SecondaryRegistration)));
  for (int step = Logic::Planning; step < Logic::Complete; ++step)
  {
    EXPECT_TRUE(panel.isStepTicked(step));
    EXPECT_NEAR(logic->GetTaskCompletionTime(static_cast<Logic::Step>(step)),
      study.Reference->GetTaskCompletionTime(static_cast<Logic::Step>(step)), 1e-9)
      << Logic::GetStepName(static_cast<Logic::Step>(step));
  }
  EXPECT_TRUE(panel.pointToAcquireText().isEmpty());
  EXPECT_TRUE(panel.refinementText().isEmpty());

  // The optional FFD refinement on a surface traced after the resection: the
  // panel shows the logic's RMSE before and after.
  reg::Points traced;
  for (size_t v = 0; v < study.Surface.points.size(); v += 7)
  {
    const Eigen::Vector3d& p = study.Surface.points[v];
    if (p.z() > 0)
    {
      traced.push_back((study.Session.ModelToTrackerSecondary * p.homogeneous()).head<3>());
    }
  }
  const Logic::Result refined = logic->RefineSecondary(traced, study.Session.SecondaryStart + 120.0);
  ASSERT_TRUE(refined.Success) << refined.Message;
  qmrmltest::ProcessEvents();
  EXPECT_TRUE(panel.refinementText().startsWith(QString("Refinement (FFD): RMSE %1 mm -> %2 mm")
                                                  .arg(Fixed(logic->GetResult("refinementRmseBefore"), 2),
                                                    Fixed(logic->GetResult("refinementRmseAfter"), 2))))
    << panel.refinementText().toStdString();
  QTemporaryDir shots;
  SaveScreenshot(panel, "gui-workflow-complete.png", shots);
}

TEST(RegistrationWorkflowPanel, CollinearPlanIsRefusedAsTheLogicSaysAndTheStepStays)
{
  vtkNew<vtkMRMLScene> scene;
  vtkMRMLModelNode* model = AddModel(scene);
  Panel panel;
  panel.setMRMLScene(scene);
  panel.modelSelector()->setCurrentNode(model);
  ASSERT_TRUE(panel.startWorkflow());
  // Four points along the long axis: the rotation about it is undetermined.
  const reg::Points line = { { 0, 0, -50 }, { 0, 0, -20 }, { 0, 0, 20 }, { 0, 0, 50 } };
  panel.landmarksSelector()->setCurrentNode(AddPlan(scene, line, {}));
  EXPECT_FALSE(panel.planLandmarks());
  EXPECT_TRUE(panel.messageIsRefusal());
  // The same request to a logic of its own gives the message shown.
  vtkNew<vtkMRMLScene> other;
  vtkNew<Logic> reference;
  reference->SetMRMLScene(other);
  ASSERT_TRUE(reference->StartWorkflow(AddModel(other)));
  const Logic::Result expected = reference->PlanLandmarks(line, {}, 0.0);
  ASSERT_FALSE(expected.Success);
  EXPECT_TRUE(QString::fromStdString(expected.Message).contains("collinear"));
  EXPECT_EQ(panel.messageText().toStdString(), expected.Message);
  EXPECT_EQ(panel.logic()->GetCurrentStep(), Logic::Planning);
  EXPECT_EQ(panel.shownStep(), Logic::Planning);
  EXPECT_FALSE(panel.isStepTicked(Logic::Planning));
  EXPECT_EQ(panel.logic()->GetNumberOfUndoSteps(), 0);
}

TEST(RegistrationWorkflowPanel, PointerOutOfViewRecordsNothing)
{
  Study study;
  Panel panel;
  panel.setMRMLScene(study.Scene);
  panel.modelSelector()->setCurrentNode(study.Model);
  ASSERT_TRUE(panel.startWorkflow());
  ASSERT_TRUE(panel.planSuggestedLandmarks()) << panel.messageText().toStdString();
  EXPECT_EQ(panel.logic()->GetCurrentStep(), Logic::LandmarkAcquisition);
  // Without a tracker, then with the tool out of view.
  EXPECT_FALSE(panel.recordPoint());
  EXPECT_TRUE(panel.messageText().contains("No tracker")) << panel.messageText().toStdString();
  panel.setToolSource(&study.Source);
  study.Tick(3.0);
  EXPECT_FALSE(panel.recordPoint());
  EXPECT_TRUE(panel.messageIsRefusal());
  EXPECT_TRUE(panel.messageText().contains("not seen by the tracker")) << panel.messageText().toStdString();
  EXPECT_EQ(panel.logic()->GetNextLandmarkIndex(), 0);
  // A tool of another name is not the pointer.
  panel.setToolName("NeedleTipToTracker");
  study.Touch(study.Session.Landmarks[0]);
  EXPECT_FALSE(panel.recordPoint());
  EXPECT_EQ(panel.logic()->GetNextLandmarkIndex(), 0);
  panel.setToolName("StylusTipToTracker");
  EXPECT_TRUE(panel.recordPoint()) << panel.messageText().toStdString();
  EXPECT_EQ(panel.logic()->GetNextLandmarkIndex(), 1);
}

TEST(RegistrationWorkflowPanel, UndoShowsWhatItUndoesAndRestoresTheStep)
{
  Study study;
  Panel panel;
  panel.setMRMLScene(study.Scene);
  panel.setToolSource(&study.Source);
  panel.modelSelector()->setCurrentNode(study.Model);
  ASSERT_TRUE(panel.startWorkflow());
  panel.landmarksSelector()->setCurrentNode(AddPlan(study.Scene, study.Planned, study.Labels));
  ASSERT_TRUE(panel.planLandmarks());
  Logic* logic = panel.logic();
  for (int i = 0; i < 4; ++i)
  {
    study.Touch(study.Session.Landmarks[i]);
    ASSERT_TRUE(panel.recordPoint()) << panel.messageText().toStdString();
  }
  ASSERT_TRUE(panel.registerStep());
  ASSERT_EQ(logic->GetCurrentStep(), Logic::SurfaceAcquisition);
  EXPECT_EQ(panel.undoButton()->text(), QString("Undo: %1").arg(QString::fromStdString(logic->GetUndoDescription())));
  EXPECT_TRUE(panel.undoButton()->text().contains("initial alignment")) << panel.undoButton()->text().toStdString();
  // Undo the registration: back at landmark acquisition, result gone.
  QTest::mouseClick(panel.undoButton(), Qt::LeftButton);
  EXPECT_EQ(logic->GetCurrentStep(), Logic::LandmarkAcquisition);
  EXPECT_EQ(panel.shownStep(), Logic::LandmarkAcquisition);
  EXPECT_TRUE(panel.resultText(Logic::LandmarkAcquisition).isEmpty());
  EXPECT_FALSE(panel.isStepTicked(Logic::LandmarkAcquisition));
  // Undo the last landmark: it is due again.
  const QString lastLabel = QString::fromStdString(study.Labels[3]);
  EXPECT_EQ(panel.undoButton()->text(), QString("Undo: acquire landmark '%1'").arg(lastLabel));
  ASSERT_TRUE(panel.undo());
  EXPECT_EQ(panel.messageText(), QString("Undone: acquire landmark '%1'.").arg(lastLabel));
  EXPECT_EQ(logic->GetNextLandmarkIndex(), 3);
  EXPECT_EQ(panel.pointToAcquireText(), QString("Touch landmark 4 of 4: %1").arg(lastLabel));
  EXPECT_EQ(panel.countsText(), QString("3 / 4 landmarks acquired"));
  // The list follows the logic when something else undoes (the panel observes).
  logic->Undo();
  qmrmltest::ProcessEvents();
  EXPECT_EQ(panel.countsText(), QString("2 / 4 landmarks acquired"));
}

TEST(RegistrationWorkflowPanel, ResumesFromASavedScene)
{
  Study study;
  {
    // Half a session through the panel, saved with the scene library.
    Panel panel;
    panel.setMRMLScene(study.Scene);
    panel.setToolSource(&study.Source);
    panel.modelSelector()->setCurrentNode(study.Model);
    EXPECT_TRUE(panel.startWorkflow());
    EXPECT_TRUE(panel.planSuggestedLandmarks());
    for (const auto& sample : study.Session.Landmarks)
    {
      study.Touch(sample);
      EXPECT_TRUE(panel.recordPoint()) << panel.messageText().toStdString();
    }
    EXPECT_TRUE(panel.registerStep());
    for (size_t k = 0; k < 2 && k < study.Session.Strokes.size(); ++k)
    {
      study.Trace(panel, study.Session.Strokes[k]);
    }
  }
  QTemporaryDir dir;
  ASSERT_TRUE(dir.isValid());
  const std::string file = dir.filePath("scene.mrml").toStdString();
  ASSERT_TRUE(study.Scene->Commit(file)) << study.Scene->GetErrorMessage();

  // A reference logic on the reloaded scene says where the workflow is.
  vtkNew<vtkMRMLScene> reloaded;
  ASSERT_TRUE(reloaded->Connect(file)) << reloaded->GetErrorMessage();
  vtkNew<Logic> reference;
  reference->SetMRMLScene(reloaded);
  ASSERT_TRUE(reference->SetParameterNode(Logic::FindParameterNode(reloaded))) << reference->GetLastError();
  ASSERT_EQ(reference->GetCurrentStep(), Logic::SurfaceAcquisition);
  const int points = reference->GetNumberOfSurfacePoints();
  ASSERT_GT(points, 0);
  const int minimum = reference->GetSettings().MinimumSurfacePoints;

  Panel panel;
  panel.setMRMLScene(reloaded);
  EXPECT_EQ(panel.shownStep(), Logic::SurfaceAcquisition);
  EXPECT_EQ(panel.countsText(), SurfaceCounts(points, minimum));
  EXPECT_TRUE(panel.messageText().startsWith("Resumed")) << panel.messageText().toStdString();
  EXPECT_EQ(panel.resultText(Logic::LandmarkAcquisition),
    QString("Initial alignment: FRE %1 mm, %2")
      .arg(Fixed(reference->GetResult("initialAlignmentFre"), 2), Tct(reference, Logic::LandmarkAcquisition)));

  // As the main window opens a file: into the scene the panel already shows.
  vtkNew<vtkMRMLScene> shown;
  Panel follower;
  follower.setMRMLScene(shown);
  EXPECT_EQ(follower.shownStep(), -1);
  ASSERT_TRUE(shown->Connect(file)) << shown->GetErrorMessage();
  qmrmltest::ProcessEvents();
  EXPECT_EQ(follower.shownStep(), Logic::SurfaceAcquisition);
  EXPECT_EQ(follower.countsText(), SurfaceCounts(points, minimum));
  // ... and a new scene replaces it: the old workflow is dropped.
  vtkNew<vtkMRMLScene> empty;
  follower.setMRMLScene(empty);
  EXPECT_EQ(follower.shownStep(), -1);
  EXPECT_EQ(follower.logic()->GetParameterNode(), nullptr);
}

TEST(RegistrationWorkflowPanel, EventLoopRunsWhileTheIcpRuns)
{
  Study study;
  Panel panel;
  panel.show();
  panel.setMRMLScene(study.Scene);
  panel.modelSelector()->setCurrentNode(study.Model);
  ASSERT_TRUE(panel.startWorkflow());
  Logic* logic = panel.logic();
  ASSERT_TRUE(logic->PlanLandmarks(study.Planned, study.Labels, 0.0).Success);
  ASSERT_TRUE(logic->PlaySimulatedSession(study.Session, Logic::LandmarkAcquisition).Success);
  for (const auto& stroke : study.Session.Strokes)
  {
    reg::Points tips;
    std::vector<double> times;
    for (const auto& s : stroke)
    {
      tips.push_back(s.Tip);
      times.push_back(s.Timestamp);
    }
    logic->AddSurfaceStroke(tips, times);
  }
  ASSERT_GE(logic->GetNumberOfSurfacePoints(), logic->GetSettings().MinimumSurfacePoints);
  qmrmltest::ProcessEvents();

  // The ICP may only go on once the GUI thread has handled ten timer ticks.
  std::atomic<int> ticks{ 0 };
  QTimer timer;
  QObject::connect(&timer, &QTimer::timeout, [&] { ++ticks; });
  timer.start(5);
  std::atomic<bool> waited{ false };
  panel.setComputeProgressHook([&](double) {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(20);
    while (ticks < 10 && std::chrono::steady_clock::now() < deadline)
    {
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
    waited = true;
  });
  std::vector<int> shownProgress;
  QObject::connect(panel.taskRunner(), &qLapNavTaskRunner::progress,
    [&](double, const QString&) { shownProgress.push_back(panel.progressBar()->value()); });
  ASSERT_TRUE(panel.registerStep()) << panel.messageText().toStdString();
  EXPECT_TRUE(panel.isBusy());
  EXPECT_TRUE(panel.progressBar()->isVisible());
  EXPECT_FALSE(panel.registerButton()->isEnabled());
  EXPECT_FALSE(panel.undoButton()->isEnabled());
  EXPECT_FALSE(panel.recordPoint()); // nothing else while it runs
  EXPECT_EQ(logic->GetCurrentStep(), Logic::SurfaceAcquisition);
  ASSERT_TRUE(panel.taskRunner()->waitForFinished(30000));
  EXPECT_TRUE(waited.load());
  EXPECT_GE(ticks.load(), 10);
  EXPECT_FALSE(shownProgress.empty());
  EXPECT_FALSE(panel.isBusy());
  EXPECT_FALSE(panel.progressBar()->isVisible());
  ASSERT_EQ(logic->GetCurrentStep(), Logic::FiducialStorage) << panel.messageText().toStdString();
  // The same ICP run directly by a reference gives the RMS shown.
  vtkNew<vtkMRMLScene> other;
  vtkNew<Logic> reference;
  reference->SetMRMLScene(other);
  ASSERT_TRUE(reference->StartWorkflow(AddModel(other)));
  ASSERT_TRUE(reference->PlanLandmarks(study.Planned, study.Labels, 0.0).Success);
  ASSERT_TRUE(reference->PlaySimulatedSession(study.Session, Logic::LandmarkAcquisition).Success);
  for (const auto& stroke : study.Session.Strokes)
  {
    reg::Points tips;
    std::vector<double> times;
    for (const auto& s : stroke)
    {
      tips.push_back(s.Tip);
      times.push_back(s.Timestamp);
    }
    reference->AddSurfaceStroke(tips, times);
  }
  ASSERT_TRUE(reference->RegisterPrimary(0.0).Success);
  EXPECT_NEAR(logic->GetResult("primaryRms"), reference->GetResult("primaryRms"), 1e-9);
  EXPECT_TRUE(panel.resultText(Logic::SurfaceAcquisition).contains(
    QString("RMS %1 mm").arg(Fixed(reference->GetResult("primaryRms"), 2))));
}

TEST(RegistrationWorkflowPanel, FootPedalKeySamplesTheTrackerOnATimer)
{
  Study study;
  Panel panel;
  panel.show();
  panel.setMRMLScene(study.Scene);
  panel.setToolSource(&study.Source);
  panel.setPedalSamplingInterval(1);
  panel.modelSelector()->setCurrentNode(study.Model);
  ASSERT_TRUE(panel.startWorkflow());
  Logic* logic = panel.logic();
  ASSERT_TRUE(logic->PlanLandmarks(study.Planned, study.Labels, 0.0).Success);
  ASSERT_TRUE(logic->PlaySimulatedSession(study.Session, Logic::LandmarkAcquisition).Success);
  qmrmltest::ProcessEvents();
  ASSERT_EQ(panel.shownStep(), Logic::SurfaceAcquisition);
  EXPECT_TRUE(panel.pedalButton()->isVisible());
  EXPECT_FALSE(panel.recordButton()->isVisible());

  const std::vector<sim::PointerSample>& stroke = study.Session.Strokes[0];
  study.Source.Queue(stroke);
  QTest::keyPress(&panel, Qt::Key_F8);
  ASSERT_TRUE(panel.isPedalDown());
  EXPECT_TRUE(panel.pedalButton()->isChecked());
  // The tracker delivers one pose at a time; the pedal's timer picks each up.
  reg::Points tips;
  for (int i = 0; study.Source.Advance(); ++i)
  {
    tips.push_back(stroke[i].Tip);
    ASSERT_TRUE(QTest::qWaitFor([&] { return panel.strokeSampleCount() == i + 1; }, 5000)) << "sample " << i;
  }
  // Waiting longer adds nothing: the pose has not changed.
  QTest::qWait(20);
  EXPECT_EQ(panel.strokeSampleCount(), static_cast<int>(stroke.size()));
  QTest::keyRelease(&panel, Qt::Key_F8);
  EXPECT_FALSE(panel.isPedalDown());
  EXPECT_FALSE(panel.messageIsRefusal()) << panel.messageText().toStdString();
  // One point per 2 mm of travel, as the simulator's spacing rule keeps them.
  const int kept = static_cast<int>(sim::SpacedSamples(tips, logic->GetSettings().SurfacePointSpacing).size());
  EXPECT_EQ(logic->GetNumberOfSurfacePoints(), kept);
  EXPECT_EQ(panel.countsText(), SurfaceCounts(kept, logic->GetSettings().MinimumSurfacePoints));
}

// The demo's saved scene (`lapnav demo --out DIR` writes DIR/scene.mrml) when
// LAPNAV_DEMO_SCENE names it: the panel resumes its workflow and shows the
// numbers a logic of its own reads from the same file.
TEST(RegistrationWorkflowPanel, ResumesTheDemoScene)
{
  const QByteArray file = qgetenv("LAPNAV_DEMO_SCENE");
  if (file.isEmpty())
  {
    GTEST_SKIP() << "set LAPNAV_DEMO_SCENE to the scene.mrml that `lapnav demo --out DIR` wrote";
  }
  vtkNew<vtkMRMLScene> scene;
  ASSERT_TRUE(scene->Connect(file.toStdString())) << scene->GetErrorMessage();
  vtkNew<vtkMRMLScene> other;
  ASSERT_TRUE(other->Connect(file.toStdString())) << other->GetErrorMessage();
  vtkNew<Logic> reference;
  reference->SetMRMLScene(other);
  ASSERT_TRUE(reference->SetParameterNode(Logic::FindParameterNode(other))) << reference->GetLastError();

  Panel panel;
  panel.resize(460, 620);
  panel.show();
  panel.setMRMLScene(scene);
  EXPECT_EQ(panel.shownStep(), reference->GetCurrentStep());
  for (int step = Logic::Planning; step < Logic::Complete; ++step)
  {
    EXPECT_EQ(panel.isStepTicked(step), reference->GetCurrentStep() > step);
  }
  if (reference->GetCurrentStep() > Logic::LandmarkAcquisition)
  {
    EXPECT_EQ(panel.resultText(Logic::LandmarkAcquisition),
      QString("Initial alignment: FRE %1 mm, %2")
        .arg(Fixed(reference->GetResult("initialAlignmentFre"), 2), Tct(reference, Logic::LandmarkAcquisition)));
  }
  if (reference->GetCurrentStep() > Logic::SurfaceAcquisition)
  {
    EXPECT_TRUE(panel.resultText(Logic::SurfaceAcquisition)
                  .startsWith(QString("Primary registration (ICP): RMS %1 mm on %2 points")
                                .arg(Fixed(reference->GetResult("primaryRms"), 2))
                                .arg(reference->GetNumberOfSurfacePoints())))
      << panel.resultText(Logic::SurfaceAcquisition).toStdString();
  }
  if (reference->GetCurrentStep() > Logic::SecondaryRegistration)
  {
    EXPECT_TRUE(panel.resultText(Logic::SecondaryRegistration)
                  .startsWith(QString("Secondary registration: FRE %1 mm").arg(Fixed(reference->GetResult("secondaryFre"), 2))))
      << panel.resultText(Logic::SecondaryRegistration).toStdString();
  }
  QTemporaryDir shots;
  SaveScreenshot(panel, "gui-workflow-demo.png", shots);
}
