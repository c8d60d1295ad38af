#include "qSlicerRegistrationReportWidget.h"

#include "qMRMLWidgetsTestEnvironment.h"
#include "vtkSlicerRegistrationReportLogic.h"
#include "vtkSlicerRegistrationWorkflowLogic.h"

#include "FiducialErrors.h"
#include "RegistrationErrors.h"
#include "RegistrationTypes.h"
#include "StudySimulation.h"

#include "vtkMRMLLinearTransformNode.h"
#include "vtkMRMLMarkupsFiducialNode.h"
#include "vtkMRMLModelNode.h"
#include "vtkMRMLScene.h"
#include "vtkMRMLScriptedModuleNode.h"

#include <QCoreApplication>
#include <QDir>
#include <QFileInfo>
#include <QJsonArray>
#include <QJsonDocument>
#include <QJsonObject>
#include <QProcess>
#include <QProcessEnvironment>
#include <QFile>
#include <QImage>
#include <QPushButton>
#include <QSignalSpy>
#include <QTableWidget>
#include <QTemporaryDir>
#include <QTest>
#include <QTextStream>

#include <vtkCellArray.h>
#include <vtkMatrix4x4.h>
#include <vtkNew.h>
#include <vtkPoints.h>
#include <vtkPolyData.h>

#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <map>

namespace reg = lapnav::registration;
namespace sim = lapnav::simulation;
namespace met = lapnav::metrics;
using ReportLogic = vtkSlicerRegistrationReportLogic;
using Workflow = vtkSlicerRegistrationWorkflowLogic;

