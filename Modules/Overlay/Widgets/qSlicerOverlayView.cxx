#include "qSlicerOverlayView.h"

#include "qLapNavTaskRunner.h"
#include "qMRMLNodeComboBox.h"
#include "qMRMLObservations.h"
#include "vtkSlicerOverlayLogic.h"

#include "CameraModel.h"
#include "ImageIO.h"
#include "Overlay.h"
#include "ProjectedError.h"

#include "vtkMRMLLinearTransformNode.h"
#include "vtkMRMLMarkupsNode.h"
#include "vtkMRMLNode.h"
#include "vtkMRMLScene.h"
#include "vtkMRMLTransformableNode.h"

#include <QCheckBox>
#include <QCoreApplication>
#include <QElapsedTimer>
#include <QComboBox>
#include <QFileDialog>
#include <QFileInfo>
#include <QGridLayout>
#include <QHBoxLayout>
#include <QLabel>
#include <QPainter>
#include <QPushButton>
#include <QSlider>
#include <QSpinBox>
#include <QTimer>
#include <QVBoxLayout>

#include <Eigen/LU>

#include <vtkCommand.h>
#include <vtkMatrix4x4.h>
#include <vtkNew.h>
#include <vtkSmartPointer.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <functional>
#include <limits>
#include <memory>
#include <stdexcept>

namespace cal = lapnav::calibration;
namespace prj = lapnav::projection;
namespace rec = lapnav::reconstruction;

namespace
{
const double NaN = std::numeric_limits<double>::quiet_NaN();

QImage ToQImage(const rec::Image& image)
{
  if (image.Empty())
  {
    return QImage();
  }
  QImage out(image.Width, image.Height, QImage::Format_RGB888);
  for (int y = 0; y < image.Height; ++y)
  {
    const std::uint8_t* in = image.Row(y);
    uchar* line = out.scanLine(y);
    for (int x = 0; x < image.Width; ++x)
    {
      for (int c = 0; c < 3; ++c)
      {
        line[3 * x + c] = in[x * image.Channels + (image.Channels == 3 ? c : 0)];
      }
    }
  }
  return out;
}

// The picture scaled to fit, aspect kept, and the message over it.
class OverlayCanvas : public QWidget
{
public:
  explicit OverlayCanvas(QWidget* parent) : QWidget(parent)
  {
    this->setMinimumSize(240, 180);
    this->setSizePolicy(QSizePolicy::Expanding, QSizePolicy::Expanding);
  }
  QImage Picture;
  QString Message;

  QRectF Target() const
  {
    if (this->Picture.isNull())
    {
      return QRectF();
    }
    const double scale = std::min(static_cast<double>(this->width()) / this->Picture.width(),
      static_cast<double>(this->height()) / this->Picture.height());
    const QSizeF size(this->Picture.width() * scale, this->Picture.height() * scale);
    return QRectF(QPointF((this->width() - size.width()) / 2, (this->height() - size.height()) / 2), size);
  }

protected:
  void paintEvent(QPaintEvent*) override
  {
    QPainter painter(this);
    painter.fillRect(this->rect(), Qt::black);
    if (!this->Picture.isNull())
    {
      painter.setRenderHint(QPainter::SmoothPixmapTransform, true);
      painter.drawImage(this->Target(), this->Picture);
    }
    if (!this->Message.isEmpty())
    {
      const QRect box = this->rect().adjusted(12, 12, -12, -12);
      QFont font = painter.font();
      font.setPointSizeF(font.pointSizeF() * 1.2);
      painter.setFont(font);
      const QRect text = painter.boundingRect(box, Qt::AlignCenter | Qt::TextWordWrap, this->Message);
      painter.fillRect(text.adjusted(-8, -6, 8, 6), QColor(0, 0, 0, 190));
      painter.setPen(QColor(255, 210, 60));
      painter.drawText(box, Qt::AlignCenter | Qt::TextWordWrap, this->Message);
    }
  }
};
} // namespace

struct qSlicerOverlayView::Private
{
  qSlicerOverlayView* Q = nullptr;
  vtkNew<vtkSlicerOverlayLogic> Logic;
  vtkSmartPointer<vtkMRMLScene> Scene;
  qMRMLObservations Observations{ &Private::OnSceneEvent, this };

