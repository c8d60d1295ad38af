#include "qLapNavMainWindow.h"

#include "OpenIGTLinkClient.h"
#include "qLapNavTaskRunner.h"
#include "qMRMLObservations.h"
#include "qMRMLDataTreeWidget.h"
#include "qMRMLNodeComboBox.h"
#include "qMRMLSliceView.h"
#include "qMRMLThreeDView.h"
#include "qMRMLTransformSliders.h"
#include "qSlicerOverlayView.h"
#include "qSlicerRegistrationModuleWidget.h"
#include "qSlicerRegistrationReportWidget.h"
#include "qSlicerRegistrationWorkflowWidget.h"
#include "qSlicerSegmentationModuleWidget.h"

#include "vtkMRMLLinearTransformNode.h"
#include "vtkMRMLModelNode.h"
#include "vtkMRMLScalarVolumeNode.h"
#include "vtkMRMLSegmentationNode.h"
#include "vtkMRMLScene.h"
#include "vtkMRMLTransformableNode.h"

#include <QAction>
#include <QApplication>
#include <QCloseEvent>
#include <QComboBox>
#include <QDockWidget>
#include <QFileDialog>
#include <QFileInfo>
#include <QFormLayout>
#include <QInputDialog>
#include <QLabel>
#include <QMenuBar>
#include <QProgressBar>
#include <QScreen>
#include <QSettings>
#include <QSplitter>
#include <QStackedWidget>
#include <QStatusBar>
#include <QTabWidget>
#include <QTimer>
#include <QVBoxLayout>
#include <QWindow>

#include <vtkCamera.h>
#include <vtkCommand.h>
#include <vtkNew.h>
#include <vtkSmartPointer.h>

#include <cmath>
#include <stdexcept>
#include <vector>

namespace
{
const int MaximumRecentFiles = 8;
const char* RecentFilesKey = "recentScenes";
} // namespace

struct qLapNavMainWindow::Private
{
  vtkSmartPointer<vtkMRMLScene> Scene = vtkSmartPointer<vtkMRMLScene>::New();
  qMRMLObservations Observations{ &Private::OnChange, this };
  bool Dirty = false;
  bool Loading = false;
  QString FileName;

  QComboBox* ModuleSelector = nullptr;
  QStackedWidget* Panels = nullptr;
  QStringList ModuleNames;
  qMRMLDataTreeWidget* Data = nullptr;
  qMRMLNodeComboBox* AlignmentTransform = nullptr;
  qMRMLTransformSliders* Alignment = nullptr;
  qSlicerRegistrationModuleWidget* Registration = nullptr;
  qSlicerSegmentationModuleWidget* Segmentation = nullptr;
  qSlicerRegistrationWorkflowWidget* Workflow = nullptr;
  qSlicerRegistrationReportWidget* Report = nullptr;
  qSlicerOverlayView* Overlay = nullptr;
  QTabWidget* Views = nullptr;
  qMRMLThreeDView* View = nullptr;
  qMRMLSliceView* Slice = nullptr;
  qLapNavTaskRunner* Runner = nullptr;
  QProgressBar* Progress = nullptr;
  QMenu* RecentMenu = nullptr;

  std::unique_ptr<lapnav::tracking::OpenIGTLinkClient> Client;
  lapnav::tracking::TrackedToolSource* Tracker = nullptr;
  QComboBox* PickUpTool = nullptr;
  QLabel* TrackerLabel = nullptr;
  QTimer* TrackerTimer = nullptr;

  QString TrackerStatus() const
  {
    if (!this->Tracker)
    {
      return QObject::tr("Tracker: not connected");
    }
    return QObject::tr("Tracker: %1 (%2)")
      .arg(QString::fromStdString(this->Tracker->Description()),
        this->Tracker->IsConnected() ? QObject::tr("connected") : QObject::tr("waiting for the server"));
  }

