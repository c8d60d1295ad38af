#include "qSlicerOverlayView.h"

#include "MRMLTestUtilities.h"
#include "qMRMLNodeComboBox.h"
#include "qMRMLThreeDView.h"
#include "qMRMLWidgetsTestEnvironment.h"
#include "vtkSlicerOverlayLogic.h"

#include "CameraModel.h"
#include "ImageIO.h"
#include "OffScreenPicture.h"
#include "Overlay.h"
#include "ProjectedError.h"

#include "vtkMRMLDisplayNode.h"
#include "vtkMRMLLinearTransformNode.h"
#include "vtkMRMLMarkupsFiducialNode.h"
#include "vtkMRMLModelNode.h"
#include "vtkMRMLModelStorageNode.h"
#include "vtkMRMLScene.h"

#include <QDir>
#include <QElapsedTimer>
#include <QTimer>
#include <QImage>

#include <Eigen/LU>

#include <vtkMatrix4x4.h>
#include <vtkNew.h>
#include <vtkRenderWindow.h>
#include <vtkSphereSource.h>

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <thread>

namespace cal = lapnav::calibration;
namespace rec = lapnav::reconstruction;

namespace
{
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

// Number of bytes in which the shown picture differs from the logic's.
long long DifferingBytes(const QImage& shown, const rec::Image& expected)
{
  if (shown.width() != expected.Width || shown.height() != expected.Height || expected.Channels != 3 ||
    shown.format() != QImage::Format_RGB888)
  {
    return -1;
  }
  long long differing = 0;
  for (int y = 0; y < expected.Height; ++y)
  {
    const uchar* line = shown.constScanLine(y);
    const std::uint8_t* row = expected.Row(y);
    for (int x = 0; x < 3 * expected.Width; ++x)
    {
      differing += line[x] != row[x];
    }
  }
  return differing;
}

// The centre of the pixels of exactly one colour (a filled marker's core).
Eigen::Vector2d ColourCentroid(const QImage& image, QRgb colour, int* count)
{
  Eigen::Vector2d sum = Eigen::Vector2d::Zero();
  *count = 0;
  for (int y = 0; y < image.height(); ++y)
    for (int x = 0; x < image.width(); ++x)
      if ((image.pixel(x, y) & 0xffffff) == (colour & 0xffffff))
      {
        sum += Eigen::Vector2d(x, y);
        ++*count;
      }
  return *count ? Eigen::Vector2d(sum / *count) : Eigen::Vector2d(-1, -1);
}

void SetTranslation(vtkMRMLLinearTransformNode* node, double x, double y, double z)
{
  vtkNew<vtkMatrix4x4> m;
  m->SetElement(0, 3, x);
  m->SetElement(1, 3, y);
  m->SetElement(2, 3, z);
  node->SetMatrixTransformToParent(m);
}

// A kidney-sized sphere 100 mm in front of a 640x480 camera, a visible
// target in front of it (green) and a hidden one inside it (blue), both
// moving with the model's transform; the camera is CameraToWorld = identity.
class OverlayView : public ::testing::Test
{
protected:
  void SetUp() override
  {
    this->CanRender = lapnav::pictures::OffScreenRenderingAvailable(&this->WhyNot);
    vtkNew<vtkSphereSource> sphere;
    sphere->SetRadius(10.0);
    sphere->SetThetaResolution(48);
    sphere->SetPhiResolution(48);
    sphere->Update();
    auto* model = vtkMRMLModelNode::SafeDownCast(this->Scene->AddNewNodeByClass("vtkMRMLModelNode", "Kidney"));
    model->SetAndObservePolyData(sphere->GetOutput());
    model->CreateDefaultDisplayNodes();
    model->GetDisplayNode()->SetColor(0.9, 0.5, 0.4);
    this->ModelToWorld = vtkMRMLLinearTransformNode::SafeDownCast(
      this->Scene->AddNewNodeByClass("vtkMRMLLinearTransformNode", "ModelToWorld"));
    SetTranslation(this->ModelToWorld, 0, 0, 100);
    model->SetAndObserveTransformNodeID(this->ModelToWorld->GetID());
    auto* front = vtkMRMLMarkupsFiducialNode::SafeDownCast(this->Scene->AddNewNodeByClass("vtkMRMLMarkupsFiducialNode", "Targets"));
    const double p[3] = { 0.0, 0.0, -12.0 };
    front->AddControlPoint(p, "front");
    front->CreateDefaultDisplayNodes();
    front->GetDisplayNode()->SetColor(0.0, 1.0, 0.0);
    front->SetAndObserveTransformNodeID(this->ModelToWorld->GetID());
    auto* inside = vtkMRMLMarkupsFiducialNode::SafeDownCast(this->Scene->AddNewNodeByClass("vtkMRMLMarkupsFiducialNode", "Tumour"));
    const double q[3] = { 3.0, 2.0, 4.0 };
    inside->AddControlPoint(q, "tumour");
    inside->CreateDefaultDisplayNodes();
    inside->GetDisplayNode()->SetColor(0.2, 0.4, 1.0);
    inside->SetAndObserveTransformNodeID(this->ModelToWorld->GetID());
    this->CameraToWorld = vtkMRMLLinearTransformNode::SafeDownCast(
      this->Scene->AddNewNodeByClass("vtkMRMLLinearTransformNode", "CameraToWorld"));

    this->Camera.Intrinsics << 800, 0, 330, 0, 790, 235, 0, 0, 1;
    this->Camera.Distortion = { -0.12, 0.03, 0.001, -0.0005 };
    // A stereo calibration folder in SciKit-Surgery's plain text files, the
    // left intrinsics in the singular spelling.
    cal::StereoCalibration stereo;
    stereo.Left = this->Camera;
    stereo.Right = this->Camera;
    stereo.LeftToRight(0, 3) = -5.0;
    this->CalibrationFolder = this->Dir.File("calib");
    std::filesystem::create_directory(this->CalibrationFolder);
    cal::WriteStereoCalibration(stereo, this->CalibrationFolder);
    std::filesystem::remove(this->CalibrationFolder + "/calib.stereo.yml");
    std::filesystem::rename(this->CalibrationFolder + "/calib.left.intrinsics.txt", this->CalibrationFolder + "/calib.left.intrinsic.txt");
    this->FramePath = this->Dir.File("frame.png");
    rec::WriteImage(rec::MakeImage(640, 480, 3, 30), this->FramePath);
  }