  std::vector<rec::Image> Frames;
  int FrameIndex = 0;
  QString FrameName;
  bool HasCamera = false;
  cal::CameraModel Camera;
  QString CalibrationName;
  QString CalibrationError;
  double Opacity = 0.5;
  bool Undistorted = false;
  bool DrawLabels = true;
  std::vector<Eigen::Vector2d> Picked;
  QString PickedError;

  bool HasOverlay = false;
  vtkSlicerOverlayLogic::Result Last;
  bool HasError = false;
  prj::ProjectedErrorResult Error;
  bool Pending = false;   ///< a redraw is queued for the event loop
  bool Rendering = false; ///< a redraw runs on the worker thread
  bool Dirty = false;     ///< something changed while it ran
  qLapNavTaskRunner* Runner = nullptr;
  std::function<void()> WorkerHook;

  OverlayCanvas* Canvas = nullptr;
  qMRMLNodeComboBox* Pose = nullptr;
  qMRMLNodeComboBox* Landmarks = nullptr;
  QComboBox* Side = nullptr;
  QSlider* OpacitySlider = nullptr;
  QLabel* OpacityText = nullptr;
  QCheckBox* UndistortedBox = nullptr;
  QCheckBox* LabelsBox = nullptr;
  QSlider* FrameSlider = nullptr;
  QLabel* FrameText = nullptr;
  QLabel* Sources = nullptr;
  QLabel* Legend = nullptr;
  QLabel* ErrorLine = nullptr;
  QString LegendPlain;

  static void OnSceneEvent(vtkObject*, unsigned long event, void* clientData, void*)
  {
    auto* self = static_cast<Private*>(clientData);
    if (event == vtkMRMLScene::NodeAddedEvent || event == vtkMRMLScene::NodeRemovedEvent ||
      event == vtkMRMLScene::EndImportEvent || event == vtkMRMLScene::EndCloseEvent)
    {
      // The node list changed: observe the new set (after this callback returns).
      QTimer::singleShot(0, self->Q, [self] { self->Observe(); });
    }
    self->Schedule();
  }

  void Observe()
  {
    this->Observations.RemoveAll();
    if (!this->Scene)
    {
      return;
    }
    this->Observations.ObserveSceneContent(this->Scene);
    for (int n = 0; n < this->Scene->GetNumberOfNodes(); ++n)
    {
      vtkMRMLNode* node = this->Scene->GetNthNode(n);
      // Models, markups, transforms and their display nodes decide the picture.
      this->Observations.Observe(node, vtkCommand::ModifiedEvent);
      if (vtkMRMLTransformableNode::SafeDownCast(node))
      {
        this->Observations.Observe(node, vtkMRMLTransformableNode::TransformModifiedEvent);
      }
    }
  }

  void Schedule()
  {
    if (this->Pending)
    {
      return;
    }
    this->Pending = true;
    QTimer::singleShot(0, this->Q, [this] {
      if (this->Pending)
      {
        this->Redraw();
      }
    });
  }

  const rec::Image* CurrentFrame() const
  {
    return this->Frames.empty() ? nullptr : &this->Frames[static_cast<size_t>(this->FrameIndex)];
  }

  void ShowFrameOnly(const QString& message)
  {
    const rec::Image* frame = this->CurrentFrame();
    this->Canvas->Picture = frame ? ToQImage(*frame) : QImage();
    this->Canvas->Message = message;
    this->HasOverlay = false;
    this->Last = vtkSlicerOverlayLogic::Result();
    this->HasError = false;
    this->Legend->clear();
    this->LegendPlain.clear();
    this->ErrorLine->setText(this->PickedError);
  }

  void Redraw(bool synchronous = false)
  {
    this->Pending = false;
    if (this->Rendering)
    {
      if (!synchronous)
      {
        // Drawn again with the newest state once the running redraw is in.
        this->Dirty = true;
        return;
      }
      this->Runner->waitForFinished(120000);
    }
    const rec::Image* frame = this->CurrentFrame();
    auto* pose = vtkMRMLTransformNode::SafeDownCast(this->Pose->currentNode());
    if (!frame)
    {
      this->ShowFrameOnly(tr("No laparoscope frame: open a frame (PNG) or a video."));
    }
    else if (!this->HasCamera)
    {
      this->ShowFrameOnly(this->CalibrationError.isEmpty() ?
          tr("No camera calibration: open a calibration folder (calib.left.intrinsic.txt, calib.left.distortion.txt, "
             "...) or an OpenCV YAML file.") :
          this->CalibrationError);
    }
    else if (!this->Scene)
    {
      this->ShowFrameOnly(tr("No scene."));
    }
    else if (!pose)
    {
      this->ShowFrameOnly(tr("Choose the camera pose (CameraToWorld transform)."));
    }
    else
    {
      this->Render(*frame, pose, synchronous);
      return;
    }
    this->Finish();
  }