  // The tools seen so far, offered for the pick-up; what was typed is kept.
  void RefreshTracker()
  {
    this->TrackerLabel->setText(this->TrackerStatus());
    if (!this->Tracker)
    {
      return;
    }
    for (const std::string& name : this->Tracker->TransformNames())
    {
      const QString tool = QString::fromStdString(name);
      if (this->PickUpTool->findText(tool) < 0)
      {
        this->PickUpTool->addItem(tool);
      }
    }
  }

  std::function<QMessageBox::StandardButton()> Question;
  std::function<void(const QString&)> ReportError;

  static void OnChange(vtkObject*, unsigned long, void* clientData, void*)
  {
    auto* self = static_cast<Private*>(clientData);
    if (!self->Loading)
    {
      self->Dirty = true;
    }
  }

  // Any node change makes the scene dirty; observed anew after each load.
  void ObserveForChanges()
  {
    this->Observations.RemoveAll();
    this->Observations.Observe(this->Scene, vtkMRMLScene::NodeAddedEvent);
    this->Observations.Observe(this->Scene, vtkMRMLScene::NodeRemovedEvent);
    for (int i = 0; i < this->Scene->GetNumberOfNodes(); ++i)
    {
      this->Observations.Observe(this->Scene->GetNthNode(i), vtkCommand::ModifiedEvent);
    }
  }
};

