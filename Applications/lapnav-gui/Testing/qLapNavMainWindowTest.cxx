#include "qLapNavMainWindow.h"

#include "MRMLTestUtilities.h"
#include "OpenIGTLinkPoseServer.h"
#include "qLapNavTaskRunner.h"
#include "qMRMLDataTreeWidget.h"
#include "qMRMLSliceView.h"
#include "qMRMLThreeDView.h"
#include "qMRMLTransformSliders.h"
#include "qSlicerRegistrationModuleWidget.h"
#include "qSlicerSegmentationModuleWidget.h"
#include "qMRMLNodeComboBox.h"
#include "qMRMLWidgetsTestEnvironment.h"

#include "vtkMRMLAtomicFile.h"
#include "vtkMRMLLinearTransformNode.h"
#include "vtkMRMLMarkupsFiducialNode.h"
#include "vtkMRMLModelNode.h"
#include "vtkMRMLScalarVolumeNode.h"
#include "vtkMRMLScene.h"

#include <QApplication>
#include <QCloseEvent>
#include <QComboBox>
#include <QImage>
#include <QSettings>
#include <QTest>
#include <QTimer>

#include <vtkDataArray.h>
#include <vtkImageData.h>
#include <vtkMatrix4x4.h>
#include <vtkPointData.h>
#include <vtkNew.h>
#include <vtkSphereSource.h>

#include <Eigen/LU>

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <thread>

namespace
{
// A saved scene: a kidney-sized sphere under ModelToTracker, and landmarks.
std::string WriteSampleScene(const mrmltest::TemporaryDirectory& dir)
{
  vtkNew<vtkMRMLScene> scene;
  auto* transform = scene->AddNewNodeByClass("vtkMRMLLinearTransformNode", "ModelToTracker");
  vtkNew<vtkSphereSource> sphere;
  sphere->SetRadius(40);
  sphere->SetCenter(10, 20, 30);
  sphere->Update();
  auto* model = vtkMRMLModelNode::SafeDownCast(scene->AddNewNodeByClass("vtkMRMLModelNode", "Kidney"));
  model->SetAndObservePolyData(sphere->GetOutput());
  model->CreateDefaultDisplayNodes();
  model->SetAndObserveTransformNodeID(transform->GetID());
  auto* landmarks =
    vtkMRMLMarkupsFiducialNode::SafeDownCast(scene->AddNewNodeByClass("vtkMRMLMarkupsFiducialNode", "Landmarks"));
  for (double x : { -20.0, 0.0, 20.0 })
  {
    const double p[3] = { x, 20, 70 };
    landmarks->AddControlPoint(p);
  }
  landmarks->CreateDefaultDisplayNodes();
  vtkNew<vtkImageData> image;
  image->SetDimensions(16, 16, 16);
  image->AllocateScalars(VTK_SHORT, 1);
  image->GetPointData()->GetScalars()->Fill(40);
  auto* ct = vtkMRMLScalarVolumeNode::SafeDownCast(scene->AddNewNodeByClass("vtkMRMLScalarVolumeNode", "CT"));
  ct->SetAndObserveImageData(image);
  ct->SetSpacing(5, 5, 5);
  ct->SetOrigin(-30, -20, -10);
  ct->CreateDefaultDisplayNodes();
  const std::string path = dir.File("sample.mrml");
  EXPECT_TRUE(scene->Commit(path)) << scene->GetErrorMessage();
  return path;
}

struct Window
{
  qLapNavMainWindow Main;
  QStringList Errors;
  int Questions = 0;
  QMessageBox::StandardButton Answer = QMessageBox::Cancel;
  Window()
  {
    Main.setErrorReporter([this](const QString& message) { Errors << message; });
    Main.setUnsavedChangesQuestion([this] {
      ++Questions;
      return Answer;
    });
  }
};
} // namespace

class MainWindow : public ::testing::Test
{
protected:
  void SetUp() override
  {
    if (!qmrmltest::HasDisplay())
    {
      GTEST_SKIP() << "no X display for OpenGL: run under xvfb-run";
    }
    // Recent files go to a scratch settings file, not the user's.
    QSettings::setPath(QSettings::NativeFormat, QSettings::UserScope, QString::fromStdString(this->Dir.Path()));
    QApplication::setOrganizationName("LapNavTest");
  }
  mrmltest::TemporaryDirectory Dir;
};