  // A copy of what the logic reads (transforms, models, markups and their
  // display nodes, with their IDs so references resolve), for the worker
  // thread: the scene itself is never touched off the GUI thread.
  vtkSmartPointer<vtkMRMLScene> Snapshot() const
  {
    auto snapshot = vtkSmartPointer<vtkMRMLScene>::New();
    for (int n = 0; n < this->Scene->GetNumberOfNodes(); ++n)
    {
      vtkMRMLNode* node = this->Scene->GetNthNode(n);
      if (!node->IsA("vtkMRMLTransformNode") && !node->IsA("vtkMRMLModelNode") && !node->IsA("vtkMRMLMarkupsNode") &&
        !node->IsA("vtkMRMLDisplayNode"))
      {
        continue;
      }
      vtkSmartPointer<vtkMRMLNode> copy;
      copy.TakeReference(node->CreateNodeInstance());
      copy->Copy(node);
      copy->SetID(node->GetID());
      snapshot->AddNode(copy);
    }
    return snapshot;
  }

  void Render(const rec::Image& frame, vtkMRMLTransformNode* pose, bool synchronous)
  {
    vtkNew<vtkMatrix4x4> m;
    pose->GetMatrixTransformToWorld(m);
    Eigen::Matrix4d cameraToWorld;
    for (int i = 0; i < 4; ++i)
      for (int j = 0; j < 4; ++j)
        cameraToWorld(i, j) = m->GetElement(i, j);
    vtkSlicerOverlayLogic::Options options;
    options.Overlay.Camera = this->Camera;
    options.Overlay.ApplyDistortion = !this->Undistorted;
    options.Overlay.DrawLabels = this->DrawLabels;
    options.Opacity = this->Opacity;
    // The landmarks (world RAS) in camera coordinates, as they are now.
    auto landmarks = std::make_shared<std::vector<Eigen::Vector3d>>();
    bool haveLandmarks = false;
    if (auto* node = vtkMRMLMarkupsNode::SafeDownCast(this->Landmarks->currentNode()))
    {
      haveLandmarks = true;
      const Eigen::Matrix4d worldToCamera = cameraToWorld.inverse();
      for (int i = 0; i < node->GetNumberOfControlPoints(); ++i)
      {
        double p[3];
        node->GetNthControlPointPositionWorld(i, p);
        landmarks->push_back(worldToCamera.topLeftCorner<3, 3>() * Eigen::Vector3d(p[0], p[1], p[2]) +
          worldToCamera.topRightCorner<3, 1>());
      }
    }
    auto result = std::make_shared<vtkSlicerOverlayLogic::Result>();
    vtkSmartPointer<vtkMRMLScene> snapshot = this->Snapshot();
    const rec::Image frameCopy = frame;
    std::function<void()> hook = synchronous ? std::function<void()>() : this->WorkerHook;
    auto work = [=](const std::function<void(double, const QString&)>& report) {
      if (hook)
      {
        hook();
      }
      vtkNew<vtkSlicerOverlayLogic> logic;
      report(0.0, "overlay");
      *result = logic->RenderOverlay(snapshot, frameCopy, cameraToWorld, options);
      report(1.0, "overlay");
    };
    auto done = [this, result, landmarks, haveLandmarks](const QString& error) {
      this->Rendering = false;
      if (error.isEmpty())
      {
        this->Apply(std::move(*result), haveLandmarks ? landmarks.get() : nullptr);
      }
      else
      {
        this->ShowFrameOnly(tr("Not drawn: %1").arg(error));
      }
      this->Finish();
    };
    if (synchronous)
    {
      QString error;
      try
      {
        work([](double, const QString&) {});
      }
      catch (const std::exception& e)
      {
        error = QString::fromLocal8Bit(e.what());
      }
      done(error);
      return;
    }
    this->Rendering = true;
    if (!this->Runner->start(tr("AR overlay"), work, done))
    {
      this->Rendering = false;
      this->Dirty = true;
    }
  }