qLapNavMainWindow::qLapNavMainWindow(QWidget* parent) : QMainWindow(parent), d(new Private)
{
  this->setWindowTitle(tr("LapNav"));
  d->Question = [this] {
    return QMessageBox::question(this, tr("Unsaved changes"),
      tr("The scene has changes that are not saved. Save them first?"),
      QMessageBox::Save | QMessageBox::Discard | QMessageBox::Cancel, QMessageBox::Save);
  };
  d->ReportError = [this](const QString& message) { QMessageBox::critical(this, tr("LapNav"), message); };

  // Views on the right: 3D and a CT slice with the segmentation outline, or
  // the AR view (the laparoscope frame with the registered models).
  d->Views = new QTabWidget(this);
  auto* views = new QSplitter(Qt::Horizontal, d->Views);
  d->View = new qMRMLThreeDView(views);
  d->Slice = new qMRMLSliceView(views);
  views->addWidget(d->View);
  views->addWidget(d->Slice);
  views->setStretchFactor(0, 3);
  views->setStretchFactor(1, 2);
  views->setSizes({ 480, 320 });
  d->Overlay = new qSlicerOverlayView(d->Views);
  d->Views->addTab(views, tr("3D and slice"));
  d->Views->addTab(d->Overlay, tr("AR view"));
  this->setCentralWidget(d->Views);

  // Module selector and panels on the left.
  auto* dock = new QDockWidget(tr("Modules"), this);
  dock->setObjectName("ModulePanel");
  dock->setFeatures(QDockWidget::NoDockWidgetFeatures);
  auto* left = new QWidget(dock);
  auto* leftLayout = new QVBoxLayout(left);
  d->ModuleSelector = new QComboBox(left);
  d->Panels = new QStackedWidget(left);
  leftLayout->addWidget(d->ModuleSelector);
  leftLayout->addWidget(d->Panels, 1);
  dock->setWidget(left);
  left->setMinimumWidth(460);
  this->addDockWidget(Qt::LeftDockWidgetArea, dock);

  d->Data = new qMRMLDataTreeWidget(d->Panels);
  auto* alignmentPage = new QWidget(d->Panels);
  auto* alignmentLayout = new QVBoxLayout(alignmentPage);
  alignmentLayout->addWidget(new QLabel(tr("Transform to move:"), alignmentPage));
  d->AlignmentTransform = new qMRMLNodeComboBox(alignmentPage);
  d->AlignmentTransform->setNodeTypes({ "vtkMRMLLinearTransformNode" });
  d->AlignmentTransform->setNoneEnabled(true);
  alignmentLayout->addWidget(d->AlignmentTransform);
  d->Alignment = new qMRMLTransformSliders(alignmentPage);
  d->Alignment->setViewCamera(d->View->camera());
  alignmentLayout->addWidget(d->Alignment, 1);
  auto* pickUpForm = new QFormLayout;
  d->PickUpTool = new QComboBox(alignmentPage);
  d->PickUpTool->setEditable(true);
  d->PickUpTool->addItem(QStringLiteral("PointerToTracker"));
  d->PickUpTool->setToolTip(tr("The tracked rigid body that picks up the model"));
  pickUpForm->addRow(tr("Pick-up tool:"), d->PickUpTool);
  alignmentLayout->addLayout(pickUpForm);
  connect(d->PickUpTool, &QComboBox::currentTextChanged, this,
    [this](const QString& name) { d->Alignment->setTrackedToolSource(d->Tracker, name); });
  d->Registration = new qSlicerRegistrationModuleWidget(d->Panels);
  d->Segmentation = new qSlicerSegmentationModuleWidget(d->Panels);
  d->Workflow = new qSlicerRegistrationWorkflowWidget(d->Panels);
  d->Report = new qSlicerRegistrationReportWidget(d->Panels);
  // The AR view carries its own controls; its module page says where it is.
  auto* overlayPage = new QLabel(tr("<p>The <b>AR view</b> on the right draws the scene's models, targets and "
                                    "fiducials over the laparoscope frame through the camera calibration and the "
                                    "CameraToWorld transform.</p><p>Open a frame or a video, the calibration "
                                    "folder, and choose the camera pose there; it redraws whenever a model, "
                                    "markups list or transform changes.</p>"),
    d->Panels);
  overlayPage->setWordWrap(true);
  overlayPage->setAlignment(Qt::AlignTop | Qt::AlignLeft);
  for (auto page : { std::make_pair(QStringLiteral("Data"), static_cast<QWidget*>(d->Data)),
         std::make_pair(QStringLiteral("Segmentation"), static_cast<QWidget*>(d->Segmentation)),
         std::make_pair(QStringLiteral("Alignment"), alignmentPage),
         std::make_pair(QStringLiteral("Registration"), static_cast<QWidget*>(d->Registration)),
         std::make_pair(QStringLiteral("Workflow"), static_cast<QWidget*>(d->Workflow)),
         std::make_pair(QStringLiteral("Report"), static_cast<QWidget*>(d->Report)),
         std::make_pair(QStringLiteral("Overlay"), static_cast<QWidget*>(overlayPage)) })
  {
    d->ModuleNames << page.first;
    d->ModuleSelector->addItem(page.first);
    d->Panels->addWidget(page.second);
  }
  connect(d->ModuleSelector, QOverload<int>::of(&QComboBox::currentIndexChanged), this, [this](int index) {
    d->Panels->setCurrentIndex(index);
    // The views that go with the module: the AR view for the overlay, the
    // 3D and slice views for the modules that work on them.
    const QString name = d->ModuleNames.value(index);
    if (name == "Overlay")
    {
      d->Views->setCurrentIndex(1);
    }
    else if (name == "Segmentation" || name == "Data" || name == "Workflow")
    {
      d->Views->setCurrentIndex(0);
    }
  });
  d->Segmentation->setSliceView(d->Slice);
  d->Segmentation->setThreeDView(d->View);
  // The 3D view turns to the point the workflow asks for next.
  connect(d->Workflow, &qSlicerRegistrationWorkflowWidget::pointToAcquireChanged, this,
    [this](const QString& label, double r, double a, double s) {
      if (label.isEmpty() || !std::isfinite(r) || !std::isfinite(a) || !std::isfinite(s))
      {
        return;
      }
      d->View->camera()->SetFocalPoint(r, a, s);
      d->View->updateNow();
    });
  connect(d->AlignmentTransform, &qMRMLNodeComboBox::currentNodeChanged, this, [this](vtkMRMLNode* node) {
    auto* transform = vtkMRMLLinearTransformNode::SafeDownCast(node);
    d->Alignment->setMRMLTransformNode(transform);
    if (!transform)
    {
      return;
    }
    // Rotate about the centre of the models the transform moves.
    double low[3] = { 1e300, 1e300, 1e300 }, high[3] = { -1e300, -1e300, -1e300 };
    bool any = false;
    for (vtkMRMLNode* n : d->Scene->GetNodesByClass("vtkMRMLModelNode"))
    {
      auto* model = vtkMRMLModelNode::SafeDownCast(n);
      double b[6];
      if (model->GetParentTransformNode() == transform && model->GetRASBounds(b))
      {
        for (int i = 0; i < 3; ++i)
        {
          low[i] = std::min(low[i], b[2 * i]);
          high[i] = std::max(high[i], b[2 * i + 1]);
        }
        any = true;
      }
    }
    if (any)
    {
      d->Alignment->setCenterOfRotation(
        0.5 * (low[0] + high[0]), 0.5 * (low[1] + high[1]), 0.5 * (low[2] + high[2]));
    }
  });

  d->Runner = new qLapNavTaskRunner(this);
  d->Progress = new QProgressBar(this);
  d->Progress->setRange(0, 100);
  d->Progress->setVisible(false);
  this->statusBar()->addPermanentWidget(d->Progress);
  connect(d->Runner, &qLapNavTaskRunner::started, this, [this](const QString& name) {
    d->Progress->setValue(0);
    d->Progress->setVisible(true);
    this->statusBar()->showMessage(tr("%1...").arg(name));
  });
  connect(d->Runner, &qLapNavTaskRunner::progress, this, [this](double fraction, const QString& stage) {
    d->Progress->setValue(static_cast<int>(fraction * 100));
    if (!stage.isEmpty())
    {
      this->statusBar()->showMessage(stage);
    }
  });
  connect(d->Runner, &qLapNavTaskRunner::finished, this, [this](const QString& name, const QString& error) {
    d->Progress->setVisible(false);
    this->statusBar()->showMessage(error.isEmpty() ? tr("%1 done").arg(name) : tr("%1 failed: %2").arg(name, error), 5000);
  });

  // File menu.
  QMenu* file = this->menuBar()->addMenu(tr("&File"));
  file->addAction(tr("&New scene"), this, &qLapNavMainWindow::newScene, QKeySequence::New);
  file->addAction(tr("&Open scene..."), this, [this] {
    const QString name = QFileDialog::getOpenFileName(this, tr("Open scene"), QFileInfo(d->FileName).path(),
      tr("Scenes (*.mrml *.mrb)"));
    if (!name.isEmpty())
    {
      this->openScene(name);
    }
  }, QKeySequence::Open);
  d->RecentMenu = file->addMenu(tr("Recent scenes"));
  file->addAction(tr("&Save scene"), this, [this] {
    if (d->FileName.isEmpty())
    {
      const QString name = QFileDialog::getSaveFileName(this, tr("Save scene"), QString(), tr("Scenes (*.mrml *.mrb)"));
      if (!name.isEmpty())
      {
        this->saveScene(name);
      }
      return;
    }
    this->saveScene(d->FileName);
  }, QKeySequence::Save);
  file->addAction(tr("Save scene &as..."), this, [this] {
    const QString name = QFileDialog::getSaveFileName(this, tr("Save scene as"), d->FileName, tr("Scenes (*.mrml *.mrb)"));
    if (!name.isEmpty())
    {
      this->saveScene(name);
    }
  }, QKeySequence::SaveAs);
  file->addSeparator();
  file->addAction(tr("&Quit"), this, &QWidget::close, QKeySequence::Quit);
  QMenu* tracking = this->menuBar()->addMenu(tr("&Tracking"));
  tracking->addAction(tr("&Connect to OpenIGTLink server..."), this, [this] {
    bool ok = false;
    const QString address = QInputDialog::getText(this, tr("Connect to tracker"),
      tr("OpenIGTLink server (PLUS), host:port"), QLineEdit::Normal, QStringLiteral("127.0.0.1:18944"), &ok);
    if (!ok)
    {
      return;
    }
    const int colon = address.lastIndexOf(':');
    bool portOk = false;
    const int port = colon > 0 ? address.mid(colon + 1).toInt(&portOk) : 18944;
    if (colon > 0 && !portOk)
    {
      d->ReportError(tr("'%1' is not host:port").arg(address));
      return;
    }
    this->connectTracker(colon > 0 ? address.left(colon) : address, port);
  });
  tracking->addAction(tr("&Disconnect"), this, &qLapNavMainWindow::disconnectTracker);
  d->TrackerLabel = new QLabel(this);
  this->statusBar()->addPermanentWidget(d->TrackerLabel);
  d->TrackerTimer = new QTimer(this);
  d->TrackerTimer->setInterval(500);
  connect(d->TrackerTimer, &QTimer::timeout, this, [this] { d->RefreshTracker(); });
  d->TrackerTimer->start();
  d->RefreshTracker();
  QMenu* edit = this->menuBar()->addMenu(tr("&Edit"));
  QAction* undo = edit->addAction(tr("&Undo alignment"), d->Alignment, &qMRMLTransformSliders::undo, QKeySequence::Undo);
  QAction* redo = edit->addAction(tr("&Redo alignment"), d->Alignment, &qMRMLTransformSliders::redo, QKeySequence::Redo);
  auto updateUndo = [this, undo, redo] {
    undo->setEnabled(d->Alignment->canUndo());
    redo->setEnabled(d->Alignment->canRedo());
  };
  connect(d->Alignment, &qMRMLTransformSliders::undoRedoChanged, this, updateUndo);
  updateUndo();

  auto refreshRecent = [this] {
    d->RecentMenu->clear();
    const QStringList recent = QSettings().value(RecentFilesKey).toStringList();
    for (const QString& name : recent)
    {
      d->RecentMenu->addAction(name, this, [this, name] { this->openScene(name); });
    }
    d->RecentMenu->setEnabled(!recent.isEmpty());
  };
  connect(d->RecentMenu, &QMenu::aboutToShow, this, refreshRecent);
  refreshRecent();

  d->View->setMRMLScene(d->Scene);
  d->Data->setMRMLScene(d->Scene);
  d->AlignmentTransform->setMRMLScene(d->Scene);
  d->Registration->setMRMLScene(d->Scene);
  d->Segmentation->setTaskRunner(d->Runner);
  d->Workflow->setTaskRunner(d->Runner);
  this->setPanelsScene();
  d->ObserveForChanges();
  this->resize(1280, 800);
}