  // The overlay the logic draws for the view's current settings.
  rec::Image Expected(double opacity) const
  {
    vtkNew<vtkSlicerOverlayLogic> logic;
    vtkSlicerOverlayLogic::Options options;
    options.Overlay.Camera = this->Camera;
    options.Overlay.DrawLabels = false;
    options.Opacity = opacity;
    return logic->RenderOverlay(this->Scene, rec::ReadImage(this->FramePath, 3), Eigen::Matrix4d::Identity(), options)
      .Overlay.Picture;
  }

  mrmltest::TemporaryDirectory Dir;
  vtkNew<vtkMRMLScene> Scene;
  vtkMRMLLinearTransformNode* ModelToWorld = nullptr;
  vtkMRMLLinearTransformNode* CameraToWorld = nullptr;
  cal::CameraModel Camera;
  std::string CalibrationFolder;
  std::string FramePath;
  bool CanRender = false;
  std::string WhyNot;
};
} // namespace

TEST_F(OverlayView, ShowsTheLogicsPictureAndFollowsTheModelsTransform)
{
  if (!this->CanRender)
  {
    GTEST_SKIP() << this->WhyNot;
  }
  qSlicerOverlayView view;
  view.resize(900, 800);
  view.show();
  view.setMRMLScene(this->Scene);
  view.setDrawLabels(false);
  ASSERT_TRUE(view.loadFrame(QString::fromStdString(this->FramePath)));
  ASSERT_TRUE(view.loadCalibration(QString::fromStdString(this->CalibrationFolder), "left"));
  view.cameraPoseSelector()->setCurrentNode(this->CameraToWorld);
  ASSERT_TRUE(view.waitForUpdate(120000));
  ASSERT_TRUE(view.hasOverlay()) << view.messageText().toStdString();
  EXPECT_EQ(view.messageText(), QString());
  EXPECT_DOUBLE_EQ(view.opacity(), 0.5);

  // Pixel for pixel the module logic's picture.
  EXPECT_EQ(DifferingBytes(view.shownImage(), this->Expected(0.5)), 0);
  // Shown scaled to fit with its aspect kept.
  const QRectF shownAt = view.imageRectInWidget();
  EXPECT_NEAR(shownAt.width() / shownAt.height(), 640.0 / 480.0, 0.01);

  // The legend: the front target visible, the tumour inside the organ hidden.
  EXPECT_TRUE(view.legendText().contains("front (Targets): visible")) << view.legendText().toStdString();
  EXPECT_TRUE(view.legendText().contains("tumour (Tumour): hidden")) << view.legendText().toStdString();

  // The green marker's core sits where the camera model projects the target.
  const QRgb green = qRgb(0, 255, 0);
  int count = 0;
  Eigen::Vector2d centre = ColourCentroid(view.shownImage(), green, &count);
  ASSERT_GT(count, 20);
  Eigen::Vector2d projected = this->Camera.Project(Eigen::Vector3d(0.0, 0.0, 88.0));
  EXPECT_LT((centre - projected).norm(), 1.0) << centre.transpose() << " vs " << projected.transpose();
  const QImage before = view.shownImage();

  // Moving the model in the scene redraws the view (no call to the view).
  SetTranslation(this->ModelToWorld, 25.0, -18.0, 110.0);
  EXPECT_TRUE(view.isUpdatePending());
  ASSERT_TRUE(view.waitForUpdate(120000));
  EXPECT_FALSE(view.isUpdatePending());
  EXPECT_TRUE(view.hasOverlay()) << view.messageText().toStdString();
  EXPECT_NE(view.shownImage(), before);
  centre = ColourCentroid(view.shownImage(), green, &count);
  ASSERT_GT(count, 20);
  projected = this->Camera.Project(Eigen::Vector3d(25.0, -18.0, 98.0));
  EXPECT_LT((centre - projected).norm(), 1.0) << centre.transpose() << " vs " << projected.transpose();
  // Far from the centre the lens distortion matters: the pinhole position is off by more.
  const Eigen::Vector2d pinhole(330.0 + 800.0 * 25.0 / 98.0, 235.0 - 790.0 * 18.0 / 98.0);
  EXPECT_GT((pinhole - projected).norm(), 2.0);
  EXPECT_EQ(DifferingBytes(view.shownImage(), this->Expected(0.5)), 0);

  // The opacity slider's value is the logic's opacity.
  view.setOpacity(0.2);
  ASSERT_TRUE(view.waitForUpdate(120000));
  EXPECT_EQ(DifferingBytes(view.shownImage(), this->Expected(0.2)), 0);

  // Projected error: the targets as landmarks, picked 3 px right of their projections.
  auto* targets = vtkMRMLMarkupsFiducialNode::SafeDownCast(this->Scene->GetFirstNodeByName("Targets"));
  view.setLandmarkNode(targets);
  const Eigen::Vector2d picked = projected + Eigen::Vector2d(3.0, 0.0);
  view.setPickedPixels({ picked });
  ASSERT_TRUE(view.waitForUpdate(120000));
  const auto error = lapnav::projection::ComputeProjectedError(this->Camera, { Eigen::Vector3d(25.0, -18.0, 98.0) }, { picked });
  EXPECT_NEAR(view.projectedErrorRmsPixels(), 3.0, 1e-6);
  EXPECT_NEAR(view.projectedErrorRmsMillimetres(), error.RmsMillimetres, 1e-12);
  EXPECT_TRUE(view.projectedErrorText().contains("RMS 3.00 px")) << view.projectedErrorText().toStdString();
  // A count mismatch is named, not drawn as an error.
  view.setPickedPixels({ picked, picked });
  ASSERT_TRUE(view.waitForUpdate(120000));
  EXPECT_TRUE(std::isnan(view.projectedErrorRmsPixels()));
  EXPECT_TRUE(view.projectedErrorText().contains("landmark counts differ: 1 model landmarks, 2 picked pixels"))
    << view.projectedErrorText().toStdString();
  SaveScreenshot(view.grab().toImage(), this->Dir, "gui-ar-synthetic.png");
}