TEST_F(MainWindow, OpensTheSampleSceneIntoViewsAndPanels)
{
  const std::string path = WriteSampleScene(this->Dir);
  Window w;
  w.Main.show();
  ASSERT_TRUE(w.Main.openScene(QString::fromStdString(path)));
  EXPECT_TRUE(w.Errors.isEmpty()) << w.Errors.join("\n").toStdString();
  EXPECT_TRUE(w.Main.windowTitle().contains("sample.mrml"));
  EXPECT_FALSE(w.Main.hasUnsavedChanges());
  qmrmltest::ProcessEvents();
  EXPECT_EQ(w.Main.threeDView()->visibleActorCount(), 2); // the model and the landmarks
  vtkMRMLNode* kidney = w.Main.mrmlScene()->GetFirstNodeByName("Kidney");
  ASSERT_NE(kidney, nullptr);
  EXPECT_NE(w.Main.dataPanel()->itemForNode(kidney), nullptr);
  EXPECT_EQ(w.Main.moduleNames(),
    QStringList({ "Data", "Segmentation", "Alignment", "Registration", "Workflow", "Report", "Overlay" }));
  // The slice view shows the CT: 80 mm wide at its 5 mm voxel size, and its middle slice.
  ASSERT_EQ(w.Main.sliceView()->volumeNode(), w.Main.mrmlScene()->GetFirstNodeByName("CT"));
  EXPECT_EQ(w.Main.sliceView()->sliceImage().width(), 16);
  EXPECT_NEAR(w.Main.sliceView()->sliceOffset(), -10 + 7.5 * 5, 1e-9);
  EXPECT_EQ(QSettings().value("recentScenes").toStringList().value(0), QString::fromStdString(path));

  // A broken file is refused with the reason, and the open scene stays.
  mrmltest::WriteFile(this->Dir.File("broken.mrml"), "<MRML><Model id=\"x\" name=</MRML>");
  EXPECT_FALSE(w.Main.openScene(QString::fromStdString(this->Dir.File("broken.mrml"))));
  ASSERT_EQ(w.Errors.size(), 1);
  EXPECT_TRUE(w.Errors[0].contains("broken.mrml")) << w.Errors[0].toStdString();
  EXPECT_NE(w.Main.mrmlScene()->GetFirstNodeByName("Kidney"), nullptr);
}

TEST_F(MainWindow, ModulesBringTheirViewsAndSliceClicksPlaceSeeds)
{
  const std::string path = WriteSampleScene(this->Dir);
  Window w;
  w.Main.show();
  ASSERT_TRUE(w.Main.openScene(QString::fromStdString(path)));
  w.Main.selectModule("Overlay");
  EXPECT_EQ(w.Main.currentViewLayout(), QString("AR view"));
  w.Main.selectModule("Segmentation");
  EXPECT_EQ(w.Main.currentViewLayout(), QString("3D and slice"));
  // A click in the window's slice view is a seed of the segmentation panel.
  emit w.Main.sliceView()->positionClicked(5.0, 10.0, 15.0);
  vtkMRMLMarkupsFiducialNode* seeds = w.Main.segmentationPanel()->seedNode();
  ASSERT_NE(seeds, nullptr);
  ASSERT_EQ(seeds->GetNumberOfControlPoints(), 1);
  double p[3];
  seeds->GetNthControlPointPosition(0, p);
  EXPECT_DOUBLE_EQ(p[0], 5.0);
  EXPECT_DOUBLE_EQ(p[1], 10.0);
  EXPECT_DOUBLE_EQ(p[2], 15.0);
}