  void Finish()
  {
    this->UpdateLabels();
    this->Canvas->update();
    emit this->Q->overlayUpdated();
    if (this->Dirty)
    {
      this->Dirty = false;
      this->Schedule();
    }
  }

  void Apply(vtkSlicerOverlayLogic::Result&& drawn, const std::vector<Eigen::Vector3d>* landmarksInCamera)
  {
    this->Last = std::move(drawn);
    this->HasOverlay = true;
    this->Canvas->Picture = ToQImage(this->Last.Overlay.Picture);
    this->Canvas->Message.clear();

    // Legend: one line per marker, filled for visible, hollow for hidden; for
    // many markers (a chessboard's corners) a count and the hidden ones.
    QStringList rich, plain;
    const std::size_t listed = 8;
    const bool summarise = this->Last.Markers.size() > listed;
    if (summarise)
    {
      int visible = 0, hidden = 0, outside = 0;
      for (const vtkSlicerOverlayLogic::MarkerReport& marker : this->Last.Markers)
      {
        outside += !marker.State.InImage;
        visible += marker.State.InImage && marker.State.Visible;
        hidden += marker.State.InImage && !marker.State.Visible;
      }
      const QString line = tr("%1 markers: %2 visible, %3 hidden, %4 outside the image")
                             .arg(this->Last.Markers.size()).arg(visible).arg(hidden).arg(outside);
      plain << line;
      rich << line.toHtmlEscaped();
    }
    std::size_t shown = 0;
    for (const vtkSlicerOverlayLogic::MarkerReport& marker : this->Last.Markers)
    {
      if (summarise && (marker.State.Visible || shown >= listed - 2))
      {
        continue;
      }
      ++shown;
      const QString state = !marker.State.InImage ? tr("outside the image") :
                                                    (marker.State.Visible ? tr("visible") : tr("hidden"));
      const QString line = QString("%1 (%2): %3")
                             .arg(QString::fromStdString(marker.Label), QString::fromStdString(marker.NodeName), state);
      plain << line;
      const QString symbol = marker.Fiducial ? QString("&#10010;") : (marker.State.Visible ? QString("&#9679;") : QString("&#9675;"));
      rich << QString("<span style='color:%1'>%2</span> %3")
                .arg(marker.State.Visible ? "#1a8f1a" : "#b05000", symbol, line.toHtmlEscaped());
    }
    this->LegendPlain = plain.join('\n');
    this->Legend->setText(rich.join("<br>"));

    // Projected error: the landmarks (world RAS) in camera coordinates against the picked pixels.
    this->HasError = false;
    QString errorText = this->PickedError;
    if (landmarksInCamera && !this->Picked.empty())
    {
      const std::vector<Eigen::Vector3d>& inCamera = *landmarksInCamera;
      try
      {
        if (inCamera.size() != this->Picked.size())
        {
          throw std::invalid_argument("landmark counts differ: " + std::to_string(inCamera.size()) +
            " model landmarks, " + std::to_string(this->Picked.size()) + " picked pixels");
        }
        this->Error = prj::ComputeProjectedError(this->Camera, inCamera, this->Picked);
        this->HasError = true;
        errorText = tr("Projected error of %1 landmarks: RMS %2 px, %3 mm; maximum %4 px, %5 mm")
                      .arg(inCamera.size())
                      .arg(this->Error.RmsPixels, 0, 'f', 2)
                      .arg(this->Error.RmsMillimetres, 0, 'f', 2)
                      .arg(this->Error.MaximumPixels, 0, 'f', 2)
                      .arg(this->Error.MaximumMillimetres, 0, 'f', 2);
      }
      catch (const std::exception& e)
      {
        errorText = tr("No projected error: %1").arg(QString::fromLocal8Bit(e.what()));
      }
    }
    this->ErrorLine->setText(errorText);
  }

  void UpdateLabels()
  {
    this->FrameSlider->setEnabled(this->Frames.size() > 1);
    this->FrameText->setText(this->Frames.empty() ? tr("no frame") :
        tr("%1  frame %2 / %3").arg(this->FrameName).arg(this->FrameIndex + 1).arg(this->Frames.size()));
    this->Sources->setText(this->HasCamera ?
        tr("Camera: %1 (fx %2, fy %3 px%4)")
          .arg(this->CalibrationName)
          .arg(this->Camera.Intrinsics(0, 0), 0, 'f', 1)
          .arg(this->Camera.Intrinsics(1, 1), 0, 'f', 1)
          .arg(this->Camera.Distortion.empty() ? tr(", no distortion") : QString()) :
        tr("Camera: none"));
  }