namespace
{
Eigen::Matrix4d MatrixOf(vtkMRMLNode* node)
{
  vtkNew<vtkMatrix4x4> m;
  vtkMRMLLinearTransformNode::SafeDownCast(node)->GetMatrixTransformToParent(m);
  Eigen::Matrix4d e;
  for (int r = 0; r < 4; ++r)
  {
    for (int c = 0; c < 4; ++c)
    {
      e(r, c) = m->GetElement(r, c);
    }
  }
  return e;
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

reg::Points PointsOf(vtkMRMLNode* node)
{
  reg::Points points;
  for (const auto& c : vtkMRMLMarkupsFiducialNode::SafeDownCast(node)->GetControlPoints())
  {
    points.push_back(Eigen::Vector3d(c.Position[0], c.Position[1], c.Position[2]));
  }
  return points;
}

// The sample case built in-process as `lapnav demo` / RunParticipant do: a
// kidney-sized ellipsoid, its landmarks, pole targets, the ground truth and
// one simulated OR session played through the workflow logic.
struct SampleSession
{
  vtkNew<vtkMRMLScene> Scene;
  vtkNew<Workflow> Logic;
  vtkMRMLScriptedModuleNode* Node = nullptr;
  sim::Session Session;
  const reg::Points Targets = { { 10, 0, 40 }, { -10, 0, 40 }, { 0, 10, 38 }, { 0, -10, 38 }, { 10, 0, -40 },
    { -10, 0, -40 }, { 0, 10, -38 }, { 0, -10, -38 } };

  explicit SampleSession(Workflow::Step lastStep = Workflow::SecondaryRegistration)
  {
    reg::Surface surface;
    const int rings = 30, segments = 48;
    surface.points.push_back(Eigen::Vector3d(0, 0, 55));
    for (int i = 1; i < rings; ++i)
    {
      const double theta = M_PI * i / rings;
      for (int j = 0; j < segments; ++j)
      {
        const double phi = 2 * M_PI * j / segments;
        surface.points.push_back(Eigen::Vector3d(30 * std::sin(theta) * std::cos(phi),
          25 * std::sin(theta) * std::sin(phi), 55 * std::cos(theta)));
      }
    }
    surface.points.push_back(Eigen::Vector3d(0, 0, -55));
    const int last = static_cast<int>(surface.points.size()) - 1;
    auto at = [&](int i, int j) { return 1 + (i - 1) * segments + (j % segments); };
    for (int j = 0; j < segments; ++j)
    {
      surface.triangles.push_back({ 0, at(1, j), at(1, j + 1) });
      surface.triangles.push_back({ last, at(rings - 1, j + 1), at(rings - 1, j) });
    }
    for (int i = 1; i < rings - 1; ++i)
    {
      for (int j = 0; j < segments; ++j)
      {
        surface.triangles.push_back({ at(i, j), at(i + 1, j), at(i + 1, j + 1) });
        surface.triangles.push_back({ at(i, j), at(i + 1, j + 1), at(i, j + 1) });
      }
    }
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
    auto* model = vtkMRMLModelNode::SafeDownCast(this->Scene->AddNewNodeByClass("vtkMRMLModelNode", "kidney"));
    model->SetAndObservePolyData(poly);
    this->Logic->SetMRMLScene(this->Scene);
    this->Node = this->Logic->StartWorkflow(model);
    EXPECT_NE(this->Node, nullptr) << this->Logic->GetLastError();
    std::vector<std::string> labels;
    const reg::Points planned = sim::CharacteristicLandmarks(surface, &labels);
    EXPECT_TRUE(this->Logic->PlanLandmarks(planned, labels, 0.0).Success);
    sim::SessionOptions options;
    options.Seed = 3;
    this->Session = sim::SimulateSession(surface, planned, options);
    auto* targets =
      vtkMRMLMarkupsFiducialNode::SafeDownCast(this->Scene->AddNewNodeByClass("vtkMRMLMarkupsFiducialNode", "Targets"));
    const char* names[] = { "upper_1", "upper_2", "upper_3", "upper_4", "lower_1", "lower_2", "lower_3", "lower_4" };
    for (size_t i = 0; i < this->Targets.size(); ++i)
    {
      targets->AddControlPoint(this->Targets[i].data(), names[i]);
    }
    this->Node->SetNodeReferenceID(Workflow::TargetsRole(), targets->GetID());
    this->Node->SetNodeReferenceID(
      Workflow::TruePrimaryRole(), AddTransform(this->Scene, "GroundTruthPrimary", this->Session.ModelToTracker)->GetID());
    this->Node->SetNodeReferenceID(Workflow::TrueSecondaryRole(),
      AddTransform(this->Scene, "GroundTruthSecondary", this->Session.ModelToTrackerSecondary)->GetID());
    this->Node->SetParameter("simulatedPointerFle", "0.5");
    const Workflow::SessionReport played = this->Logic->PlaySimulatedSession(this->Session, lastStep);
    EXPECT_TRUE(played.Success) << played.Message;
  }
};

QString Shown(double v)
{
  return std::isfinite(v) ? QString::number(v, 'f', 2) : QStringLiteral("n/a");
}

int Column(QTableWidget* table, const QString& header)
{
  for (int c = 0; c < table->columnCount(); ++c)
  {
    if (table->horizontalHeaderItem(c) && table->horizontalHeaderItem(c)->text() == header)
    {
      return c;
    }
  }
  return -1;
}

void SaveScreenshot(QWidget* widget, const QString& name, const QString& temporaryDir)
{
  const QImage shot = widget->grab().toImage();
  EXPECT_TRUE(shot.save(QDir(temporaryDir).filePath(name)));
  if (const char* dir = std::getenv("LAPNAV_SCREENSHOT_DIR"))
  {
    QDir().mkpath(QString::fromLocal8Bit(dir));
    EXPECT_TRUE(shot.save(QDir(QString::fromLocal8Bit(dir)).filePath(name)));
  }
}
} // namespace

TEST(RegistrationReportPanel, TheTablesShowTheReportLogicsAndLapnavMetricsNumbers)
{
  SampleSession sample;
  qSlicerRegistrationReportWidget panel;
  panel.resize(1000, 950);
  panel.setMRMLScene(sample.Scene);
  panel.show();
  qmrmltest::ProcessEvents();
  ASSERT_EQ(panel.workflowNode(), sample.Node);

  // An independent report logic and lapnav::metrics, called directly.
  vtkNew<ReportLogic> reference;
  const ReportLogic::Report expected = reference->Compute(sample.Node);
  ASSERT_EQ(expected.Steps.size(), 3u);
  const std::map<std::string, std::vector<double>> direct = {
    { "IA", met::TargetRegistrationErrors(sample.Logic->GetInitialAlignment(), sample.Session.ModelToTracker, sample.Targets) },
    { "ICP", met::TargetRegistrationErrors(sample.Logic->GetPrimaryRegistration(), sample.Session.ModelToTracker, sample.Targets) },
    { "SR", met::TargetRegistrationErrors(sample.Logic->GetSecondaryRegistration(), sample.Session.ModelToTrackerSecondary,
              sample.Targets) },
  };
  const std::vector<double> predicted = reg::ExpectedTre(PointsOf(sample.Logic->GetNode(Workflow::StoredFiducialsRole())),
    sample.Targets, std::sqrt(6.0) * 0.5);

  QTableWidget* targets = panel.targetTable();
  ASSERT_EQ(targets->rowCount(), 8);
  for (int t = 0; t < 8; ++t)
  {
    EXPECT_EQ(targets->item(t, 0)->text().toStdString(), expected.TargetLabels[t]);
    for (const auto& step : direct)
    {
      const int c = Column(targets, QString("TRE %1 (mm)").arg(QString::fromStdString(step.first)));
      ASSERT_GE(c, 0) << step.first;
      const double logicValue = expected.Steps[expected.FindStep(step.first)].Tre[t];
      EXPECT_EQ(targets->item(t, c)->text(), Shown(logicValue)) << step.first << " target " << t;
      EXPECT_EQ(targets->item(t, c)->text(), Shown(step.second[t])) << step.first << " target " << t;
    }
    const int p = Column(targets, "Predicted SR (mm)");
    ASSERT_GE(p, 0);
    EXPECT_EQ(targets->item(t, p)->text(), Shown(predicted[t]));
    const int inc = Column(targets, "SR − ICP (mm)");
    ASSERT_GE(inc, 0);
    EXPECT_EQ(targets->item(t, inc)->text(), Shown(direct.at("SR")[t] - direct.at("ICP")[t]));
  }
  EXPECT_GE(Column(targets, "Predicted IA (mm)"), 0);
  EXPECT_EQ(Column(targets, "Predicted ICP (mm)"), -1); // no prediction for the ICP

  // The step table: the FRE/RMS the workflow recorded and the TRE statistics.
  QTableWidget* steps = panel.stepTable();
  ASSERT_EQ(steps->rowCount(), 3);
  const char* results[] = { "initialAlignmentFre", "primaryRms", "secondaryFre" };
  const char* keys[] = { "IA", "ICP", "SR" };
  for (int s = 0; s < 3; ++s)
  {
    EXPECT_EQ(steps->item(s, 1)->text(), Shown(sample.Logic->GetResult(results[s]))) << keys[s];
    const met::Summary summary = met::Summarize(direct.at(keys[s]));
    EXPECT_EQ(steps->item(s, 2)->text(), Shown(summary.Mean)) << keys[s];
    EXPECT_EQ(steps->item(s, 3)->text(), Shown(summary.StandardDeviation)) << keys[s];
    EXPECT_EQ(steps->item(s, 4)->text(), Shown(summary.Maximum)) << keys[s];
  }
  EXPECT_EQ(steps->item(2, 6)->text(), "simulated pointer FLE, both fiducial sets");
  EXPECT_TRUE(panel.statusText().contains("true transforms")) << panel.statusText().toStdString();

  // Residuals: the worst of each paired-point step is the largest, in bold red.
  QTableWidget* residuals = panel.residualTable();
  ASSERT_EQ(residuals->rowCount(), 4 + 4); // 4 landmarks + 4 fiducials
  ASSERT_EQ(panel.flaggedResidualRows().size(), 2);
  for (int flagged : panel.flaggedResidualRows())
  {
    const QString step = residuals->item(flagged, 0)->text();
    for (int r = 0; r < residuals->rowCount(); ++r)
    {
      if (residuals->item(r, 0)->text() == step)
      {
        EXPECT_LE(residuals->item(r, 2)->data(Qt::UserRole).toDouble(),
          residuals->item(flagged, 2)->data(Qt::UserRole).toDouble());
        EXPECT_EQ(residuals->item(r, 2)->font().bold(), r == flagged);
      }
    }
    EXPECT_EQ(residuals->item(flagged, 2)->foreground().color(), QColor(200, 0, 0));
  }
  // The SR residuals, recomputed here, are the rows shown.
  const Eigen::Matrix4d sr = sample.Logic->GetSecondaryRegistration();
  const reg::Points stored = PointsOf(sample.Logic->GetNode(Workflow::StoredFiducialsRole()));
  const reg::Points reacquired = PointsOf(sample.Logic->GetNode(Workflow::ReacquiredFiducialsRole()));
  double squares = 0.0;
  for (int i = 0; i < 4; ++i)
  {
    const double residual = (reg::TransformPoint(sr, stored[i]) - reacquired[i]).norm();
    squares += residual * residual;
    EXPECT_EQ(residuals->item(4 + i, 2)->text(), Shown(residual));
  }
  EXPECT_NEAR(std::sqrt(squares / 4), sample.Logic->GetResult("secondaryFre"), 1e-9);

  QTemporaryDir dir;
  SaveScreenshot(&panel, "gui-report-ellipsoid.png", dir.path());
}

TEST(RegistrationReportPanel, BarHeightsAreProportionalToTheTre)
{
  SampleSession sample;
  qSlicerRegistrationReportWidget panel;
  panel.resize(1000, 950);
  panel.setMRMLScene(sample.Scene);
  panel.show();
  qmrmltest::ProcessEvents();
  const ReportLogic::Report& report = panel.report();
  const QVector<qSlicerRegistrationReportWidget::Bar> bars = panel.treBars();
  ASSERT_EQ(bars.size(), 8 * 3);
  const double scale = panel.trePixelsPerMm();
  ASSERT_GT(scale, 1.0);
  double baseline = bars[0].Rect.bottom();
  for (int i = 0; i < bars.size(); ++i)
  {
    const auto& bar = bars[i];
    const int t = i / 3;
    const ReportLogic::StepReport& step = report.Steps[i % 3];
    EXPECT_EQ(bar.Series.toStdString(), step.Definition.Key);
    EXPECT_EQ(bar.Category.toStdString(), report.TargetLabels[t]);
    EXPECT_DOUBLE_EQ(bar.Value, step.Tre[t]);
    EXPECT_NEAR(bar.Rect.height(), step.Tre[t] * scale, 1e-9);
    EXPECT_NEAR(bar.Rect.bottom(), baseline, 1e-9);
    EXPECT_GT(bar.Rect.width(), 2.0);
  }
  // Bars of different TREs differ in height in the same proportion.
  EXPECT_NEAR(bars[0].Rect.height() / bars[2].Rect.height(), report.Steps[0].Tre[0] / report.Steps[2].Tre[0], 1e-9);
  // The step comparison: mean +- SD per step.
  const QVector<qSlicerRegistrationReportWidget::Bar> means = panel.stepBars();
  ASSERT_EQ(means.size(), 3);
  for (int s = 0; s < 3; ++s)
  {
    const met::Summary summary = met::Summarize(report.Steps[s].Tre);
    EXPECT_DOUBLE_EQ(means[s].Value, summary.Mean);
    EXPECT_DOUBLE_EQ(means[s].Error, summary.StandardDeviation);
    EXPECT_NEAR(means[s].Rect.height(), summary.Mean * panel.stepPixelsPerMm(), 1e-9);
  }
}

TEST(RegistrationReportPanel, CsvAndPngExportRoundTrip)
{
  SampleSession sample;
  qSlicerRegistrationReportWidget panel;
  panel.setMRMLScene(sample.Scene);
  QTemporaryDir dir;
  ASSERT_TRUE(dir.isValid());
  const QString csvPath = dir.filePath("report.csv");
  ASSERT_TRUE(panel.exportCsv(csvPath));
  QFile csv(csvPath);
  ASSERT_TRUE(csv.open(QIODevice::ReadOnly | QIODevice::Text));
  QTextStream in(&csv);
  const QStringList header = in.readLine().split(',');
  EXPECT_EQ(header.value(2), "tre_mm");
  EXPECT_EQ(header.value(3), "predicted_tre_mm");
  const ReportLogic::Report& report = panel.report();
  int rows = 0;
  while (!in.atEnd())
  {
    const QStringList cells = in.readLine().split(',');
    ASSERT_EQ(cells.size(), 7);
    const int t = rows / 3, s = rows % 3;
    EXPECT_EQ(cells[0].toStdString(), report.TargetLabels[t]);
    EXPECT_EQ(cells[1].toStdString(), report.Steps[s].Definition.Key);
    EXPECT_DOUBLE_EQ(cells[2].toDouble(), report.Steps[s].Tre[t]);
    if (s == 2)
    {
      EXPECT_DOUBLE_EQ(cells[3].toDouble(), report.Steps[s].PredictedTre[t]);
      EXPECT_DOUBLE_EQ(cells[4].toDouble(), report.TreIncrease[t]);
    }
    ++rows;
  }
  EXPECT_EQ(rows, 8 * 3);

  const QString pngPath = dir.filePath("report.png");
  ASSERT_TRUE(panel.exportPng(pngPath));
  QImage png(pngPath);
  ASSERT_FALSE(png.isNull());
  EXPECT_EQ(png.size(), qSlicerRegistrationReportWidget::pngSize());
  // The bars are drawn in the steps' colours (IA blue, ICP orange, SR green).
  int coloured = 0;
  for (int y = 0; y < png.height(); y += 3)
  {
    for (int x = 0; x < png.width(); x += 3)
    {
      const QColor c = png.pixelColor(x, y);
      coloured += (c == QColor(31, 119, 180) || c == QColor(255, 127, 14) || c == QColor(44, 160, 44)) ? 1 : 0;
    }
  }
  EXPECT_GT(coloured, 500);
  if (const char* shots = std::getenv("LAPNAV_SCREENSHOT_DIR"))
  {
    QDir().mkpath(QString::fromLocal8Bit(shots));
    EXPECT_TRUE(png.save(QDir(QString::fromLocal8Bit(shots)).filePath("gui-report-charts.png")));
  }
  // A folder that does not exist: refused, said so.
  EXPECT_FALSE(panel.exportPng(dir.filePath("blocker/report.png")));
  EXPECT_TRUE(panel.statusText().contains("PNG not written")) << panel.statusText().toStdString();
  QFile blocker(dir.filePath("blocker"));
  ASSERT_TRUE(blocker.open(QIODevice::WriteOnly));
  blocker.close();
  EXPECT_FALSE(panel.exportCsv(dir.filePath("blocker/report.csv")));
  EXPECT_TRUE(panel.statusText().contains("CSV not written: registration report: cannot write")) << panel.statusText().toStdString();
}

TEST(RegistrationReportPanel, RefreshesWhenAWorkflowNodeChanges)
{
  SampleSession sample;
  qSlicerRegistrationReportWidget panel;
  panel.setMRMLScene(sample.Scene);
  qmrmltest::ProcessEvents();
  const int c = Column(panel.targetTable(), "TRE SR (mm)");
  ASSERT_GE(c, 0);
  // Reading the nodes changes none of them: no refresh without a change.
  QSignalSpy updates(&panel, &qSlicerRegistrationReportWidget::reportUpdated);
  qmrmltest::ProcessEvents();
  EXPECT_EQ(updates.count(), 0);
  // Put the secondary registration 2 mm off the truth: every SR TRE reads 2.00.
  Eigen::Matrix4d off = sample.Session.ModelToTrackerSecondary;
  off(0, 3) += 2.0;
  vtkNew<vtkMatrix4x4> m;
  for (int r = 0; r < 4; ++r)
  {
    for (int k = 0; k < 4; ++k)
    {
      m->SetElement(r, k, off(r, k));
    }
  }
  vtkMRMLLinearTransformNode::SafeDownCast(sample.Logic->GetNode(Workflow::SecondaryRegistrationRole()))
    ->SetMatrixTransformToParent(m);
  qmrmltest::ProcessEvents();
  EXPECT_EQ(updates.count(), 1); // many events, one recomputation
  for (int t = 0; t < 8; ++t)
  {
    EXPECT_EQ(panel.targetTable()->item(t, c)->text(), "2.00") << t;
  }
  // Without ground truth: no TRE, the prediction stays.
  sample.Node->RemoveNodeReferenceIDs(Workflow::TrueSecondaryRole());
  sample.Node->RemoveNodeReferenceIDs(Workflow::TruePrimaryRole());
  qmrmltest::ProcessEvents();
  EXPECT_TRUE(panel.statusText().contains("ground truth: none")) << panel.statusText().toStdString();
  EXPECT_EQ(panel.targetTable()->item(0, Column(panel.targetTable(), "TRE SR (mm)"))->text(), "n/a");
  const int p = Column(panel.targetTable(), "Predicted SR (mm)");
  ASSERT_GE(p, 0);
  EXPECT_NE(panel.targetTable()->item(0, p)->text(), "n/a");
  EXPECT_TRUE(panel.treBars().isEmpty());
}

TEST(RegistrationReportPanel, AWorkflowNotYetAtTheSecondaryShowsOnlyTheStepsDone)
{
  SampleSession sample(Workflow::FiducialStorage);
  qSlicerRegistrationReportWidget panel;
  panel.setMRMLScene(sample.Scene);
  EXPECT_EQ(panel.stepTable()->rowCount(), 2);
  EXPECT_EQ(Column(panel.targetTable(), "TRE SR (mm)"), -1);
  EXPECT_GE(Column(panel.targetTable(), "TRE ICP (mm)"), 0);
  EXPECT_EQ(panel.treBars().size(), 8 * 2);
}

TEST(RegistrationReportPanel, OpensTheSavedRegressionSceneAndMatchesLapnavMetrics)
{
  const std::string file = std::string(LAPNAV_SOURCE_DIR) + "/Testing/Regression/ellipsoid_default/scene.mrml";
  vtkNew<vtkMRMLScene> scene;
  ASSERT_TRUE(scene->Connect(file)) << scene->GetErrorMessage();
  qSlicerRegistrationReportWidget panel;
  panel.setMRMLScene(scene);
  vtkMRMLScriptedModuleNode* node = panel.workflowNode();
  ASSERT_NE(node, nullptr);
  const reg::Points targets = PointsOf(node->GetNodeReference(Workflow::TargetsRole()));
  const Eigen::Matrix4d truth = MatrixOf(node->GetNodeReference(Workflow::TrueSecondaryRole()));
  const std::vector<double> tre =
    met::TargetRegistrationErrors(MatrixOf(node->GetNodeReference(Workflow::SecondaryRegistrationRole())), truth, targets);
  const int c = Column(panel.targetTable(), "TRE SR (mm)");
  ASSERT_GE(c, 0);
  ASSERT_EQ(panel.targetTable()->rowCount(), static_cast<int>(targets.size()));
  for (size_t t = 0; t < targets.size(); ++t)
  {
    EXPECT_EQ(panel.targetTable()->item(static_cast<int>(t), c)->text(), Shown(tre[t]));
  }
}

TEST(RegistrationReportPanel, OpensTheDemosSavedSceneAndShowsItsTres)
{
  // `lapnav demo` (the README's first command) writes the sample case's
  // scene; the panel opened on it shows lapnav::metrics' TREs and the ones
  // the demo printed. The binary sits in this build tree.
  const QString lapnav = QDir(QCoreApplication::applicationDirPath()).filePath("../../../../Applications/lapnav/lapnav");
  if (!QFileInfo(lapnav).isExecutable() || !QFileInfo(QString(LAPNAV_SHARED_DATA_DIR) + "/totalseg_ct").exists())
  {
    GTEST_SKIP() << "needs the lapnav binary and ../shared/data/totalseg_ct";
  }
  QTemporaryDir dir;
  QProcess demo;
  QProcessEnvironment environment = QProcessEnvironment::systemEnvironment();
  environment.remove("DISPLAY"); // the scene is what this test needs, not the demo's pictures
  demo.setProcessEnvironment(environment);
  demo.start(lapnav, { "demo", "--out", dir.filePath("demo"), "--json" });
  ASSERT_TRUE(demo.waitForFinished(120000));
  ASSERT_EQ(demo.exitCode(), 0) << demo.readAllStandardError().toStdString();
  const QJsonObject printed = QJsonDocument::fromJson(demo.readAllStandardOutput()).object()["session"].toObject();
  ASSERT_FALSE(printed.isEmpty());

  vtkNew<vtkMRMLScene> scene;
  ASSERT_TRUE(scene->Connect(dir.filePath("demo/scene.mrml").toStdString())) << scene->GetErrorMessage();
  qSlicerRegistrationReportWidget panel;
  panel.resize(1000, 950);
  panel.setMRMLScene(scene);
  panel.show();
  qmrmltest::ProcessEvents();
  vtkMRMLScriptedModuleNode* node = panel.workflowNode();
  ASSERT_NE(node, nullptr);
  const reg::Points targets = PointsOf(node->GetNodeReference(Workflow::TargetsRole()));
  const struct
  {
    const char* Key;
    const char* Role;
    const char* Truth;
    const char* Printed;
  } steps[] = { { "IA", Workflow::InitialAlignmentRole(), Workflow::TruePrimaryRole(), "initialAlignment" },
    { "ICP", Workflow::PrimaryRegistrationRole(), Workflow::TruePrimaryRole(), "primary" },
    { "SR", Workflow::SecondaryRegistrationRole(), Workflow::TrueSecondaryRole(), "secondary" } };
  ASSERT_EQ(panel.targetTable()->rowCount(), static_cast<int>(targets.size()));
  for (const auto& step : steps)
  {
    const std::vector<double> tre = met::TargetRegistrationErrors(
      MatrixOf(node->GetNodeReference(step.Role)), MatrixOf(node->GetNodeReference(step.Truth)), targets);
    const QJsonArray shownByDemo = printed["tre"].toObject()[step.Printed].toArray();
    ASSERT_EQ(shownByDemo.size(), static_cast<int>(targets.size())) << step.Key;
    const int c = Column(panel.targetTable(), QString("TRE %1 (mm)").arg(step.Key));
    ASSERT_GE(c, 0) << step.Key;
    for (int t = 0; t < static_cast<int>(targets.size()); ++t)
    {
      EXPECT_EQ(panel.targetTable()->item(t, c)->text(), Shown(tre[t])) << step.Key << " " << t;
      EXPECT_EQ(panel.targetTable()->item(t, c)->text(), Shown(shownByDemo[t].toDouble())) << step.Key << " " << t;
    }
  }
  QTemporaryDir shots;
  SaveScreenshot(&panel, "gui-report.png", shots.path());
}