TEST_F(MainWindow, AlignmentSlidersMoveTheModelAndMarkTheSceneChanged)
{
  const std::string path = WriteSampleScene(this->Dir);
  Window w;
  w.Main.show();
  ASSERT_TRUE(w.Main.openScene(QString::fromStdString(path)));
  w.Main.selectModule("Alignment");
  EXPECT_EQ(w.Main.currentModule(), QString("Alignment"));
  auto* transform =
    vtkMRMLLinearTransformNode::SafeDownCast(w.Main.mrmlScene()->GetFirstNodeByName("ModelToTracker"));
  ASSERT_NE(transform, nullptr);
  // Choose the transform in the panel's selector, as a user does.
  QComboBox* selector = nullptr;
  for (QComboBox* box : w.Main.findChildren<QComboBox*>())
  {
    if (box->findText("ModelToTracker") >= 0)
    {
      selector = box;
    }
  }
  ASSERT_NE(selector, nullptr);
  selector->setCurrentIndex(selector->findText("ModelToTracker"));
  ASSERT_EQ(w.Main.alignmentPanel()->mrmlTransformNode(), transform);

  // Rotating about IS turns about the model's centre (10, 20, 30): the centre stays.
  w.Main.alignmentPanel()->setSliderValue(5, 30.0);
  w.Main.alignmentPanel()->setSliderValue(0, 4.0);
  w.Main.alignmentPanel()->commit();
  double centre[4] = { 10, 20, 30, 1 }, moved[4];
  transform->GetMatrixTransformToParent()->MultiplyPoint(centre, moved);
  EXPECT_NEAR(moved[0], 14.0, 1e-9);
  EXPECT_NEAR(moved[1], 20.0, 1e-9);
  EXPECT_NEAR(moved[2], 30.0, 1e-9);
  EXPECT_TRUE(w.Main.hasUnsavedChanges());

  // Closing asks; Cancel keeps the window and the changes.
  w.Answer = QMessageBox::Cancel;
  EXPECT_FALSE(w.Main.close());
  EXPECT_EQ(w.Questions, 1);
  EXPECT_TRUE(w.Main.isVisible());
  // Save writes the file; after that closing does not ask.
  w.Answer = QMessageBox::Save;
  EXPECT_TRUE(w.Main.close());
  EXPECT_EQ(w.Questions, 2);
  vtkNew<vtkMRMLScene> reread;
  ASSERT_TRUE(reread->Connect(path)) << reread->GetErrorMessage();
  auto* saved = vtkMRMLLinearTransformNode::SafeDownCast(reread->GetFirstNodeByName("ModelToTracker"));
  ASSERT_NE(saved, nullptr);
  EXPECT_NEAR(saved->GetMatrixTransformToParent()->GetElement(0, 3), transform->GetMatrixTransformToParent()->GetElement(0, 3), 1e-9);
}

TEST_F(MainWindow, RegistrationPanelRegistersTheSceneLandmarks)
{
  const std::string path = WriteSampleScene(this->Dir);
  Window w;
  w.Main.show();
  ASSERT_TRUE(w.Main.openScene(QString::fromStdString(path)));
  // "Acquired": the landmarks shifted by (5, 0, 0) in the patient.
  auto* landmarks = vtkMRMLMarkupsFiducialNode::SafeDownCast(w.Main.mrmlScene()->GetFirstNodeByName("Landmarks"));
  auto* acquired = vtkMRMLMarkupsFiducialNode::SafeDownCast(
    w.Main.mrmlScene()->AddNewNodeByClass("vtkMRMLMarkupsFiducialNode", "Acquired"));
  for (int i = 0; i < landmarks->GetNumberOfControlPoints(); ++i)
  {
    double p[3];
    landmarks->GetNthControlPointPositionWorld(i, p);
    p[0] += 5.0;
    acquired->AddControlPoint(p);
  }
  const double extra[3] = { 0, 0, 0 }; // a fourth, non-collinear point
  double shifted[3] = { 5, 0, 0 };
  landmarks->AddControlPoint(extra);
  acquired->AddControlPoint(shifted);
  w.Main.selectModule("Registration");
  qSlicerRegistrationModuleWidget* panel = w.Main.registrationPanel();
  panel->movingSelector()->setCurrentNode(landmarks);
  panel->fixedSelector()->setCurrentNode(acquired);
  ASSERT_TRUE(panel->registerPairedPoints()) << panel->resultText().toStdString();
  EXPECT_NEAR(panel->lastFre(), 0.0, 1e-9);
  auto* result = vtkMRMLLinearTransformNode::SafeDownCast(panel->outputSelector()->currentNode());
  ASSERT_NE(result, nullptr);
  EXPECT_NEAR(result->GetMatrixTransformToParent()->GetElement(0, 3), 5.0, 1e-9);
  EXPECT_TRUE(w.Main.hasUnsavedChanges());
  w.Answer = QMessageBox::Discard;
}