TEST_F(OverlayView, MissingCalibrationIsAClearMessage)
{
  qSlicerOverlayView view;
  view.resize(700, 600);
  view.show();
  view.setMRMLScene(this->Scene);
  ASSERT_TRUE(view.waitForUpdate(120000));
  EXPECT_TRUE(view.messageText().contains("No laparoscope frame")) << view.messageText().toStdString();
  EXPECT_TRUE(view.shownImage().isNull());
  ASSERT_TRUE(view.loadFrame(QString::fromStdString(this->FramePath)));
  view.setCameraPoseNode(this->CameraToWorld);
  ASSERT_TRUE(view.waitForUpdate(120000));
  EXPECT_FALSE(view.hasOverlay());
  EXPECT_TRUE(view.messageText().contains("No camera calibration")) << view.messageText().toStdString();
  // The frame is shown as recorded.
  ASSERT_FALSE(view.shownImage().isNull());
  EXPECT_EQ(view.shownImage().pixel(100, 100) & 0xffffff, qRgb(30, 30, 30) & 0xffffff);

  const std::string missing = this->Dir.File("no_such_folder");
  EXPECT_FALSE(view.loadCalibration(QString::fromStdString(missing)));
  ASSERT_TRUE(view.waitForUpdate(120000));
  EXPECT_FALSE(view.hasCalibration());
  EXPECT_TRUE(view.messageText().startsWith("Calibration not read:")) << view.messageText().toStdString();
  EXPECT_TRUE(view.messageText().contains("no_such_folder")) << view.messageText().toStdString();
  // A folder without calibration files.
  const std::string empty = this->Dir.File("empty");
  std::filesystem::create_directory(empty);
  EXPECT_FALSE(view.loadCalibration(QString::fromStdString(empty)));
  ASSERT_TRUE(view.waitForUpdate(120000));
  EXPECT_TRUE(view.messageText().startsWith("Calibration not read:")) << view.messageText().toStdString();
  EXPECT_FALSE(view.loadCalibration(QString::fromStdString(this->CalibrationFolder), "middle"));
  ASSERT_TRUE(view.waitForUpdate(120000));
  EXPECT_TRUE(view.messageText().contains("left or right")) << view.messageText().toStdString();
  // A frame that is not an image.
  mrmltest::WriteFile(this->Dir.File("frame.txt"), "not a picture");
  EXPECT_FALSE(view.loadFrame(QString::fromStdString(this->Dir.File("frame.txt"))));
  EXPECT_TRUE(view.messageText().startsWith("Frame not read:")) << view.messageText().toStdString();
  // A good calibration afterwards draws, or says why it cannot.
  ASSERT_TRUE(view.loadCalibration(QString::fromStdString(this->CalibrationFolder), "right"));
  ASSERT_TRUE(view.waitForUpdate(120000));
  if (this->CanRender)
  {
    EXPECT_TRUE(view.hasOverlay()) << view.messageText().toStdString();
  }
  else
  {
    EXPECT_FALSE(view.hasOverlay());
    EXPECT_TRUE(view.messageText().startsWith("Not drawn:")) << view.messageText().toStdString();
    EXPECT_TRUE(view.messageText().contains("display")) << view.messageText().toStdString();
  }
  // Without a camera pose, the message says so.
  view.setCameraPoseNode(nullptr);
  ASSERT_TRUE(view.waitForUpdate(120000));
  EXPECT_FALSE(view.hasOverlay());
  EXPECT_TRUE(view.messageText().contains("camera pose")) << view.messageText().toStdString();
}

