#include "qSlicerSegmentationModuleWidget.h"

#include "MRMLTestUtilities.h"
#include "qLapNavTaskRunner.h"
#include "qMRMLNodeComboBox.h"
#include "qMRMLSliceView.h"
#include "qMRMLThreeDView.h"
#include "qMRMLWidgetsTestEnvironment.h"
#include "vtkSlicerSegmentationLogic.h"

#include "SeededSegmentation.h"
#include "SegmentationComparison.h"

#include "vtkMRMLMarkupsFiducialNode.h"
#include "vtkMRMLModelNode.h"
#include "vtkMRMLModelStorageNode.h"
#include "vtkMRMLScalarVolumeNode.h"
#include "vtkMRMLScene.h"
#include "vtkMRMLSegmentationNode.h"

#include <QDir>
#include <QHBoxLayout>
#include <QImage>
#include <QPainter>
#include <QProgressBar>
#include <QPushButton>
#include <QTest>
#include <QTimer>

#include <vtkImageData.h>
#include <vtkNew.h>
#include <vtkPLYReader.h>
#include <vtkPolyData.h>
#include <vtkSTLReader.h>

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <memory>
#include <thread>

namespace seg = lapnav::segmentation;

namespace
{
const int KidneyLeft = 3; // TotalSegmentator's label (Documentation/Segmentation.md)

// The widget point where the slice view draws a RAS position: the view draws
// its slice with square pixels, centred and whole (qMRMLSliceView::paintEvent);
// widgetToRas is the inverse, which the test checks.
QPoint RasToWidget(const qMRMLSliceView& view, const Eigen::Vector3d& ras)
{
  const QImage slice = view.sliceImage();
  const double scale = std::min(static_cast<double>(view.width()) / slice.width(),
    static_cast<double>(view.height()) / slice.height());
  const std::array<double, 2> pixel = view.rasToPixel({ ras.x(), ras.y(), ras.z() });
  const double x = (view.width() - slice.width() * scale) / 2 + (pixel[0] + 0.5) * scale;
  const double y = (view.height() - slice.height() * scale) / 2 + (pixel[1] + 0.5) * scale;
  return QPoint(static_cast<int>(std::lround(x)), static_cast<int>(std::lround(y)));
}

seg::RasBox LabelBox(vtkImageData* labels, int label, const Eigen::Matrix4d& ijkToRas, double margin)
{
  seg::RasBox box;
  box.Minimum = Eigen::Vector3d::Constant(1e300);
  box.Maximum = Eigen::Vector3d::Constant(-1e300);
  int dims[3];
  labels->GetDimensions(dims);
  for (int k = 0; k < dims[2]; ++k)
    for (int j = 0; j < dims[1]; ++j)
      for (int i = 0; i < dims[0]; ++i)
        if (labels->GetScalarComponentAsDouble(i, j, k, 0) == label)
        {
          const Eigen::Vector3d p = seg::IjkToRas(ijkToRas, Eigen::Vector3d(i, j, k));
          box.Minimum = box.Minimum.cwiseMin(p);
          box.Maximum = box.Maximum.cwiseMax(p);
        }
  box.Minimum.array() -= margin;
  box.Maximum.array() += margin;
  return box;
}

void SaveScreenshot(const QImage& image, const mrmltest::TemporaryDirectory& dir, const QString& name)
{
  EXPECT_TRUE(image.save(QString::fromStdString(dir.File(name.toStdString()))));
  const QByteArray shots = qgetenv("LAPNAV_SCREENSHOT_DIR");
  if (!shots.isEmpty())
  {
    QDir().mkpath(QString::fromLocal8Bit(shots));
    EXPECT_TRUE(image.save(QDir(QString::fromLocal8Bit(shots)).filePath(name)));
  }
}

struct Fixture
{
  vtkNew<vtkMRMLScene> Scene;
  QWidget Window;
  qSlicerSegmentationModuleWidget* Panel = nullptr;
  qMRMLSliceView* View = nullptr;
  Fixture()
  {
    auto* layout = new QHBoxLayout(&this->Window);
    this->Panel = new qSlicerSegmentationModuleWidget(&this->Window);
    this->View = new qMRMLSliceView(&this->Window);
    layout->addWidget(this->Panel);
    layout->addWidget(this->View, 1);
    this->Panel->setMRMLScene(this->Scene);
    this->Panel->setSliceView(this->View);
    this->Window.resize(1100, 620);
    this->Window.show();
    qmrmltest::ProcessEvents();
  }
  // Shows the slice through `ras` and clicks it as a user does.
  void ClickAt(const Eigen::Vector3d& ras)
  {
    this->View->setSliceThrough(ras.x(), ras.y(), ras.z());
    this->View->repaint(); // the view learns where it draws the slice when it paints
    QTest::mouseClick(this->View, Qt::LeftButton, Qt::NoModifier, RasToWidget(*this->View, ras));
    qmrmltest::ProcessEvents();
  }
};
} // namespace