qLapNavMainWindow::~qLapNavMainWindow()
{
  d->Runner->waitForFinished(60000);
  this->setTrackedToolSource(nullptr);
}

bool qLapNavMainWindow::connectTracker(const QString& host, int port)
{
  lapnav::tracking::OpenIGTLinkClientOptions options;
  options.Host = host.toStdString();
  options.Port = port;
  std::unique_ptr<lapnav::tracking::OpenIGTLinkClient> client;
  try
  {
    client = std::make_unique<lapnav::tracking::OpenIGTLinkClient>(options);
  }
  catch (const std::exception& e)
  {
    d->ReportError(tr("Cannot connect to the tracker: %1").arg(QString::fromStdString(e.what())));
    return false;
  }
  client->Start();
  this->setTrackedToolSource(client.get());
  d->Client = std::move(client);
  d->RefreshTracker();
  return true;
}

void qLapNavMainWindow::disconnectTracker()
{
  this->setTrackedToolSource(nullptr);
}

void qLapNavMainWindow::setPanelsScene()
{
  d->Segmentation->setMRMLScene(d->Scene);
  d->Workflow->setMRMLScene(d->Scene);
  d->Report->setMRMLScene(d->Scene);
  d->Overlay->setMRMLScene(d->Scene);
}

void qLapNavMainWindow::setTrackedToolSource(lapnav::tracking::TrackedToolSource* source)
{
  // The panels let go of the old source before it is destroyed.
  d->Alignment->setTrackedToolSource(source, d->PickUpTool->currentText());
  d->Workflow->setToolSource(source);
  d->Tracker = source;
  if (d->Client && d->Client.get() != source)
  {
    d->Client->Stop();
    d->Client.reset();
  }
  d->RefreshTracker();
}