  static QString tr(const char* text) { return qSlicerOverlayView::tr(text); }
};

qSlicerOverlayView::qSlicerOverlayView(QWidget* parent) : QWidget(parent), d(new Private)
{
  d->Q = this;
  // The view's own runner: redraws never wait for, or block, the application's long tasks.
  d->Runner = new qLapNavTaskRunner(this);
  auto* layout = new QVBoxLayout(this);
  auto* grid = new QGridLayout;
  auto* openFrame = new QPushButton(tr("Frame..."), this);
  auto* openVideo = new QPushButton(tr("Video..."), this);
  auto* openCalibration = new QPushButton(tr("Calibration..."), this);
  d->Side = new QComboBox(this);
  d->Side->addItems({ "left", "right" });
  d->Side->setToolTip(tr("Camera of a stereo calibration"));
  d->Pose = new qMRMLNodeComboBox(this);
  d->Pose->setNodeTypes({ "vtkMRMLLinearTransformNode" });
  d->Pose->setNoneEnabled(true);
  d->Pose->setToolTip(tr("CameraToWorld: the camera in OpenCV axes (x right, y down, z forward, mm)"));
  d->OpacitySlider = new QSlider(Qt::Horizontal, this);
  d->OpacitySlider->setRange(0, 100);
  d->OpacitySlider->setValue(50);
  // A redraw of an HD frame takes a second or more: redraw on release, not per step.
  d->OpacitySlider->setTracking(false);
  d->OpacityText = new QLabel("0.50", this);
  d->UndistortedBox = new QCheckBox(tr("frame undistorted"), this);
  d->LabelsBox = new QCheckBox(tr("labels"), this);
  d->LabelsBox->setChecked(true);
  d->Landmarks = new qMRMLNodeComboBox(this);
  d->Landmarks->setNodeTypes({ "vtkMRMLMarkupsFiducialNode" });
  d->Landmarks->setNoneEnabled(true);
  auto* openPicked = new QPushButton(tr("Picked pixels..."), this);

  grid->addWidget(openFrame, 0, 0);
  grid->addWidget(openVideo, 0, 1);
  grid->addWidget(openCalibration, 0, 2);
  grid->addWidget(d->Side, 0, 3);
  grid->addWidget(new QLabel(tr("Camera pose:"), this), 0, 4);
  grid->addWidget(d->Pose, 0, 5);
  grid->addWidget(new QLabel(tr("Opacity:"), this), 1, 0);
  grid->addWidget(d->OpacitySlider, 1, 1, 1, 2);
  grid->addWidget(d->OpacityText, 1, 3);
  grid->addWidget(new QLabel(tr("Landmarks:"), this), 1, 4);
  grid->addWidget(d->Landmarks, 1, 5);
  grid->addWidget(d->UndistortedBox, 2, 0, 1, 2);
  grid->addWidget(d->LabelsBox, 2, 2);
  grid->addWidget(openPicked, 2, 5);
  grid->setColumnStretch(5, 1);
  layout->addLayout(grid);

  d->Canvas = new OverlayCanvas(this);
  layout->addWidget(d->Canvas, 1);
  auto* frameRow = new QHBoxLayout;
  d->FrameSlider = new QSlider(Qt::Horizontal, this);
  d->FrameSlider->setRange(0, 0);
  d->FrameSlider->setTracking(false);
  d->FrameText = new QLabel(this);
  frameRow->addWidget(d->FrameSlider, 1);
  frameRow->addWidget(d->FrameText);
  layout->addLayout(frameRow);
  d->Sources = new QLabel(this);
  layout->addWidget(d->Sources);
  d->Legend = new QLabel(this);
  d->Legend->setTextFormat(Qt::RichText);
  d->Legend->setWordWrap(true);
  layout->addWidget(d->Legend);
  d->ErrorLine = new QLabel(this);
  d->ErrorLine->setWordWrap(true);
  d->ErrorLine->setTextInteractionFlags(Qt::TextSelectableByMouse);
  layout->addWidget(d->ErrorLine);
  d->UpdateLabels();

  connect(openFrame, &QPushButton::clicked, this, &qSlicerOverlayView::browseFrame);
  connect(openVideo, &QPushButton::clicked, this, &qSlicerOverlayView::browseVideo);
  connect(openCalibration, &QPushButton::clicked, this, &qSlicerOverlayView::browseCalibration);
  connect(openPicked, &QPushButton::clicked, this, &qSlicerOverlayView::browsePickedPixels);
  connect(d->Pose, &qMRMLNodeComboBox::currentNodeChanged, this, [this](vtkMRMLNode*) { d->Schedule(); });
  connect(d->Landmarks, &qMRMLNodeComboBox::currentNodeChanged, this, [this](vtkMRMLNode*) { d->Schedule(); });
  connect(d->OpacitySlider, &QSlider::valueChanged, this, [this](int v) { this->setOpacity(v / 100.0); });
  connect(d->UndistortedBox, &QCheckBox::toggled, this, &qSlicerOverlayView::setFrameUndistorted);
  connect(d->LabelsBox, &QCheckBox::toggled, this, &qSlicerOverlayView::setDrawLabels);
  connect(d->FrameSlider, &QSlider::valueChanged, this, &qSlicerOverlayView::setFrameIndex);
  d->Schedule();
}