TEST(SegmentationPanel, ClickedSeedsGiveTheLogicsDiceAndAnExportableSurface)
{
  LAPNAV_REQUIRE_SHARED_DATA(ct, "totalseg_ct/example_ct.nii.gz");
  LAPNAV_REQUIRE_SHARED_DATA(labels, "totalseg_ct/example_seg_fast_force_split.nii.gz");
  mrmltest::TemporaryDirectory dir;
  Fixture f;
  qSlicerSegmentationModuleWidget& panel = *f.Panel;
  ASSERT_TRUE(panel.loadVolume(QString::fromStdString(ct))) << panel.statusText().toStdString();
  ASSERT_TRUE(panel.loadReference(QString::fromStdString(labels))) << panel.statusText().toStdString();
  panel.setReferenceLabel(KidneyLeft);
  panel.setSegmentName("kidney_left");
  ASSERT_EQ(f.View->volumeNode(), panel.volumeNode());
  auto* reference = vtkMRMLScalarVolumeNode::SafeDownCast(panel.referenceSelector()->currentNode());
  ASSERT_NE(reference, nullptr);
  const Eigen::Matrix4d ijkToRas = vtkSlicerSegmentationLogic::GetIJKToRAS(panel.volumeNode()->GetGeometry());

  // Three kidney voxels by the documented rule, clicked in the slice view.
  const std::vector<Eigen::Vector3d> targets =
    seg::InteriorSeedPoints(reference->GetImageData(), KidneyLeft, ijkToRas, 3, 20.0);
  ASSERT_EQ(targets.size(), 3u);
  for (const Eigen::Vector3d& target : targets)
  {
    f.ClickAt(target);
  }
  vtkMRMLMarkupsFiducialNode* seeds = panel.seedNode();
  ASSERT_NE(seeds, nullptr);
  ASSERT_EQ(seeds->GetNumberOfControlPoints(), 3);
  for (int i = 0; i < 3; ++i)
  {
    double p[3];
    seeds->GetNthControlPointPositionWorld(i, p);
    // On the slice plane exactly; in it within a widget pixel of the voxel centre.
    EXPECT_NEAR((Eigen::Vector3d(p[0], p[1], p[2]) - targets[i]).norm(), 0.0, 0.5) << "seed " << i;
    const Eigen::Vector3d ijk = seg::RasToIjk(ijkToRas, Eigen::Vector3d(p[0], p[1], p[2])).array().round();
    EXPECT_EQ(reference->GetImageData()->GetScalarComponentAsDouble(
                static_cast<int>(ijk.x()), static_cast<int>(ijk.y()), static_cast<int>(ijk.z()), 0),
      KidneyLeft);
  }
  const seg::RasBox roi = LabelBox(reference->GetImageData(), KidneyLeft, ijkToRas, 10.0);
  panel.setRoi(roi.Minimum.x(), roi.Maximum.x(), roi.Minimum.y(), roi.Maximum.y(), roi.Minimum.z(), roi.Maximum.z());

  // A 3D view of the same scene shows the surface once it exists (it needs
  // OpenGL: only with a display).
  std::unique_ptr<qMRMLThreeDView> threeD;
  int actorsBefore = 0;
  if (qmrmltest::HasDisplay())
  {
    threeD = std::make_unique<qMRMLThreeDView>();
    threeD->resize(400, 400);
    threeD->setMRMLScene(f.Scene);
    panel.setThreeDView(threeD.get());
    threeD->show();
    threeD->updateNow();
    actorsBefore = threeD->visibleActorCount();
  }

  const int nodesBefore = f.Scene->GetNumberOfNodes();
  ASSERT_TRUE(panel.runButton()->isEnabled());
  QTest::mouseClick(panel.runButton(), Qt::LeftButton);
  EXPECT_TRUE(panel.isRunning());
  EXPECT_FALSE(panel.runButton()->isEnabled());
  ASSERT_TRUE(panel.waitForFinished(60000));
  qmrmltest::ProcessEvents();
  ASSERT_NE(panel.segmentationNode(), nullptr) << panel.resultText().toStdString();
  ASSERT_NE(panel.modelNode(), nullptr);
  EXPECT_GT(f.Scene->GetNumberOfNodes(), nodesBefore);
  EXPECT_EQ(panel.progressBar()->value(), panel.progressBar()->maximum());
  if (threeD)
  {
    threeD->updateNow();
    EXPECT_EQ(threeD->visibleActorCount(), actorsBefore + 1);
  }

  // The module logic with the same seeds, on its own: the same Dice and volume.
  vtkNew<vtkSlicerSegmentationLogic> logic;
  logic->SetMRMLScene(f.Scene);
  const auto expected = logic->SegmentFromSeeds(panel.volumeNode(), panel.currentOptions(), "check");
  const seg::SegmentationComparison m = seg::CompareSegmentations(
    expected.Segmentation->GetLabelMap(), 1, reference->GetImageData(), KidneyLeft, ijkToRas);
  EXPECT_NEAR(panel.lastDice(), m.Dice, 1e-12);
  EXPECT_GT(panel.lastDice(), 0.85);
  EXPECT_NEAR(panel.lastVolumeMl(), expected.Algorithm.VolumeMl, 1e-9);
  EXPECT_TRUE(panel.resultText().contains(QString("Dice %1").arg(m.Dice, 0, 'f', 3))) << panel.resultText().toStdString();
  EXPECT_TRUE(panel.resultText().contains(QString("%1 mL").arg(expected.Algorithm.VolumeMl, 0, 'f', 2)));
  std::printf("panel: Dice %.3f, volume %.2f mL (logic: Dice %.3f, %.2f mL)\n", panel.lastDice(), panel.lastVolumeMl(),
    m.Dice, expected.Algorithm.VolumeMl);
  f.Scene->RemoveNode(expected.Segmentation);

  // The slice view shows the result's outline in the segment's colour.
  EXPECT_EQ(f.View->segmentationNode(), panel.segmentationNode());
  f.View->setSliceThrough(targets[0].x(), targets[0].y(), targets[0].z());
  const QImage slice = f.View->sliceImage();
  const double* colour = panel.segmentationNode()->GetNthSegment(0)->Color;
  const QRgb outline = qRgb(static_cast<int>(colour[0] * 255), static_cast<int>(colour[1] * 255), static_cast<int>(colour[2] * 255));
  int outlinePixels = 0;
  for (int r = 0; r < slice.height(); ++r)
    for (int c = 0; c < slice.width(); ++c)
      outlinePixels += slice.pixel(c, r) == outline;
  EXPECT_GT(outlinePixels, 20);

  // Screenshot of the panel beside the slice with seeds and outline.
  f.View->repaint();
  qmrmltest::ProcessEvents();
  SaveScreenshot(f.Window.grab().toImage(), dir, "gui-segmentation.png");

  // Export: each format reads back with the surface's points.
  const vtkIdType points = panel.modelNode()->GetPolyData()->GetNumberOfPoints();
  ASSERT_GT(points, 100);
  for (const char* format : { "stl", "obj", "vtp", "ply" })
  {
    const std::string path = dir.File(std::string("kidney.") + format);
    ASSERT_TRUE(panel.exportModel(QString::fromStdString(path))) << panel.statusText().toStdString();
    EXPECT_TRUE(panel.statusText().contains(QString::number(points)));
    vtkNew<vtkMRMLModelStorageNode> storage;
    vtkNew<vtkMRMLModelNode> back;
    storage->SetFileName(path);
    ASSERT_TRUE(storage->ReadData(back)) << storage->GetErrorMessage();
    ASSERT_NE(back->GetPolyData(), nullptr);
    EXPECT_EQ(back->GetPolyData()->GetNumberOfPoints(), points) << format;
  }
  // LPS on disk: a plain reader sees R and A negated.
  vtkNew<vtkPLYReader> plain;
  plain->SetFileName(dir.File("kidney.ply").c_str());
  plain->Update();
  ASSERT_EQ(plain->GetOutput()->GetNumberOfPoints(), points);
  double inScene[3], onDisk[3];
  panel.modelNode()->GetPolyData()->GetPoint(0, inScene);
  plain->GetOutput()->GetPoint(0, onDisk);
  EXPECT_NEAR(onDisk[0], -inScene[0], 1e-3);
  EXPECT_NEAR(onDisk[1], -inScene[1], 1e-3);
  EXPECT_NEAR(onDisk[2], inScene[2], 1e-3);
  // A format the storage does not write is refused with its message.
  EXPECT_FALSE(panel.exportModel(QString::fromStdString(dir.File("kidney.xyz"))));
  EXPECT_TRUE(panel.statusText().contains("does not write files of type")) << panel.statusText().toStdString();
}