lapnav::tracking::TrackedToolSource* qLapNavMainWindow::trackedToolSource() const
{
  return d->Tracker;
}

void qLapNavMainWindow::setPickUpToolName(const QString& transformName)
{
  d->PickUpTool->setCurrentText(transformName);
  d->Alignment->setTrackedToolSource(d->Tracker, transformName);
}

QString qLapNavMainWindow::trackerStatus() const
{
  return d->TrackerStatus();
}

vtkMRMLScene* qLapNavMainWindow::mrmlScene() const
{
  return d->Scene;
}

qMRMLThreeDView* qLapNavMainWindow::threeDView() const
{
  return d->View;
}

qMRMLSliceView* qLapNavMainWindow::sliceView() const
{
  return d->Slice;
}

qMRMLDataTreeWidget* qLapNavMainWindow::dataPanel() const
{
  return d->Data;
}

qMRMLTransformSliders* qLapNavMainWindow::alignmentPanel() const
{
  return d->Alignment;
}

qSlicerRegistrationModuleWidget* qLapNavMainWindow::registrationPanel() const
{
  return d->Registration;
}

qSlicerSegmentationModuleWidget* qLapNavMainWindow::segmentationPanel() const
{
  return d->Segmentation;
}

qSlicerRegistrationWorkflowWidget* qLapNavMainWindow::workflowPanel() const
{
  return d->Workflow;
}