qSlicerOverlayView::~qSlicerOverlayView()
{
  // A running redraw hands its result to `d`: let it finish first.
  if (d->Rendering)
  {
    d->Runner->waitForFinished(120000);
  }
  d->Observations.RemoveAll();
}

vtkSlicerOverlayLogic* qSlicerOverlayView::logic() const { return d->Logic; }
vtkMRMLScene* qSlicerOverlayView::mrmlScene() const { return d->Scene; }
qMRMLNodeComboBox* qSlicerOverlayView::cameraPoseSelector() const { return d->Pose; }
qMRMLNodeComboBox* qSlicerOverlayView::landmarkSelector() const { return d->Landmarks; }
QImage qSlicerOverlayView::shownImage() const { return d->Canvas->Picture; }

QRectF qSlicerOverlayView::imageRectInWidget() const
{
  const QRectF r = d->Canvas->Target();
  return r.translated(d->Canvas->pos());
}

QString qSlicerOverlayView::messageText() const { return d->Canvas->Message; }
QString qSlicerOverlayView::legendText() const { return d->LegendPlain; }
QString qSlicerOverlayView::projectedErrorText() const { return d->ErrorLine->text(); }
bool qSlicerOverlayView::hasOverlay() const { return d->HasOverlay; }
int qSlicerOverlayView::markerCount() const { return static_cast<int>(d->Last.Markers.size()); }

Eigen::Vector2d qSlicerOverlayView::markerPixel(int index) const
{
  return index >= 0 && index < this->markerCount() ? d->Last.Markers[static_cast<size_t>(index)].State.Pixel :
                                                     Eigen::Vector2d(NaN, NaN);
}

bool qSlicerOverlayView::markerVisible(int index) const
{
  return index >= 0 && index < this->markerCount() && d->Last.Markers[static_cast<size_t>(index)].State.Visible;
}

double qSlicerOverlayView::projectedErrorRmsPixels() const { return d->HasError ? d->Error.RmsPixels : NaN; }
double qSlicerOverlayView::projectedErrorRmsMillimetres() const { return d->HasError ? d->Error.RmsMillimetres : NaN; }
bool qSlicerOverlayView::hasCalibration() const { return d->HasCamera; }
int qSlicerOverlayView::frameCount() const { return static_cast<int>(d->Frames.size()); }
int qSlicerOverlayView::frameIndex() const { return d->FrameIndex; }
double qSlicerOverlayView::opacity() const { return d->Opacity; }
bool qSlicerOverlayView::isUpdatePending() const { return d->Pending || d->Rendering || d->Dirty; }

bool qSlicerOverlayView::waitForUpdate(int milliseconds)
{
  QElapsedTimer clock;
  clock.start();
  while (this->isUpdatePending())
  {
    if (clock.elapsed() > milliseconds)
    {
      return false;
    }
    QCoreApplication::processEvents(QEventLoop::AllEvents, 20);
    if (d->Rendering)
    {
      d->Runner->waitForFinished(std::max<int>(1, milliseconds - static_cast<int>(clock.elapsed())));
    }
  }
  return true;
}