TEST_F(MainWindow, AFailedSaveKeepsTheOldFile)
{
  const std::string path = WriteSampleScene(this->Dir);
  const std::string before = mrmltest::ReadFile(path);
  Window w;
  ASSERT_TRUE(w.Main.openScene(QString::fromStdString(path)));
  w.Main.mrmlScene()->GetFirstNodeByName("Kidney")->SetName("Renamed kidney");
  EXPECT_TRUE(w.Main.hasUnsavedChanges());
  vtkMRMLAtomicFileSet::SetInjectWriteFailureAfter(0);
  EXPECT_FALSE(w.Main.saveScene(QString::fromStdString(path)));
  vtkMRMLAtomicFileSet::SetInjectWriteFailureAfter(-1);
  ASSERT_EQ(w.Errors.size(), 1);
  EXPECT_TRUE(w.Errors[0].contains("unchanged")) << w.Errors[0].toStdString();
  EXPECT_EQ(mrmltest::ReadFile(path), before);
  EXPECT_TRUE(w.Main.hasUnsavedChanges());
  // Discarding closes without writing.
  w.Answer = QMessageBox::Discard;
  EXPECT_TRUE(w.Main.close());
  EXPECT_EQ(mrmltest::ReadFile(path), before);
}

TEST_F(MainWindow, EventLoopRunsDuringALongTask)
{
  Window w;
  w.Main.show();
  // The task finishes only after the GUI thread has handled ten timer ticks:
  // with a blocked event loop it would time out.
  std::atomic<int> ticks{ 0 };
  QTimer timer;
  QObject::connect(&timer, &QTimer::timeout, [&] { ++ticks; });
  timer.start(10);
  std::vector<double> reported;
  QObject::connect(w.Main.taskRunner(), &qLapNavTaskRunner::progress, [&](double f, const QString&) { reported.push_back(f); });
  QString outcome = "not finished";
  ASSERT_TRUE(w.Main.taskRunner()->start("Long task", [&](const std::function<void(double, const QString&)>& progress) {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(20);
    while (ticks < 10 && std::chrono::steady_clock::now() < deadline)
    {
      progress(ticks / 10.0, "waiting");
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    if (ticks < 10)
    {
      throw std::runtime_error("the GUI thread did not run");
    }
  }, [&](const QString& error) { outcome = error; }));
  EXPECT_TRUE(w.Main.taskRunner()->isRunning());
  // A second task is refused while one runs.
  EXPECT_FALSE(w.Main.taskRunner()->start("Second", [](const auto&) {}, nullptr));
  ASSERT_TRUE(w.Main.taskRunner()->waitForFinished(30000));
  EXPECT_EQ(outcome, QString()) << outcome.toStdString();
  EXPECT_GE(ticks.load(), 10);
  EXPECT_FALSE(reported.empty());
}

// The OR path end to end: a PLUS-like OpenIGTLink server on loopback, the
// window's client, and the alignment's pick-up mode moving the model.
TEST_F(MainWindow, TrackedPointerPicksUpTheModelOverOpenIGTLink)
{
  const std::string path = WriteSampleScene(this->Dir);
  Window w;
  w.Main.show();
  ASSERT_TRUE(w.Main.openScene(QString::fromStdString(path)));
  EXPECT_TRUE(w.Main.trackerStatus().contains("not connected")) << w.Main.trackerStatus().toStdString();
  EXPECT_FALSE(w.Main.connectTracker("127.0.0.1", 0)); // not a port
  ASSERT_EQ(w.Errors.size(), 1);
  EXPECT_TRUE(w.Errors[0].contains("port")) << w.Errors[0].toStdString();

  lapnav::tracking::OpenIGTLinkPoseServerOptions serverOptions;
  serverOptions.Port = 0; // any free port, 127.0.0.1 only
  lapnav::tracking::OpenIGTLinkPoseServer server(serverOptions);
  ASSERT_TRUE(w.Main.connectTracker("127.0.0.1", server.Port()));
  ASSERT_TRUE(server.WaitForClient(10.0));
  w.Main.setPickUpToolName("PointerToTracker");
  // Every element below is exact in the float32 of a TRANSFORM message.
  lapnav::tracking::ToolPose pointer;
  pointer.Name = "PointerToTracker";
  pointer.Valid = true;
  pointer.Matrix << 1, 0, 0, -40, 0, 1, 0, 10, 0, 0, 1, 5, 0, 0, 0, 1;
  auto waitForPose = [&](const Eigen::Matrix4d& expected) {
    for (int i = 0; i < 500; ++i)
    {
      auto* source = w.Main.trackedToolSource();
      auto seen = source ? source->LatestPose("PointerToTracker") : std::nullopt;
      if (seen && seen->Matrix == expected)
      {
        return true;
      }
      QTest::qWait(10);
    }
    return false;
  };
  server.SendPose(pointer);
  ASSERT_TRUE(waitForPose(pointer.Matrix));
  EXPECT_TRUE(w.Main.trackerStatus().contains("127.0.0.1")) << w.Main.trackerStatus().toStdString();
  EXPECT_TRUE(w.Main.trackerStatus().contains("(connected)")) << w.Main.trackerStatus().toStdString();

  auto* transform = vtkMRMLLinearTransformNode::SafeDownCast(w.Main.mrmlScene()->GetFirstNodeByName("ModelToTracker"));
  ASSERT_EQ(w.Main.alignmentPanel()->mrmlTransformNode(), transform);
  ASSERT_TRUE(w.Main.alignmentPanel()->pickUp()) << w.Main.alignmentPanel()->pickUpStatus().toStdString();
  // The pointer turns 90 degrees about its own z axis and moves 7 mm up.
  Eigen::Matrix4d motion;
  motion << 0, -1, 0, 0, 1, 0, 0, 0, 0, 0, 1, 7, 0, 0, 0, 1;
  const Eigen::Matrix4d start = pointer.Matrix;
  pointer.Matrix = start * motion;
  server.SendPose(pointer);
  ASSERT_TRUE(waitForPose(pointer.Matrix));
  w.Main.alignmentPanel()->updatePickUp();
  const Eigen::Matrix4d expected = pointer.Matrix * start.inverse(); // the model started at identity
  for (int i = 0; i < 4; ++i)
  {
    for (int j = 0; j < 4; ++j)
    {
      EXPECT_NEAR(transform->GetMatrixTransformToParent()->GetElement(i, j), expected(i, j), 1e-9) << i << "," << j;
    }
  }
  EXPECT_TRUE(w.Main.hasUnsavedChanges());
  w.Main.alignmentPanel()->release();
  ASSERT_TRUE(w.Main.alignmentPanel()->canUndo());
  w.Main.alignmentPanel()->undo();
  EXPECT_NEAR(transform->GetMatrixTransformToParent()->GetElement(0, 3), 0.0, 1e-12);

  // The server going away is shown, and the window lets go of the client.
  server.Stop();
  bool lost = false;
  for (int i = 0; i < 500 && !lost; ++i)
  {
    QTest::qWait(10);
    lost = w.Main.trackerStatus().contains("waiting");
  }
  EXPECT_TRUE(lost) << w.Main.trackerStatus().toStdString();
  w.Main.disconnectTracker();
  EXPECT_EQ(w.Main.trackedToolSource(), nullptr);
}

TEST_F(MainWindow, ScreenshotShowsTheModel)
{
  const std::string path = WriteSampleScene(this->Dir);
  Window w;
  w.Main.resize(800, 600);
  w.Main.show();
  ASSERT_TRUE(w.Main.openScene(QString::fromStdString(path)));
  qmrmltest::ProcessEvents();
  const QString png = QString::fromStdString(this->Dir.File("window.png"));
  ASSERT_TRUE(w.Main.saveScreenshot(png));
  QImage image(png);
  ASSERT_FALSE(image.isNull());
  EXPECT_EQ(image.width(), w.Main.width());
  // The model (default colour, lit) differs from the gradient background at the view's centre.
  const QPoint centre = w.Main.threeDView()->mapTo(&w.Main, w.Main.threeDView()->rect().center());
  const QColor atCentre = image.pixelColor(centre);
  const QColor nearCorner = image.pixelColor(w.Main.threeDView()->mapTo(&w.Main, QPoint(3, 3)));
  EXPECT_NE(atCentre, nearCorner);
  w.Answer = QMessageBox::Discard;
}