qSlicerRegistrationReportWidget* qLapNavMainWindow::reportPanel() const
{
  return d->Report;
}

qSlicerOverlayView* qLapNavMainWindow::overlayView() const
{
  return d->Overlay;
}

QString qLapNavMainWindow::currentViewLayout() const
{
  return d->Views->tabText(d->Views->currentIndex());
}

qLapNavTaskRunner* qLapNavMainWindow::taskRunner() const
{
  return d->Runner;
}

QStringList qLapNavMainWindow::moduleNames() const
{
  return d->ModuleNames;
}

QString qLapNavMainWindow::currentModule() const
{
  return d->ModuleSelector->currentText();
}

void qLapNavMainWindow::selectModule(const QString& name)
{
  const int index = d->ModuleNames.indexOf(name);
  if (index >= 0)
  {
    d->ModuleSelector->setCurrentIndex(index);
  }
}

bool qLapNavMainWindow::hasUnsavedChanges() const
{
  return d->Dirty;
}

void qLapNavMainWindow::setUnsavedChangesQuestion(std::function<QMessageBox::StandardButton()> question)
{
  d->Question = std::move(question);
}

void qLapNavMainWindow::setErrorReporter(std::function<void(const QString&)> reporter)
{
  d->ReportError = std::move(reporter);
}

bool qLapNavMainWindow::maybeSave()
{
  if (!d->Dirty)
  {
    return true;
  }
  switch (d->Question())
  {
    case QMessageBox::Save:
      return !d->FileName.isEmpty() && this->saveScene(d->FileName);
    case QMessageBox::Discard:
      return true;
    default:
      return false;
  }
}

void qLapNavMainWindow::newScene()
{
  if (!this->maybeSave())
  {
    return;
  }
  d->Loading = true;
  d->Slice->setVolumeNode(nullptr);
  d->Slice->setSegmentationNode(nullptr);
  d->Scene->Clear();
  d->Loading = false;
  d->FileName.clear();
  d->Dirty = false;
  d->ObserveForChanges();
  this->setWindowTitle(tr("LapNav"));
}