void qSlicerOverlayView::setWorkerHook(std::function<void()> hook)
{
  d->WorkerHook = std::move(hook);
}

void qSlicerOverlayView::setMRMLScene(vtkMRMLScene* scene)
{
  d->Scene = scene;
  d->Pose->setMRMLScene(scene);
  d->Landmarks->setMRMLScene(scene);
  d->Observe();
  d->Schedule();
}

bool qSlicerOverlayView::loadFrame(const QString& path)
{
  try
  {
    rec::Image frame = rec::ReadImage(path.toStdString(), 3);
    d->Frames.clear();
    d->Frames.push_back(std::move(frame));
  }
  catch (const std::exception& e)
  {
    d->Canvas->Message = tr("Frame not read: %1").arg(QString::fromLocal8Bit(e.what()));
    d->Canvas->update();
    return false;
  }
  d->FrameName = QFileInfo(path).fileName();
  d->FrameIndex = 0;
  const QSignalBlocker blocker(d->FrameSlider);
  d->FrameSlider->setRange(0, 0);
  d->Schedule();
  return true;
}

bool qSlicerOverlayView::loadVideo(const QString& path, int maxFrames)
{
  std::vector<rec::Image> frames;
  try
  {
    frames = prj::ReadVideoFrames(path.toStdString(), std::max(1, maxFrames));
    if (frames.empty())
    {
      throw std::runtime_error("no frame in '" + path.toStdString() + "'");
    }
  }
  catch (const std::exception& e)
  {
    d->Canvas->Message = tr("Video not read: %1").arg(QString::fromLocal8Bit(e.what()));
    d->Canvas->update();
    return false;
  }
  d->Frames = std::move(frames);
  d->FrameName = QFileInfo(path).fileName();
  d->FrameIndex = 0;
  const QSignalBlocker blocker(d->FrameSlider);
  d->FrameSlider->setRange(0, static_cast<int>(d->Frames.size()) - 1);
  d->FrameSlider->setValue(0);
  d->Schedule();
  return true;
}

void qSlicerOverlayView::setFrame(const rec::Image& frame)
{
  d->Frames = { frame };
  d->FrameName = tr("frame");
  d->FrameIndex = 0;
  const QSignalBlocker blocker(d->FrameSlider);
  d->FrameSlider->setRange(0, 0);
  d->Schedule();
}

void qSlicerOverlayView::setFrameIndex(int index)
{
  if (d->Frames.empty())
  {
    return;
  }
  d->FrameIndex = std::clamp(index, 0, static_cast<int>(d->Frames.size()) - 1);
  const QSignalBlocker blocker(d->FrameSlider);
  d->FrameSlider->setValue(d->FrameIndex);
  d->Schedule();
}

bool qSlicerOverlayView::loadCalibration(const QString& folderOrFile, const QString& side)
{
  const std::string path = folderOrFile.toStdString();
  try
  {
    if (side != "left" && side != "right")
    {
      throw std::invalid_argument("camera side must be left or right, not '" + side.toStdString() + "'");
    }
    if (!std::filesystem::exists(path))
    {
      throw std::runtime_error("'" + path + "' does not exist");
    }
    cal::CameraModel camera;
    if (std::filesystem::is_directory(path))
    {
      const cal::StereoCalibration stereo = cal::ReadStereoCalibration(path);
      camera = side == "left" ? stereo.Left : stereo.Right;
    }
    else
    {
      camera = cal::ReadCameraModel(path);
    }
    camera.Validate();
    d->Camera = camera;
    d->HasCamera = true;
    d->CalibrationError.clear();
    d->CalibrationName = QFileInfo(folderOrFile).fileName() + (std::filesystem::is_directory(path) ? " " + side : QString());
    const QSignalBlocker blocker(d->Side);
    d->Side->setCurrentText(side);
  }
  catch (const std::exception& e)
  {
    d->HasCamera = false;
    d->CalibrationError = tr("Calibration not read: %1").arg(QString::fromLocal8Bit(e.what()));
  }
  d->Schedule();
  return d->HasCamera;
}