TEST(SegmentationPanel, SeedOutsideTheVolumeIsRefusedWithTheLogicsMessage)
{
  LAPNAV_REQUIRE_SHARED_DATA(ct, "totalseg_ct/example_ct.nii.gz");
  Fixture f;
  qSlicerSegmentationModuleWidget& panel = *f.Panel;
  ASSERT_TRUE(panel.loadVolume(QString::fromStdString(ct)));
  // Without seeds Run is refused at once.
  EXPECT_FALSE(panel.runButton()->isEnabled());
  EXPECT_FALSE(panel.run());
  EXPECT_TRUE(panel.resultText().contains("at least one seed")) << panel.resultText().toStdString();
  // A click beside the slice (the view's black border) places nothing.
  f.View->resize(600, 300);
  f.View->repaint();
  QTest::mouseClick(f.View, Qt::LeftButton, Qt::NoModifier, QPoint(3, 150));
  EXPECT_EQ(panel.seedNode(), nullptr);

  panel.addForegroundSeed(1000, 0, 0);
  ASSERT_NE(panel.seedNode(), nullptr);
  const int nodesBefore = f.Scene->GetNumberOfNodes();
  std::string logicMessage;
  try
  {
    vtkNew<vtkSlicerSegmentationLogic> logic;
    logic->SetMRMLScene(f.Scene);
    logic->SegmentFromSeeds(panel.volumeNode(), panel.currentOptions(), "check");
  }
  catch (const std::invalid_argument& e)
  {
    logicMessage = e.what();
  }
  ASSERT_NE(logicMessage.find("outside the volume"), std::string::npos) << logicMessage;
  ASSERT_TRUE(panel.run());
  ASSERT_TRUE(panel.waitForFinished(60000));
  qmrmltest::ProcessEvents();
  EXPECT_EQ(panel.resultText(), QString("Not segmented: %1").arg(QString::fromStdString(logicMessage)));
  EXPECT_EQ(f.Scene->GetNumberOfNodes(), nodesBefore);
  EXPECT_EQ(panel.segmentationNode(), nullptr);
  EXPECT_EQ(panel.modelNode(), nullptr);
  EXPECT_TRUE(std::isnan(panel.lastDice()));
  EXPECT_EQ(f.View->segmentationNode(), nullptr);
  EXPECT_FALSE(panel.exportButton()->isEnabled());
  EXPECT_FALSE(panel.exportModel("never.stl"));

  // A file that is not an image: the reader's message, no node added.
  mrmltest::TemporaryDirectory dir;
  mrmltest::WriteFile(dir.File("notes.nrrd"), "not an image\n");
  EXPECT_FALSE(panel.loadVolume(QString::fromStdString(dir.File("notes.nrrd"))));
  EXPECT_TRUE(panel.statusText().startsWith("Not loaded:")) << panel.statusText().toStdString();
  EXPECT_TRUE(panel.statusText().contains("notes.nrrd")) << panel.statusText().toStdString();
  EXPECT_EQ(f.Scene->GetNumberOfNodes(), nodesBefore);
}