bool qLapNavMainWindow::openScene(const QString& fileName)
{
  if (!this->maybeSave())
  {
    return false;
  }
  d->Loading = true;
  const bool ok = d->Scene->Connect(fileName.toStdString());
  d->Loading = false;
  if (!ok)
  {
    d->ReportError(tr("Cannot open %1:\n%2").arg(fileName, QString::fromStdString(d->Scene->GetErrorMessage())));
    return false;
  }
  d->FileName = QFileInfo(fileName).absoluteFilePath();
  d->Dirty = false;
  d->ObserveForChanges();
  QSettings settings;
  QStringList recent = settings.value(RecentFilesKey).toStringList();
  recent.removeAll(d->FileName);
  recent.prepend(d->FileName);
  while (recent.size() > MaximumRecentFiles)
  {
    recent.removeLast();
  }
  settings.setValue(RecentFilesKey, recent);
  this->setWindowTitle(tr("LapNav - %1").arg(QFileInfo(fileName).fileName()));
  d->View->updateNow();
  d->View->resetCamera();
  d->Data->updateNow();
  // The slice view shows the first CT (not a label map) and segmentation.
  vtkMRMLScalarVolumeNode* ct = nullptr;
  for (vtkMRMLNode* n : d->Scene->GetNodesByClass("vtkMRMLScalarVolumeNode"))
  {
    auto* volume = vtkMRMLScalarVolumeNode::SafeDownCast(n);
    if (!ct && !volume->IsLabelMap())
    {
      ct = volume;
    }
  }
  d->Slice->setVolumeNode(ct);
  d->Slice->setSegmentationNode(
    vtkMRMLSegmentationNode::SafeDownCast(d->Scene->GetFirstNodeByClass("vtkMRMLSegmentationNode")));
  // The alignment panel starts on the scene's first linear transform.
  d->AlignmentTransform->setCurrentNode(d->Scene->GetFirstNodeByClass("vtkMRMLLinearTransformNode"));
  // A saved workflow resumes where it stopped, and its report is shown.
  d->Workflow->resumeWorkflow();
  d->Report->refresh();
  return true;
}

bool qLapNavMainWindow::saveScene(const QString& fileName)
{
  d->Loading = true; // storage nodes created while saving are not user changes
  const bool ok = d->Scene->Commit(fileName.toStdString());
  d->Loading = false;
  if (!ok)
  {
    d->ReportError(tr("Cannot save %1 (the file on disk is unchanged):\n%2")
                     .arg(fileName, QString::fromStdString(d->Scene->GetErrorMessage())));
    return false;
  }
  d->FileName = QFileInfo(fileName).absoluteFilePath();
  d->Dirty = false;
  d->ObserveForChanges();
  this->setWindowTitle(tr("LapNav - %1").arg(QFileInfo(fileName).fileName()));
  return true;
}

bool qLapNavMainWindow::saveScreenshot(const QString& fileName)
{
  QApplication::processEvents();
  d->View->updateNow();
  QPixmap picture;
  // The screen grab includes the OpenGL view; QWidget::grab may not.
  if (QWindow* window = this->windowHandle())
  {
    if (QScreen* screen = window->screen())
    {
      picture = screen->grabWindow(this->winId());
    }
  }
  if (picture.isNull())
  {
    picture = this->grab();
  }
  return !picture.isNull() && picture.save(fileName, "PNG");
}

void qLapNavMainWindow::closeEvent(QCloseEvent* event)
{
  if (d->Runner->isRunning())
  {
    d->ReportError(tr("Wait for the running task to finish before closing."));
    event->ignore();
    return;
  }
  if (this->maybeSave())
  {
    event->accept();
  }
  else
  {
    event->ignore();
  }
}