TEST_F(OverlayView, EventLoopRunsWhileItDraws)
{
  if (!this->CanRender)
  {
    GTEST_SKIP() << this->WhyNot;
  }
  qSlicerOverlayView view;
  view.resize(700, 600);
  view.show();
  view.setMRMLScene(this->Scene);
  view.setCamera(this->Camera);
  view.setDrawLabels(false);
  view.setFrame(rec::MakeImage(640, 480, 3, 30));
  // The redraw starts rendering only after the GUI thread handled ten timer
  // ticks: with a blocked event loop it would fail.
  // Meanwhile a 3D view of the scene renders on the GUI thread at every tick
  // (as in the application, where both views show the scene).
  qMRMLThreeDView threeD;
  threeD.resize(300, 300);
  threeD.setMRMLScene(this->Scene);
  threeD.show();
  std::atomic<int> ticks{ 0 };
  QTimer timer;
  QObject::connect(&timer, &QTimer::timeout, [&] {
    threeD.renderWindow()->Render();
    ++ticks;
  });
  timer.start(10);
  view.setWorkerHook([&] {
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
  view.setCameraPoseNode(this->CameraToWorld);
  ASSERT_TRUE(view.waitForUpdate(120000));
  EXPECT_GE(ticks.load(), 10);
  ASSERT_TRUE(view.hasOverlay()) << view.messageText().toStdString();
  // Changes while a redraw runs are drawn after it: the last state wins.
  ticks = 0;
  SetTranslation(this->ModelToWorld, -20.0, 0.0, 100.0);
  QTimer::singleShot(0, [&] { SetTranslation(this->ModelToWorld, 20.0, 0.0, 100.0); });
  ASSERT_TRUE(view.waitForUpdate(120000));
  EXPECT_EQ(DifferingBytes(view.shownImage(), this->Expected(0.5)), 0);
}

TEST_F(OverlayView, StepsThroughAVideo)
{
  if (!this->CanRender)
  {
    GTEST_SKIP() << this->WhyNot;
  }
  // Four frames of different brightness; the model is drawn over each.
  std::vector<rec::Image> frames;
  for (int i = 0; i < 4; ++i)
  {
    frames.push_back(rec::MakeImage(640, 480, 3, static_cast<std::uint8_t>(20 + 40 * i)));
  }
  const std::vector<std::string> written = lapnav::projection::WriteVideo(frames, this->Dir.File("clip.avi"), 10.0);
  ASSERT_FALSE(written.empty());
  if (written.size() != 1)
  {
    GTEST_SKIP() << "no Motion-JPEG writer in this OpenCV: the clip was written as PNGs";
  }
  qSlicerOverlayView view;
  view.resize(700, 600);
  view.show();
  view.setMRMLScene(this->Scene);
  view.setDrawLabels(false);
  view.setCamera(this->Camera);
  view.setCameraPoseNode(this->CameraToWorld);
  ASSERT_TRUE(view.loadVideo(QString::fromStdString(written.front()))) << view.messageText().toStdString();
  EXPECT_EQ(view.frameCount(), 4);
  view.setFrameIndex(2);
  ASSERT_TRUE(view.waitForUpdate(120000));
  ASSERT_TRUE(view.hasOverlay()) << view.messageText().toStdString();
  EXPECT_EQ(view.frameIndex(), 2);
  // The logic's picture over the same decoded frame.
  const std::vector<rec::Image> decoded = lapnav::projection::ReadVideoFrames(written.front());
  ASSERT_EQ(decoded.size(), 4u);
  vtkNew<vtkSlicerOverlayLogic> logic;
  vtkSlicerOverlayLogic::Options options;
  options.Overlay.Camera = this->Camera;
  options.Overlay.DrawLabels = false;
  options.Opacity = 0.5;
  const auto expected = logic->RenderOverlay(this->Scene, decoded[2], Eigen::Matrix4d::Identity(), options);
  EXPECT_EQ(DifferingBytes(view.shownImage(), expected.Overlay.Picture), 0);
  // A corner far from the model is the frame as decoded (about 100 grey).
  EXPECT_NEAR(qGray(view.shownImage().pixel(5, 5)), 100, 4);
  view.setFrameIndex(99); // clamped to the last frame
  ASSERT_TRUE(view.waitForUpdate(120000));
  EXPECT_EQ(view.frameIndex(), 3);
  EXPECT_NEAR(qGray(view.shownImage().pixel(5, 5)), 140, 4);
  // A missing video is named and the frames stay.
  EXPECT_FALSE(view.loadVideo(QString::fromStdString(this->Dir.File("none.avi"))));
  EXPECT_TRUE(view.messageText().contains("none.avi")) << view.messageText().toStdString();
  EXPECT_EQ(view.frameCount(), 4);
}

// The real chessboard (the Overlay page's check): the board model and its
// corners over the undistorted left frame, with the detected corners as
// picked landmarks.
TEST(OverlayViewChessboard, BoardOverTheLeftFrameWithItsProjectedError)
{
  LAPNAV_REQUIRE_SHARED_DATA(board, "sksvtk_stereo_chessboard_1095");
  std::string why;
  if (!lapnav::pictures::OffScreenRenderingAvailable(&why))
  {
    GTEST_SKIP() << why;
  }
  mrmltest::TemporaryDirectory dir;
  vtkNew<vtkMRMLScene> scene;
  vtkNew<vtkMRMLModelNode> model;
  vtkNew<vtkMRMLModelStorageNode> storage;
  storage->SetFileName(board + "/chessboard_14_10_3.vtk");
  ASSERT_TRUE(storage->ReadData(model)) << storage->GetErrorMessage();
  model->SetName("chessboard");
  scene->AddNode(model);
  model->CreateDefaultDisplayNodes();
  model->GetDisplayNode()->SetColor(0.2, 0.6, 1.0);
  // The corners (LPS in the file) as fiducials in RAS.
  auto* corners = vtkMRMLMarkupsFiducialNode::SafeDownCast(scene->AddNewNodeByClass("vtkMRMLMarkupsFiducialNode", "Corner fiducials"));
  const Eigen::MatrixXd rows = cal::ReadMatrixText(board + "/chessboard_14_10_3_no_ID.txt");
  for (Eigen::Index i = 0; i < rows.rows(); ++i)
  {
    const double p[3] = { -rows(i, 0), -rows(i, 1), rows(i, 2) };
    corners->AddControlPoint(p, "C" + std::to_string(i));
  }
  corners->CreateDefaultDisplayNodes();
  corners->GetDisplayNode()->SetColor(1.0, 1.0, 0.0);
  // CameraToWorld = diag(-1, -1, 1) * inverse(BoardToCamera).
  const Eigen::Matrix4d boardToCamera = cal::ReadMatrixText(board + "/left-1095.extrinsic.txt");
  Eigen::Matrix4d flip = Eigen::Matrix4d::Identity();
  flip(0, 0) = flip(1, 1) = -1.0;
  const Eigen::Matrix4d cameraToWorld = flip * boardToCamera.inverse();
  auto* pose = vtkMRMLLinearTransformNode::SafeDownCast(scene->AddNewNodeByClass("vtkMRMLLinearTransformNode", "CameraToWorld"));
  vtkNew<vtkMatrix4x4> m;
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j)
      m->SetElement(i, j, cameraToWorld(i, j));
  pose->SetMatrixTransformToParent(m);

  qSlicerOverlayView view;
  view.resize(1000, 760);
  view.show();
  view.setMRMLScene(scene);
  view.setDrawLabels(false);
  view.setFrameUndistorted(true);
  view.setOpacity(0.45);
  ASSERT_TRUE(view.loadFrame(QString::fromStdString(board + "/left-1095-undistorted.png")));
  ASSERT_TRUE(view.loadCalibration(QString::fromStdString(board), "left"));
  view.setCameraPoseNode(pose);
  view.setLandmarkNode(corners);
  ASSERT_TRUE(view.loadPickedPixels(QString::fromStdString(board + "/left-1095-undistorted.png.points.txt")));
  ASSERT_TRUE(view.waitForUpdate(120000));
  ASSERT_TRUE(view.hasOverlay()) << view.messageText().toStdString();
  ASSERT_EQ(view.markerCount(), 140);
  EXPECT_EQ(view.legendText(), QString("140 markers: 140 visible, 0 hidden, 0 outside the image"));

  // The logic's picture, pixel for pixel.
  const cal::CameraModel camera = cal::ReadStereoCalibration(board).Left;
  vtkNew<vtkSlicerOverlayLogic> logic;
  vtkSlicerOverlayLogic::Options options;
  options.Overlay.Camera = camera;
  options.Overlay.ApplyDistortion = false;
  options.Overlay.DrawLabels = false;
  options.Opacity = 0.45;
  const auto expected = logic->RenderOverlay(scene, rec::ReadImage(board + "/left-1095-undistorted.png", 3), cameraToWorld, options);
  EXPECT_EQ(DifferingBytes(view.shownImage(), expected.Overlay.Picture), 0);

  // The projected error against the detected corners: the Overlay page's 0.6 px.
  const Eigen::Matrix4d worldToCamera = cameraToWorld.inverse();
  std::vector<Eigen::Vector3d> inCamera;
  std::vector<Eigen::Vector2d> picked;
  const Eigen::MatrixXd detected = cal::ReadMatrixText(board + "/left-1095-undistorted.png.points.txt");
  for (Eigen::Index i = 0; i < rows.rows(); ++i)
  {
    inCamera.push_back(worldToCamera.topLeftCorner<3, 3>() * Eigen::Vector3d(-rows(i, 0), -rows(i, 1), rows(i, 2)) +
      worldToCamera.topRightCorner<3, 1>());
    picked.emplace_back(detected(i, 0), detected(i, 1));
  }
  const auto error = lapnav::projection::ComputeProjectedError(camera, inCamera, picked);
  EXPECT_NEAR(view.projectedErrorRmsPixels(), error.RmsPixels, 1e-9);
  // Reported, not asserted: one redraw of the 1920x1080 frame on the GUI thread.
  QElapsedTimer clock;
  clock.start();
  view.updateNow();
  std::printf("chessboard: one redraw %lld ms\n", static_cast<long long>(clock.elapsed()));
  EXPECT_NEAR(view.projectedErrorRmsPixels(), 0.605, 0.01);
  EXPECT_TRUE(view.projectedErrorText().contains(QString("RMS %1 px").arg(error.RmsPixels, 0, 'f', 2)))
    << view.projectedErrorText().toStdString();
  std::printf("chessboard: projected error RMS %.3f px, %.3f mm; maximum %.3f px, %.3f mm\n", error.RmsPixels,
    error.RmsMillimetres, error.MaximumPixels, error.MaximumMillimetres);
  SaveScreenshot(view.grab().toImage(), dir, "gui-ar.png");
}