void qSlicerOverlayView::setCamera(const cal::CameraModel& camera)
{
  try
  {
    camera.Validate();
    d->Camera = camera;
    d->HasCamera = true;
    d->CalibrationError.clear();
    d->CalibrationName = tr("given");
  }
  catch (const std::exception& e)
  {
    d->HasCamera = false;
    d->CalibrationError = tr("Calibration refused: %1").arg(QString::fromLocal8Bit(e.what()));
  }
  d->Schedule();
}

void qSlicerOverlayView::setCameraPoseNode(vtkMRMLNode* cameraToWorld)
{
  d->Pose->setCurrentNode(cameraToWorld);
  d->Schedule();
}

void qSlicerOverlayView::setOpacity(double opacity)
{
  if (!std::isfinite(opacity))
  {
    return;
  }
  d->Opacity = std::clamp(opacity, 0.0, 1.0);
  d->OpacityText->setText(QString::number(d->Opacity, 'f', 2));
  const QSignalBlocker blocker(d->OpacitySlider);
  d->OpacitySlider->setValue(static_cast<int>(std::lround(d->Opacity * 100)));
  d->Schedule();
}

void qSlicerOverlayView::setFrameUndistorted(bool undistorted)
{
  d->Undistorted = undistorted;
  const QSignalBlocker blocker(d->UndistortedBox);
  d->UndistortedBox->setChecked(undistorted);
  d->Schedule();
}

void qSlicerOverlayView::setDrawLabels(bool draw)
{
  d->DrawLabels = draw;
  const QSignalBlocker blocker(d->LabelsBox);
  d->LabelsBox->setChecked(draw);
  d->Schedule();
}

void qSlicerOverlayView::setLandmarkNode(vtkMRMLNode* markups)
{
  d->Landmarks->setCurrentNode(markups);
  d->Schedule();
}

bool qSlicerOverlayView::loadPickedPixels(const QString& path)
{
  try
  {
    const Eigen::MatrixXd rows = cal::ReadMatrixText(path.toStdString());
    if (rows.cols() != 2)
    {
      throw std::invalid_argument("expected two columns (x y) per line, found " + std::to_string(rows.cols()));
    }
    std::vector<Eigen::Vector2d> pixels;
    for (Eigen::Index i = 0; i < rows.rows(); ++i)
    {
      pixels.emplace_back(rows(i, 0), rows(i, 1));
    }
    d->Picked = pixels;
    d->PickedError.clear();
  }
  catch (const std::exception& e)
  {
    d->Picked.clear();
    d->PickedError = tr("Picked pixels not read: %1").arg(QString::fromLocal8Bit(e.what()));
    d->ErrorLine->setText(d->PickedError);
    d->Schedule();
    return false;
  }
  d->Schedule();
  return true;
}

void qSlicerOverlayView::setPickedPixels(const std::vector<Eigen::Vector2d>& pixels)
{
  d->Picked = pixels;
  d->PickedError.clear();
  d->Schedule();
}

void qSlicerOverlayView::browseFrame()
{
  const QString path = QFileDialog::getOpenFileName(this, tr("Open laparoscope frame"), QString(),
    tr("Images (*.png *.jpg *.jpeg *.bmp *.tif *.tiff);;All files (*)"));
  if (!path.isEmpty())
  {
    this->loadFrame(path);
  }
}

void qSlicerOverlayView::browseVideo()
{
  const QString path = QFileDialog::getOpenFileName(this, tr("Open laparoscope video"), QString(),
    tr("Videos (*.avi *.mp4 *.mkv *.mov);;All files (*)"));
  if (!path.isEmpty())
  {
    this->loadVideo(path);
  }
}

void qSlicerOverlayView::browseCalibration()
{
  const QString path = QFileDialog::getExistingDirectory(this, tr("Calibration folder (calib.*.txt or calib.stereo.yml)"));
  if (!path.isEmpty())
  {
    this->loadCalibration(path, d->Side->currentText());
  }
}

void qSlicerOverlayView::browsePickedPixels()
{
  const QString path = QFileDialog::getOpenFileName(this, tr("Pixels picked for the landmarks"), QString(),
    tr("Text (*.txt);;All files (*)"));
  if (!path.isEmpty())
  {
    this->loadPickedPixels(path);
  }
}

void qSlicerOverlayView::updateNow()
{
  d->Redraw(true);
}

bool qSlicerOverlayView::saveImage(const QString& path) const
{
  return !d->Canvas->Picture.isNull() && d->Canvas->Picture.save(path, "PNG");
}