TEST(SegmentationPanel, EventLoopRunsWhileItSegments)
{
  LAPNAV_REQUIRE_SHARED_DATA(ct, "totalseg_ct/example_ct.nii.gz");
  Fixture f;
  qSlicerSegmentationModuleWidget& panel = *f.Panel;
  ASSERT_TRUE(panel.loadVolume(QString::fromStdString(ct)));
  // The left kidney's centre (the Segmentation page's first click).
  panel.addForegroundSeed(-84.96, 110.32, 364.30);
  // The worker starts segmenting only after the GUI thread handled ten timer
  // ticks: with a blocked event loop the run would fail.
  std::atomic<int> ticks{ 0 };
  QTimer timer;
  QObject::connect(&timer, &QTimer::timeout, [&] { ++ticks; });
  timer.start(10);
  panel.setWorkerHook([&] {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(20);
    while (ticks < 10 && std::chrono::steady_clock::now() < deadline)
    {
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    if (ticks < 10)
    {
      throw std::runtime_error("the GUI thread did not run");
    }
  });
  std::vector<int> shown;
  QObject::connect(panel.progressBar(), &QProgressBar::valueChanged, [&](int v) { shown.push_back(v); });
  ASSERT_TRUE(panel.run());
  EXPECT_TRUE(panel.isRunning());
  // While it runs: no second run, no seed edits.
  EXPECT_FALSE(panel.run());
  panel.addForegroundSeed(-90.96, 119.32, 340.30);
  EXPECT_EQ(panel.seedNode()->GetNumberOfControlPoints(), 1);
  ASSERT_TRUE(panel.waitForFinished(60000));
  qmrmltest::ProcessEvents();
  EXPECT_FALSE(panel.isRunning());
  EXPECT_GE(ticks.load(), 10);
  ASSERT_NE(panel.segmentationNode(), nullptr) << panel.resultText().toStdString();
  EXPECT_TRUE(std::isnan(panel.lastDice())); // no reference chosen
  // The bar moved through intermediate values to the end.
  ASSERT_GE(shown.size(), 3u);
  EXPECT_EQ(shown.back(), panel.progressBar()->maximum());
  EXPECT_TRUE(std::any_of(shown.begin(), shown.end(), [&](int v) { return v > 0 && v < panel.progressBar()->maximum(); }));
}

TEST(SegmentationPanel, SeedListsFollowClicksModesAndTheScene)
{
  LAPNAV_REQUIRE_SHARED_DATA(ct, "totalseg_ct/example_ct.nii.gz");
  Fixture f;
  qSlicerSegmentationModuleWidget& panel = *f.Panel;
  ASSERT_TRUE(panel.loadVolume(QString::fromStdString(ct)));
  const Eigen::Vector3d kidney(-84.96, 110.32, 364.30), fat(-120.0, 100.0, 364.30);
  f.ClickAt(kidney);
  panel.setSeedMode(qSlicerSegmentationModuleWidget::BackgroundSeeds);
  f.ClickAt(fat);
  f.ClickAt(fat + Eigen::Vector3d(0, 10, 0));
  ASSERT_NE(panel.seedNode(), nullptr);
  ASSERT_NE(panel.backgroundSeedNode(), nullptr);
  EXPECT_EQ(panel.seedNode()->GetNumberOfControlPoints(), 1);
  EXPECT_EQ(panel.backgroundSeedNode()->GetNumberOfControlPoints(), 2);
  const auto options = panel.currentOptions();
  ASSERT_EQ(options.ForegroundSeeds.size(), 1u);
  ASSERT_EQ(options.BackgroundSeeds.size(), 2u);
  EXPECT_NEAR(options.BackgroundSeeds[0].x(), fat.x(), 2.0);
  EXPECT_DOUBLE_EQ(options.BackgroundSeeds[0].z(), panel.seedNode()->GetNthControlPoint(0)->Position[2]);
  // Remove last acts on the current mode's list.
  panel.removeLastSeed();
  EXPECT_EQ(panel.backgroundSeedNode()->GetNumberOfControlPoints(), 1);
  EXPECT_EQ(panel.seedNode()->GetNumberOfControlPoints(), 1);
  EXPECT_TRUE(panel.runButton()->isEnabled());
  // The seed list deleted in the scene: the panel forgets it and cannot run.
  f.Scene->RemoveNode(panel.seedNode());
  qmrmltest::ProcessEvents();
  EXPECT_EQ(panel.seedNode(), nullptr);
  EXPECT_FALSE(panel.runButton()->isEnabled());
  EXPECT_EQ(panel.currentOptions().ForegroundSeeds.size(), 0u);
  f.View->repaint(); // the seed markers are drawn from the remaining list only
  panel.clearSeeds();
  EXPECT_EQ(panel.backgroundSeedNode()->GetNumberOfControlPoints(), 0);
  // Presets set the documented parameters (Documentation/Segmentation.md).
  panel.setPreset("liver", false);
  EXPECT_DOUBLE_EQ(panel.currentOptions().SeedRadius, 20.0);
  EXPECT_DOUBLE_EQ(panel.currentOptions().DefaultRoiMargin, 80.0);
  panel.setMethod("level-set");
  EXPECT_EQ(panel.currentOptions().Method, seg::SegmentationMethod::FastMarchingLevelSet);
}
