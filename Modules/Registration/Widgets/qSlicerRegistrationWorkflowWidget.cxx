#include "qSlicerRegistrationWorkflowWidget.h"

#include "qLapNavTaskRunner.h"
#include "qMRMLNodeComboBox.h"
#include "qMRMLObservations.h"
#include "vtkSlicerRegistrationWorkflowLogic.h"

#include "RegistrationVtk.h"
#include "StudySimulation.h"
#include "TrackedToolSource.h"

#include "vtkMRMLMarkupsFiducialNode.h"
#include "vtkMRMLModelNode.h"
#include "vtkMRMLScene.h"
#include "vtkMRMLScriptedModuleNode.h"

#include <QApplication>
#include <QComboBox>
#include <QElapsedTimer>
#include <QFont>
#include <QGroupBox>
#include <QHBoxLayout>
#include <QKeyEvent>
#include <QLabel>
#include <QListWidget>
#include <QPointer>
#include <QProgressBar>
#include <QPushButton>
#include <QTimer>
#include <QVBoxLayout>

#include <vtkGeneralTransform.h>
#include <vtkNew.h>

#include <cmath>
#include <limits>
#include <optional>
#include <vector>

namespace
{
using Logic = vtkSlicerRegistrationWorkflowLogic;
constexpr int StepCount = 5; // the five acquisition steps; Complete is not listed

QString StepTitle(int step)
{
  switch (step)
  {
    case Logic::Planning:
      return QObject::tr("Planning");
    case Logic::LandmarkAcquisition:
      return QObject::tr("Landmark acquisition");
    case Logic::SurfaceAcquisition:
      return QObject::tr("Surface acquisition");
    case Logic::FiducialStorage:
      return QObject::tr("Fiducial storage");
    case Logic::SecondaryRegistration:
      return QObject::tr("Secondary registration");
    default:
      return QObject::tr("Complete");
  }
}

// What the surgeon does in each step, in the words of the OR.
QString Instructions(int step)
{
  switch (step)
  {
    case Logic::Planning:
      return QObject::tr("Pick four or more anatomical landmarks on the virtual model (the poles and the borders "
                         "are a good choice), spread around the organ, then plan them.");
    case Logic::LandmarkAcquisition:
      return QObject::tr("Touch each highlighted landmark on the organ with the pointer tip, in order, and record "
                         "it. Then register: the model is aligned to the patient on these landmarks.");
    case Logic::SurfaceAcquisition:
      return QObject::tr("Hold the pedal down and slide the pointer tip over the exposed organ surface, keeping "
                         "contact; release to end the stroke. Cover as much of the surface as you can reach, "
                         "then register (ICP).");
    case Logic::FiducialStorage:
      return QObject::tr("Stick the adhesive markers around the planned incision, touch the top of each with the "
                         "pointer and record it, then store them: their positions are kept on the model.");
    case Logic::SecondaryRegistration:
      return QObject::tr("After the resection, start the timing, touch each highlighted marker again in the same "
                         "order and record it; skip a marker that was lost. Then register.");
    default:
      return QObject::tr("The workflow is complete: the model follows the secondary registration.");
  }
}

QString Fixed(double value, int decimals)
{
  return QString::number(value, 'f', decimals);
}

// "TCT 41.0 s", kept on one line when the result wraps.
QString TctText(double seconds)
{
  return QObject::tr("TCT\u00a0%1\u00a0s").arg(Fixed(seconds, 1));
}
} // namespace

struct qSlicerRegistrationWorkflowWidget::Private
{
  explicit Private(qSlicerRegistrationWorkflowWidget* self) : Observations(&onMRMLEvent, self) {}

  vtkNew<Logic> Workflow;
  vtkSmartPointer<vtkMRMLScene> Scene;
  qMRMLObservations Observations;
  lapnav::tracking::TrackedToolSource* Source = nullptr;
  QString ToolName = QStringLiteral("StylusTipToTracker");
  qLapNavTaskRunner* OwnRunner = nullptr;
  QPointer<qLapNavTaskRunner> Runner;
  std::function<void(double)> ProgressHook;
  std::shared_ptr<Logic::PrimaryJob> PendingJob; ///< the ICP running on the task runner
  QElapsedTimer Clock;
  bool UpdateScheduled = false;
  bool Busy = false;
  bool Destroying = false;
  unsigned Generation = 0; ///< bumped when the scene or the workflow changes under a running ICP
  int LastStep = -2;
  QString LastPointLabel;
  double LastPoint[3] = { 0, 0, 0 };
  bool PointSignalled = false;

  // pedal
  bool PedalDown = false;
  int PedalKey = Qt::Key_F8;
  QTimer* PedalTimer = nullptr;
  std::optional<double> LastSampleTime;
  lapnav::registration::Points StrokeTips;
  std::vector<double> StrokeTimes;

  // widgets
  qMRMLNodeComboBox* Model = nullptr;
  qMRMLNodeComboBox* Landmarks = nullptr;
  QPushButton* Start = nullptr;
  QPushButton* Plan = nullptr;
  QPushButton* Suggest = nullptr;
  QListWidget* Steps = nullptr;
  QLabel* Instructions = nullptr;
  QLabel* Point = nullptr;
  QLabel* Counts = nullptr;
  QLabel* Pointer = nullptr;
  QPushButton* StartTiming = nullptr;
  QPushButton* Record = nullptr;
  QPushButton* Pedal = nullptr;
  QPushButton* Register = nullptr;
  QPushButton* Store = nullptr;
  QPushButton* Skip = nullptr;
  QPushButton* Undo = nullptr;
  QProgressBar* Progress = nullptr;
  QLabel* Message = nullptr;
  bool MessageRefusal = false;
  QLabel* Results[StepCount] = {};
  QLabel* Refinement = nullptr;
  QWidget* PlanningBox = nullptr;
  QWidget* StartBox = nullptr;
};

qSlicerRegistrationWorkflowWidget::qSlicerRegistrationWorkflowWidget(QWidget* parent)
  : QWidget(parent), d(new Private(this))
{
  d->Clock.start();
  d->OwnRunner = new qLapNavTaskRunner(this);
  d->Runner = d->OwnRunner;

  auto* layout = new QVBoxLayout(this);

  // Start or resume.
  auto* startBox = new QGroupBox(tr("Workflow"), this);
  auto* startLayout = new QHBoxLayout(startBox);
  d->Model = new qMRMLNodeComboBox(startBox);
  d->Model->setNodeTypes({ "vtkMRMLModelNode" });
  d->Model->setToolTip(tr("The organ model, in model coordinates (no parent transform)"));
  d->Start = new QPushButton(tr("Start workflow"), startBox);
  startLayout->addWidget(new QLabel(tr("Model:"), startBox));
  startLayout->addWidget(d->Model, 1);
  startLayout->addWidget(d->Start);
  layout->addWidget(startBox);
  d->StartBox = startBox;

  d->Steps = new QListWidget(this);
  d->Steps->setSelectionMode(QAbstractItemView::NoSelection);
  d->Steps->setFocusPolicy(Qt::NoFocus);
  for (int i = 0; i < StepCount; ++i)
  {
    d->Steps->addItem(QString());
  }
  d->Steps->setFixedHeight(d->Steps->sizeHintForRow(0) * StepCount + 2 * d->Steps->frameWidth() + 4);
  layout->addWidget(d->Steps);

  d->Instructions = new QLabel(this);
  d->Instructions->setWordWrap(true);
  layout->addWidget(d->Instructions);

  // Planning: a markups list of landmarks on the model, or the suggested ones.
  d->PlanningBox = new QWidget(this);
  auto* planLayout = new QVBoxLayout(d->PlanningBox);
  planLayout->setContentsMargins(0, 0, 0, 0);
  auto* listRow = new QHBoxLayout;
  d->Landmarks = new qMRMLNodeComboBox(d->PlanningBox);
  d->Landmarks->setNodeTypes({ "vtkMRMLMarkupsFiducialNode" });
  d->Landmarks->setNoneEnabled(true);
  d->Landmarks->setToolTip(tr("Landmarks picked on the model, in model coordinates, with their labels"));
  listRow->addWidget(new QLabel(tr("Landmarks:"), d->PlanningBox));
  listRow->addWidget(d->Landmarks, 1);
  planLayout->addLayout(listRow);
  auto* planButtons = new QHBoxLayout;
  d->Plan = new QPushButton(tr("Plan these landmarks"), d->PlanningBox);
  d->Suggest = new QPushButton(tr("Plan poles and borders"), d->PlanningBox);
  planButtons->addWidget(d->Plan);
  planButtons->addWidget(d->Suggest);
  planButtons->addStretch(1);
  planLayout->addLayout(planButtons);
  layout->addWidget(d->PlanningBox);

  d->Point = new QLabel(this);
  QFont big = d->Point->font();
  big.setBold(true);
  big.setPointSizeF(big.pointSizeF() * 1.25);
  d->Point->setFont(big);
  d->Point->setWordWrap(true);
  layout->addWidget(d->Point);
  d->Counts = new QLabel(this);
  layout->addWidget(d->Counts);
  d->Pointer = new QLabel(this);
  d->Pointer->setStyleSheet("color: #555555");
  d->Pointer->setWordWrap(true);
  layout->addWidget(d->Pointer);

  auto* actions = new QHBoxLayout;
  d->StartTiming = new QPushButton(tr("Start timing"), this);
  d->StartTiming->setToolTip(tr("The step's task completion time counts from now"));
  d->Record = new QPushButton(tr("Record point"), this);
  d->Pedal = new QPushButton(tr("Pedal down: trace"), this);
  d->Pedal->setCheckable(true);
  d->Pedal->setToolTip(tr("Down: trace a stroke; up: record it. A foot pedal typing F8 works too."));
  d->Register = new QPushButton(tr("Register"), this);
  d->Store = new QPushButton(tr("Store fiducials"), this);
  d->Skip = new QPushButton(tr("Skip fiducial"), this);
  for (QPushButton* b : { d->StartTiming, d->Record, d->Pedal, d->Register, d->Store, d->Skip })
  {
    actions->addWidget(b);
  }
  actions->addStretch(1);
  layout->addLayout(actions);
  d->Undo = new QPushButton(tr("Undo"), this);
  layout->addWidget(d->Undo, 0, Qt::AlignLeft);

  d->Progress = new QProgressBar(this);
  d->Progress->setRange(0, 100);
  d->Progress->setFormat(tr("ICP %p%"));
  d->Progress->setVisible(false);
  layout->addWidget(d->Progress);

  d->Message = new QLabel(this);
  d->Message->setWordWrap(true);
  d->Message->setTextInteractionFlags(Qt::TextSelectableByMouse);
  layout->addWidget(d->Message);

  auto* results = new QGroupBox(tr("Results"), this);
  auto* resultsLayout = new QVBoxLayout(results);
  for (int i = 0; i < StepCount; ++i)
  {
    d->Results[i] = new QLabel(results);
    d->Results[i]->setWordWrap(true);
    d->Results[i]->setTextInteractionFlags(Qt::TextSelectableByMouse);
    resultsLayout->addWidget(d->Results[i]);
  }
  d->Refinement = new QLabel(results);
  d->Refinement->setWordWrap(true);
  d->Refinement->setTextInteractionFlags(Qt::TextSelectableByMouse);
  resultsLayout->addWidget(d->Refinement);
  layout->addWidget(results);
  layout->addStretch(1);

  d->PedalTimer = new QTimer(this);
  d->PedalTimer->setInterval(20);
  connect(d->PedalTimer, &QTimer::timeout, this, &qSlicerRegistrationWorkflowWidget::samplePointer);
  // The pointer's status follows the tracker, which fires no scene events.
  auto* status = new QTimer(this);
  status->setInterval(250);
  connect(status, &QTimer::timeout, this, [this] {
    if (this->isVisible())
    {
      d->Pointer->setText(this->pointerStatusText());
    }
  });
  status->start();

  connect(d->Start, &QPushButton::clicked, this, &qSlicerRegistrationWorkflowWidget::startWorkflow);
  connect(d->Plan, &QPushButton::clicked, this, &qSlicerRegistrationWorkflowWidget::planLandmarks);
  connect(d->Suggest, &QPushButton::clicked, this, &qSlicerRegistrationWorkflowWidget::planSuggestedLandmarks);
  connect(d->StartTiming, &QPushButton::clicked, this, &qSlicerRegistrationWorkflowWidget::startStepTiming);
  connect(d->Record, &QPushButton::clicked, this, &qSlicerRegistrationWorkflowWidget::recordPoint);
  connect(d->Pedal, &QPushButton::toggled, this, &qSlicerRegistrationWorkflowWidget::setPedalDown);
  connect(d->Register, &QPushButton::clicked, this, &qSlicerRegistrationWorkflowWidget::registerStep);
  connect(d->Store, &QPushButton::clicked, this, &qSlicerRegistrationWorkflowWidget::storeFiducials);
  connect(d->Skip, &QPushButton::clicked, this, &qSlicerRegistrationWorkflowWidget::skipFiducial);
  connect(d->Undo, &QPushButton::clicked, this, &qSlicerRegistrationWorkflowWidget::undo);
  connect(d->Model, &qMRMLNodeComboBox::currentNodeChanged, this, [this] { this->updateFromLogic(); });
  this->setTaskRunner(d->OwnRunner);

  // Long node names must not widen the panel beyond the main window's column.
  for (qMRMLNodeComboBox* selector : { d->Model, d->Landmarks })
  {
    for (QComboBox* combo : selector->findChildren<QComboBox*>())
    {
      combo->setSizeAdjustPolicy(QComboBox::AdjustToMinimumContentsLengthWithIcon);
      combo->setMinimumContentsLength(10);
    }
  }

  qApp->installEventFilter(this);
  this->updateFromLogic();
}

qSlicerRegistrationWorkflowWidget::~qSlicerRegistrationWorkflowWidget()
{
  d->Destroying = true;
  qApp->removeEventFilter(this);
  d->Observations.RemoveAll();
  // A running ICP only holds its own copies; its result is dropped.
  ++d->Generation;
  if (d->OwnRunner)
  {
    d->OwnRunner->waitForFinished(60000);
  }
}

vtkSlicerRegistrationWorkflowLogic* qSlicerRegistrationWorkflowWidget::logic() const
{
  return d->Workflow;
}

void qSlicerRegistrationWorkflowWidget::setToolSource(lapnav::tracking::TrackedToolSource* source)
{
  d->Source = source;
  d->Pointer->setToolTip(source ? QString::fromStdString(source->Description()) : QString());
  d->Pointer->setText(this->pointerStatusText());
}

lapnav::tracking::TrackedToolSource* qSlicerRegistrationWorkflowWidget::toolSource() const
{
  return d->Source;
}

void qSlicerRegistrationWorkflowWidget::setToolName(const QString& name)
{
  d->ToolName = name;
  d->Pointer->setText(this->pointerStatusText());
}

QString qSlicerRegistrationWorkflowWidget::toolName() const
{
  return d->ToolName;
}

void qSlicerRegistrationWorkflowWidget::setTaskRunner(qLapNavTaskRunner* runner)
{
  if (d->Runner)
  {
    disconnect(d->Runner, &qLapNavTaskRunner::progress, this, nullptr);
  }
  d->Runner = runner ? runner : d->OwnRunner;
  connect(d->Runner, &qLapNavTaskRunner::progress, this, [this](double fraction, const QString&) {
    if (d->Busy)
    {
      d->Progress->setValue(static_cast<int>(std::lround(100.0 * fraction)));
    }
  });
}

qLapNavTaskRunner* qSlicerRegistrationWorkflowWidget::taskRunner() const
{
  return d->Runner;
}

void qSlicerRegistrationWorkflowWidget::setPedalSamplingInterval(int milliseconds)
{
  d->PedalTimer->setInterval(std::max(1, milliseconds));
}

void qSlicerRegistrationWorkflowWidget::setPedalKey(int key)
{
  d->PedalKey = key;
}

int qSlicerRegistrationWorkflowWidget::pedalKey() const
{
  return d->PedalKey;
}

void qSlicerRegistrationWorkflowWidget::setComputeProgressHook(std::function<void(double)> hook)
{
  d->ProgressHook = std::move(hook);
}

qMRMLNodeComboBox* qSlicerRegistrationWorkflowWidget::modelSelector() const
{
  return d->Model;
}

qMRMLNodeComboBox* qSlicerRegistrationWorkflowWidget::landmarksSelector() const
{
  return d->Landmarks;
}

int qSlicerRegistrationWorkflowWidget::shownStep() const
{
  return d->LastStep < 0 ? -1 : d->LastStep;
}

QString qSlicerRegistrationWorkflowWidget::stepText(int step) const
{
  return step >= 0 && step < StepCount ? d->Steps->item(step)->text() : QString();
}

bool qSlicerRegistrationWorkflowWidget::isStepTicked(int step) const
{
  return step >= 0 && step < StepCount && d->Workflow->GetParameterNode() && d->Workflow->GetCurrentStep() > step;
}

QString qSlicerRegistrationWorkflowWidget::instructionsText() const
{
  return d->Instructions->text();
}

QString qSlicerRegistrationWorkflowWidget::pointToAcquireText() const
{
  return d->Point->text();
}

QString qSlicerRegistrationWorkflowWidget::countsText() const
{
  return d->Counts->text();
}

QString qSlicerRegistrationWorkflowWidget::resultText(int step) const
{
  return step >= 0 && step < StepCount ? d->Results[step]->text() : QString();
}

QString qSlicerRegistrationWorkflowWidget::refinementText() const
{
  return d->Refinement->text();
}

QString qSlicerRegistrationWorkflowWidget::messageText() const
{
  return d->Message->text();
}

bool qSlicerRegistrationWorkflowWidget::messageIsRefusal() const
{
  return d->MessageRefusal;
}

bool qSlicerRegistrationWorkflowWidget::isBusy() const
{
  return d->Busy;
}

bool qSlicerRegistrationWorkflowWidget::isPedalDown() const
{
  return d->PedalDown;
}

int qSlicerRegistrationWorkflowWidget::strokeSampleCount() const
{
  return static_cast<int>(d->StrokeTips.size());
}

QPushButton* qSlicerRegistrationWorkflowWidget::startButton() const
{
  return d->Start;
}
QPushButton* qSlicerRegistrationWorkflowWidget::planButton() const
{
  return d->Plan;
}
QPushButton* qSlicerRegistrationWorkflowWidget::suggestButton() const
{
  return d->Suggest;
}
QPushButton* qSlicerRegistrationWorkflowWidget::startTimingButton() const
{
  return d->StartTiming;
}
QPushButton* qSlicerRegistrationWorkflowWidget::recordButton() const
{
  return d->Record;
}
QPushButton* qSlicerRegistrationWorkflowWidget::pedalButton() const
{
  return d->Pedal;
}
QPushButton* qSlicerRegistrationWorkflowWidget::registerButton() const
{
  return d->Register;
}
QPushButton* qSlicerRegistrationWorkflowWidget::storeButton() const
{
  return d->Store;
}
QPushButton* qSlicerRegistrationWorkflowWidget::skipButton() const
{
  return d->Skip;
}
QPushButton* qSlicerRegistrationWorkflowWidget::undoButton() const
{
  return d->Undo;
}
QProgressBar* qSlicerRegistrationWorkflowWidget::progressBar() const
{
  return d->Progress;
}

QString qSlicerRegistrationWorkflowWidget::pointerStatusText() const
{
  if (!d->Source)
  {
    return tr("Pointer: no tracker connected");
  }
  const std::optional<lapnav::tracking::ToolPose> pose = d->Source->LatestPose(d->ToolName.toStdString());
  if (!pose)
  {
    return tr("Pointer %1: not seen yet").arg(d->ToolName);
  }
  return pose->Valid ? tr("Pointer %1: seen, t = %2 s").arg(d->ToolName, Fixed(pose->Timestamp, 2)) :
                       tr("Pointer %1: out of view (last t = %2 s)").arg(d->ToolName, Fixed(pose->Timestamp, 2));
}

// --- scene and workflow ---

void qSlicerRegistrationWorkflowWidget::onMRMLEvent(vtkObject*, unsigned long event, void* clientData, void*)
{
  auto* self = static_cast<qSlicerRegistrationWorkflowWidget*>(clientData);
  if (event == vtkMRMLScene::EndImportEvent || event == vtkMRMLScene::EndCloseEvent ||
    event == vtkMRMLScene::NodeRemovedEvent)
  {
    // The workflow's parameter node may be gone (a scene was opened in its place).
    vtkMRMLScriptedModuleNode* current = self->d->Workflow->GetParameterNode();
    if (current && (!self->d->Scene || self->d->Scene->GetNodeByID(current->GetID()) != current))
    {
      self->d->Workflow->SetMRMLScene(nullptr);
      self->d->Workflow->SetMRMLScene(self->d->Scene);
      ++self->d->Generation;
    }
    if (event == vtkMRMLScene::EndImportEvent && !self->d->Workflow->GetParameterNode())
    {
      self->resumeWorkflow();
      return;
    }
  }
  self->scheduleUpdate();
}

void qSlicerRegistrationWorkflowWidget::scheduleUpdate()
{
  if (d->UpdateScheduled)
  {
    return;
  }
  d->UpdateScheduled = true;
  QTimer::singleShot(0, this, [this] {
    d->UpdateScheduled = false;
    this->updateFromLogic();
  });
}

void qSlicerRegistrationWorkflowWidget::setMRMLScene(vtkMRMLScene* scene)
{
  this->setPedalDown(false);
  ++d->Generation;
  d->Observations.RemoveAll();
  d->Scene = scene;
  d->Workflow->SetMRMLScene(nullptr);
  d->Workflow->SetMRMLScene(scene);
  d->Model->setMRMLScene(scene);
  d->Landmarks->setMRMLScene(scene);
  d->Observations.ObserveSceneContent(scene);
  d->Observations.Observe(d->Workflow, vtkCommand::ModifiedEvent);
  d->Message->clear();
  d->MessageRefusal = false;
  if (!this->resumeWorkflow())
  {
    this->updateFromLogic();
  }
}

bool qSlicerRegistrationWorkflowWidget::resumeWorkflow()
{
  vtkMRMLScriptedModuleNode* node = Logic::FindParameterNode(d->Scene);
  if (!node)
  {
    return false;
  }
  const bool resumed = d->Workflow->SetParameterNode(node);
  ++d->Generation;
  this->showResult(resumed, resumed ? tr("Resumed the workflow '%1' at %2.")
                                        .arg(QString::fromUtf8(node->GetName() ? node->GetName() : ""),
                                          StepTitle(d->Workflow->GetCurrentStep()).toLower()) :
                                      QString::fromStdString(d->Workflow->GetLastError()));
  return resumed;
}

bool qSlicerRegistrationWorkflowWidget::startWorkflow()
{
  auto* model = vtkMRMLModelNode::SafeDownCast(d->Model->currentNode());
  vtkMRMLScriptedModuleNode* node = model ? d->Workflow->StartWorkflow(model) : nullptr;
  ++d->Generation;
  this->showResult(node != nullptr,
    node ? tr("Workflow started on '%1'.").arg(QString::fromUtf8(model->GetName())) :
           (model ? QString::fromStdString(d->Workflow->GetLastError()) : tr("Choose the organ model first.")));
  return node != nullptr;
}

double qSlicerRegistrationWorkflowWidget::now() const
{
  // The pointer's clock when there is one, so the recordings and the step
  // times share it (TCT); else the panel's own.
  if (d->Source)
  {
    if (std::optional<lapnav::tracking::ToolPose> pose = d->Source->LatestPose(d->ToolName.toStdString()))
    {
      return pose->Timestamp;
    }
  }
  return d->Clock.elapsed() / 1000.0;
}

bool qSlicerRegistrationWorkflowWidget::readTip(double tip[3], double& timestamp, QString& problem) const
{
  if (!d->Source)
  {
    problem = tr("No tracker: connect the pointer's tracking source first.");
    return false;
  }
  const std::optional<lapnav::tracking::ToolPose> pose = d->Source->LatestPose(d->ToolName.toStdString());
  if (!pose || !pose->Valid)
  {
    problem = tr("The pointer (%1) is not seen by the tracker: nothing was recorded.").arg(d->ToolName);
    return false;
  }
  for (int k = 0; k < 3; ++k)
  {
    tip[k] = pose->Matrix(k, 3);
  }
  timestamp = pose->Timestamp;
  return true;
}

void qSlicerRegistrationWorkflowWidget::showResult(bool success, const QString& message)
{
  d->MessageRefusal = !success;
  d->Message->setText(message);
  d->Message->setStyleSheet(success ? "color: #1a5e1a" : "color: #c00000");
  this->updateFromLogic();
  emit this->actionDone(success, message);
}

bool qSlicerRegistrationWorkflowWidget::planLandmarks()
{
  auto* list = vtkMRMLMarkupsFiducialNode::SafeDownCast(d->Landmarks->currentNode());
  if (!list)
  {
    this->showResult(false, tr("Choose the list of landmarks picked on the model."));
    return false;
  }
  lapnav::registration::Points points;
  std::vector<std::string> labels;
  bool anyLabel = false;
  for (int i = 0; i < list->GetNumberOfControlPoints(); ++i)
  {
    if (list->GetNthControlPointPositionStatus(i) != vtkMRMLMarkupsNode::PositionDefined)
    {
      continue;
    }
    double p[3];
    list->GetNthControlPointPosition(i, p);
    points.emplace_back(p[0], p[1], p[2]);
    labels.push_back(list->GetNthControlPointLabel(i));
    anyLabel = anyLabel || !labels.back().empty();
  }
  if (!anyLabel)
  {
    labels.clear(); // the logic names them L1, L2, ...
  }
  const Logic::Result r = d->Workflow->PlanLandmarks(points, labels, this->now());
  this->showResult(r.Success, QString::fromStdString(r.Message));
  return r.Success;
}

bool qSlicerRegistrationWorkflowWidget::planSuggestedLandmarks()
{
  vtkMRMLModelNode* model = d->Workflow->GetModelNode();
  if (!model || !model->GetPolyData())
  {
    this->showResult(false, tr("Start the workflow on a model first."));
    return false;
  }
  std::vector<std::string> labels;
  lapnav::registration::Points points;
  try
  {
    points = lapnav::simulation::CharacteristicLandmarks(
      lapnav::registration::SurfaceFromPolyData(model->GetPolyData()), &labels);
  }
  catch (const std::exception& e)
  {
    this->showResult(false, QString::fromUtf8(e.what()));
    return false;
  }
  const Logic::Result r = d->Workflow->PlanLandmarks(points, labels, this->now());
  this->showResult(r.Success, QString::fromStdString(r.Message));
  return r.Success;
}

bool qSlicerRegistrationWorkflowWidget::startStepTiming()
{
  const Logic::Result r = d->Workflow->StartStep(this->now());
  this->showResult(r.Success, QString::fromStdString(r.Message));
  return r.Success;
}

bool qSlicerRegistrationWorkflowWidget::recordPoint()
{
  if (d->Busy)
  {
    return false;
  }
  double tip[3];
  double t = 0.0;
  QString problem;
  if (!this->readTip(tip, t, problem))
  {
    this->showResult(false, problem);
    return false;
  }
  const Eigen::Vector3d p(tip[0], tip[1], tip[2]);
  Logic::Result r;
  switch (d->Workflow->GetCurrentStep())
  {
    case Logic::LandmarkAcquisition:
      r = d->Workflow->AcquireLandmark(p, t);
      break;
    case Logic::FiducialStorage:
      r = d->Workflow->AcquireFiducial(p, t);
      break;
    case Logic::SecondaryRegistration:
      r = d->Workflow->ReacquireFiducial(p, t);
      break;
    default:
      // The logic says why no point is recorded in this step.
      r = d->Workflow->AcquireLandmark(p, t);
      break;
  }
  this->showResult(r.Success, QString::fromStdString(r.Message));
  return r.Success;
}

void qSlicerRegistrationWorkflowWidget::setPedalDown(bool down)
{
  if (down == d->PedalDown)
  {
    return;
  }
  if (down && (d->Busy || !d->Workflow->GetParameterNode()))
  {
    d->Pedal->setChecked(false);
    return;
  }
  d->PedalDown = down;
  {
    const QSignalBlocker block(d->Pedal);
    d->Pedal->setChecked(down);
  }
  if (down)
  {
    // Only poses newer than the press belong to the stroke.
    d->StrokeTips.clear();
    d->StrokeTimes.clear();
    d->LastSampleTime.reset();
    if (d->Source)
    {
      if (auto pose = d->Source->LatestPose(d->ToolName.toStdString()))
      {
        d->LastSampleTime = pose->Timestamp;
      }
    }
    d->PedalTimer->start();
    this->updateFromLogic();
    return;
  }
  d->PedalTimer->stop();
  if (d->StrokeTips.empty())
  {
    this->showResult(false, tr("The pedal was released before the pointer recorded anything: no stroke."));
    return;
  }
  const Logic::Result r = d->Workflow->AddSurfaceStroke(d->StrokeTips, d->StrokeTimes);
  d->StrokeTips.clear();
  d->StrokeTimes.clear();
  this->showResult(r.Success, QString::fromStdString(r.Message));
}

void qSlicerRegistrationWorkflowWidget::samplePointer()
{
  if (!d->PedalDown || !d->Source)
  {
    return;
  }
  const std::optional<lapnav::tracking::ToolPose> pose = d->Source->LatestPose(d->ToolName.toStdString());
  // Out of view, or the same pose as last time (the timer outpaces the
  // tracker). Equality, not order: a replayed or restarted tracker's clock
  // may go back, and its poses are still new.
  if (!pose || !pose->Valid || (d->LastSampleTime && pose->Timestamp == *d->LastSampleTime))
  {
    return;
  }
  d->LastSampleTime = pose->Timestamp;
  d->StrokeTips.emplace_back(pose->Matrix(0, 3), pose->Matrix(1, 3), pose->Matrix(2, 3));
  d->StrokeTimes.push_back(pose->Timestamp);
}

bool qSlicerRegistrationWorkflowWidget::registerStep()
{
  if (d->Busy)
  {
    return false;
  }
  const double t = this->now();
  Logic::Result r;
  switch (d->Workflow->GetCurrentStep())
  {
    case Logic::SurfaceAcquisition:
    {
      // Copies in on this thread, the ICP on the runner's, the result written back here.
      std::shared_ptr<Logic::PrimaryJob> job = d->Workflow->PreparePrimary(t, r);
      if (!job)
      {
        this->showResult(false, QString::fromStdString(r.Message));
        return false;
      }
      if (!d->Runner)
      {
        d->Runner = d->OwnRunner;
      }
      std::function<void(double)> hook = d->ProgressHook;
      QPointer<qSlicerRegistrationWorkflowWidget> self(this);
      const unsigned generation = d->Generation;
      const bool started = d->Runner->start(tr("Primary registration (ICP)"),
        [job, hook](const std::function<void(double, const QString&)>& progress) {
          Logic::ComputePrimaryJob(*job, [&](double fraction) {
            if (hook)
            {
              hook(fraction);
            }
            progress(fraction, QStringLiteral("ICP"));
          });
        },
        [self, generation](const QString& error) {
          if (self)
          {
            self->finishPrimary(error, generation);
          }
        });
      if (!started)
      {
        this->showResult(false, tr("Another long task is running: register again when it has finished."));
        return false;
      }
      d->PendingJob = job;
      d->Busy = true;
      d->Progress->setValue(0);
      d->Progress->setVisible(true);
      this->showResult(true, tr("Running the ICP on %1 surface points...").arg(job->SurfacePoints.size()));
      return true;
    }
    case Logic::SecondaryRegistration:
      r = d->Workflow->RegisterSecondary(t);
      break;
    default:
      // Initial alignment; in other steps the logic says why not.
      r = d->Workflow->RegisterInitialAlignment(t);
      break;
  }
  this->showResult(r.Success, QString::fromStdString(r.Message));
  return r.Success;
}

void qSlicerRegistrationWorkflowWidget::finishPrimary(const QString& error, unsigned generation)
{
  std::shared_ptr<Logic::PrimaryJob> job = std::move(d->PendingJob);
  d->Busy = false;
  if (d->Destroying)
  {
    return;
  }
  d->Progress->setVisible(false);
  Logic::Result r;
  if (generation != d->Generation)
  {
    r.Message = tr("The ICP result was dropped: another scene or workflow was opened while it ran.").toStdString();
  }
  else if (!error.isEmpty())
  {
    r.Message = error.toStdString();
  }
  else
  {
    // The logic refuses, changing nothing, when the workflow changed meanwhile.
    r = d->Workflow->ApplyPrimary(*job);
  }
  this->showResult(r.Success, QString::fromStdString(r.Message));
  emit this->primaryRegistrationFinished(r.Success);
}

bool qSlicerRegistrationWorkflowWidget::storeFiducials()
{
  if (d->Busy)
  {
    return false;
  }
  const Logic::Result r = d->Workflow->StoreAcquiredFiducials(this->now());
  this->showResult(r.Success, QString::fromStdString(r.Message));
  return r.Success;
}

bool qSlicerRegistrationWorkflowWidget::skipFiducial()
{
  if (d->Busy)
  {
    return false;
  }
  const Logic::Result r = d->Workflow->SkipFiducial(this->now());
  this->showResult(r.Success, QString::fromStdString(r.Message));
  return r.Success;
}

bool qSlicerRegistrationWorkflowWidget::undo()
{
  if (d->Busy)
  {
    return false;
  }
  const QString what = QString::fromStdString(d->Workflow->GetUndoDescription());
  const bool undone = d->Workflow->Undo();
  this->showResult(undone, undone ? tr("Undone: %1.").arg(what) : tr("Nothing to undo."));
  return undone;
}

bool qSlicerRegistrationWorkflowWidget::eventFilter(QObject* watched, QEvent* event)
{
  if (d->PedalKey != 0 && (event->type() == QEvent::KeyPress || event->type() == QEvent::KeyRelease) &&
    this->isVisible() && d->Workflow->GetCurrentStep() == Logic::SurfaceAcquisition && d->Workflow->GetParameterNode())
  {
    auto* key = static_cast<QKeyEvent*>(event);
    if (key->key() == d->PedalKey)
    {
      if (!key->isAutoRepeat())
      {
        this->setPedalDown(event->type() == QEvent::KeyPress);
      }
      return true;
    }
  }
  return QWidget::eventFilter(watched, event);
}

// --- what is shown ---

void qSlicerRegistrationWorkflowWidget::updateFromLogic()
{
  Logic* logic = d->Workflow;
  vtkMRMLScriptedModuleNode* node = logic->GetParameterNode();
  const bool has = node != nullptr;
  const int step = has ? logic->GetCurrentStep() : -1;
  const Logic::Settings settings = logic->GetSettings();
  const bool idle = !d->Busy;

  static_assert(StepCount == Logic::Complete, "the list shows every step before Complete");
  // A running workflow is not replaced by a stray click: a new one starts
  // only when there is none or it is complete.
  const bool canStart = !has || step == Logic::Complete;
  d->Start->setText(has ? tr("Start a new workflow") : tr("Start workflow"));
  if (has && d->Model->currentNode() != logic->GetModelNode() && !canStart)
  {
    const QSignalBlocker block(d->Model);
    d->Model->setCurrentNode(logic->GetModelNode());
  }

  for (int i = 0; i < StepCount; ++i)
  {
    QListWidgetItem* item = d->Steps->item(i);
    QString text = QStringLiteral("%1. %2").arg(i + 1).arg(StepTitle(i));
    QFont font = d->Steps->font();
    if (has && step > i)
    {
      const double tct = logic->GetTaskCompletionTime(static_cast<Logic::Step>(i));
      text = QStringLiteral("\u2713 ") + text + (tct >= 0 ? QStringLiteral("  (%1)").arg(TctText(tct)) : QString());
      item->setForeground(QColor(30, 110, 30));
      item->setBackground(Qt::NoBrush);
    }
    else if (has && step == i)
    {
      text = QStringLiteral("\u25B6 ") + text;
      font.setBold(true);
      item->setForeground(Qt::black);
      item->setBackground(QColor(255, 236, 160));
    }
    else
    {
      text = QStringLiteral("   ") + text;
      item->setForeground(QColor(110, 110, 110));
      item->setBackground(Qt::NoBrush);
    }
    item->setFont(font);
    item->setText(text);
  }

  d->Instructions->setText(has ? Instructions(step) :
                                 tr("Choose the organ model and start the workflow, or open a scene with a saved "
                                    "workflow to resume it."));
  d->PlanningBox->setVisible(has && step == Logic::Planning);

  // The point due next and the counts.
  QString point, counts;
  std::string nextLabel;
  int nextIndex = -1;
  vtkMRMLMarkupsFiducialNode* orderList = nullptr;
  if (has)
  {
    auto* planned = vtkMRMLMarkupsFiducialNode::SafeDownCast(logic->GetNode(Logic::PlannedLandmarksRole()));
    auto* acquired = vtkMRMLMarkupsFiducialNode::SafeDownCast(logic->GetNode(Logic::AcquiredLandmarksRole()));
    auto* fiducials = vtkMRMLMarkupsFiducialNode::SafeDownCast(logic->GetNode(Logic::AcquiredFiducialsRole()));
    auto* stored = vtkMRMLMarkupsFiducialNode::SafeDownCast(logic->GetNode(Logic::StoredFiducialsRole()));
    auto* reacquired = vtkMRMLMarkupsFiducialNode::SafeDownCast(logic->GetNode(Logic::ReacquiredFiducialsRole()));
    switch (step)
    {
      case Logic::Planning:
        counts = tr("At least %1 landmarks").arg(settings.MinimumLandmarks);
        break;
      case Logic::LandmarkAcquisition:
      {
        const int total = planned ? planned->GetNumberOfControlPoints() : 0;
        const int done = acquired ? acquired->GetNumberOfControlPoints() : 0;
        nextIndex = logic->GetNextLandmarkIndex();
        nextLabel = logic->GetNextLandmarkLabel();
        orderList = planned;
        point = nextIndex >= 0 ? tr("Touch landmark %1 of %2: %3")
                                   .arg(nextIndex + 1)
                                   .arg(total)
                                   .arg(QString::fromStdString(nextLabel)) :
                                 tr("All landmarks touched: register the initial alignment.");
        counts = tr("%1 / %2 landmarks acquired").arg(done).arg(total);
        break;
      }
      case Logic::SurfaceAcquisition:
      {
        const int n = logic->GetNumberOfSurfacePoints();
        point = d->PedalDown ? tr("Tracing: %1 pointer samples in this stroke").arg(d->StrokeTips.size()) :
                               (n >= settings.MinimumSurfacePoints ? tr("Enough points: register (ICP), or trace more.") :
                                                                     tr("Hold the pedal and trace the surface."));
        counts = tr("%1 / %2 surface points (ICP from %2)").arg(n).arg(settings.MinimumSurfacePoints);
        break;
      }
      case Logic::FiducialStorage:
      {
        const int done = fiducials ? fiducials->GetNumberOfControlPoints() : 0;
        point = done < settings.FiducialCount ?
          tr("Touch the top of marker %1 of %2").arg(done + 1).arg(settings.FiducialCount) :
          tr("All markers recorded: store them.");
        counts = tr("%1 / %2 fiducials recorded").arg(done).arg(settings.FiducialCount);
        break;
      }
      case Logic::SecondaryRegistration:
      {
        const int total = stored ? stored->GetNumberOfControlPoints() : 0;
        int done = 0, missing = 0;
        for (int i = 0; reacquired && i < reacquired->GetNumberOfControlPoints(); ++i)
        {
          (reacquired->GetNthControlPointPositionStatus(i) == vtkMRMLMarkupsNode::PositionMissing ? missing : done)++;
        }
        nextIndex = logic->GetNextFiducialIndex();
        nextLabel = logic->GetNextFiducialLabel();
        orderList = stored;
        point = nextIndex >= 0 ? tr("Touch fiducial %1 of %2: %3")
                                   .arg(nextIndex + 1)
                                   .arg(total)
                                   .arg(QString::fromStdString(nextLabel)) :
                                 tr("Every marker handled: register.");
        counts = tr("%1 / %2 fiducials re-acquired").arg(done).arg(total) +
          (missing > 0 ? tr(", %1 missing").arg(missing) : QString());
        break;
      }
      default:
        break;
    }
  }
  d->Point->setText(point);
  d->Point->setVisible(!point.isEmpty());
  d->Counts->setText(counts);
  d->Counts->setVisible(!counts.isEmpty());
  d->Pointer->setText(this->pointerStatusText());

  // The buttons of the step.
  const bool acquiring = has && (step == Logic::LandmarkAcquisition || step == Logic::FiducialStorage ||
                                  step == Logic::SecondaryRegistration);
  d->StartTiming->setVisible(has && step > Logic::Planning && step < Logic::Complete);
  d->Record->setVisible(acquiring);
  d->Pedal->setVisible(has && step == Logic::SurfaceAcquisition);
  d->Register->setVisible(has && (step == Logic::LandmarkAcquisition || step == Logic::SurfaceAcquisition ||
                                   step == Logic::SecondaryRegistration));
  d->Register->setText(step == Logic::SurfaceAcquisition ? tr("Register (ICP)") : tr("Register"));
  d->Store->setVisible(has && step == Logic::FiducialStorage);
  d->Skip->setVisible(has && step == Logic::SecondaryRegistration);
  for (QWidget* w : std::initializer_list<QWidget*>{ d->StartTiming, d->Record, d->Register, d->Store, d->Skip,
         d->Plan, d->Suggest, d->Landmarks })
  {
    w->setEnabled(idle && !d->PedalDown);
  }
  d->Pedal->setEnabled(idle);
  d->Pedal->setText(d->PedalDown ? tr("Pedal up: record the stroke") : tr("Pedal down: trace"));
  d->Model->setEnabled(idle && canStart);
  d->Start->setEnabled(idle && canStart && d->Model->currentNode() != nullptr);
  const QString undoWhat = QString::fromStdString(logic->GetUndoDescription());
  d->Undo->setEnabled(idle && !d->PedalDown && logic->GetNumberOfUndoSteps() > 0);
  d->Undo->setText(undoWhat.isEmpty() ? tr("Undo") : tr("Undo: %1").arg(undoWhat));

  // Each completed step's result.
  auto tct = [&](int i) {
    const double t = logic->GetTaskCompletionTime(static_cast<Logic::Step>(i));
    return t >= 0 ? QStringLiteral(", ") + TctText(t) : QString();
  };
  for (int i = 0; i < StepCount; ++i)
  {
    QString text;
    if (has && step > i)
    {
      switch (i)
      {
        case Logic::Planning:
        {
          auto* planned = vtkMRMLMarkupsFiducialNode::SafeDownCast(logic->GetNode(Logic::PlannedLandmarksRole()));
          text = tr("Planning: %1 landmarks").arg(planned ? planned->GetNumberOfControlPoints() : 0) + tct(i);
          break;
        }
        case Logic::LandmarkAcquisition:
          text = tr("Initial alignment: FRE %1 mm").arg(Fixed(logic->GetResult("initialAlignmentFre"), 2)) + tct(i);
          break;
        case Logic::SurfaceAcquisition:
          text = tr("Primary registration (ICP): RMS %1 mm on %2 points, %3 iterations")
                   .arg(Fixed(logic->GetResult("primaryRms"), 2))
                   .arg(Fixed(logic->GetResult("primarySurfacePoints"), 0))
                   .arg(Fixed(logic->GetResult("primaryIterations"), 0)) +
            tct(i);
          break;
        case Logic::FiducialStorage:
        {
          auto* stored = vtkMRMLMarkupsFiducialNode::SafeDownCast(logic->GetNode(Logic::StoredFiducialsRole()));
          text = tr("Fiducials: %1 stored, farthest %2 mm from the model")
                   .arg(stored ? stored->GetNumberOfControlPoints() : 0)
                   .arg(Fixed(logic->GetResult("storedFiducialMaximumDistance"), 2)) +
            tct(i);
          break;
        }
        case Logic::SecondaryRegistration:
          text = tr("Secondary registration: FRE %1 mm on %2 fiducials")
                   .arg(Fixed(logic->GetResult("secondaryFre"), 2))
                   .arg(Fixed(logic->GetResult("secondaryFiducialsUsed"), 0)) +
            tct(i);
          break;
        default:
          break;
      }
    }
    d->Results[i]->setText(text);
    d->Results[i]->setVisible(!text.isEmpty());
  }
  // The optional FFD refinement of the secondary registration (done by the logic's RefineSecondary).
  const double refinedRmse = has ? logic->GetResult("refinementRmseAfter") : std::nan("");
  QString refinement;
  if (std::isfinite(refinedRmse))
  {
    const double tctRefinement = logic->GetResult("tct.secondaryRefinement");
    refinement = tr("Refinement (FFD): RMSE %1 mm -> %2 mm")
                   .arg(Fixed(logic->GetResult("refinementRmseBefore"), 2), Fixed(refinedRmse, 2)) +
      (std::isfinite(tctRefinement) ? QStringLiteral(", ") + TctText(tctRefinement) : QString());
  }
  d->Refinement->setText(refinement);
  d->Refinement->setVisible(!refinement.isEmpty());

  // Follow the current parameter node and the nodes it keeps.
  d->Observations.RemoveAll();
  d->Observations.ObserveSceneContent(d->Scene);
  d->Observations.Observe(d->Workflow, vtkCommand::ModifiedEvent);
  if (node)
  {
    d->Observations.Observe(node, vtkCommand::ModifiedEvent);
    for (const char* role : { Logic::AcquiredLandmarksRole(), Logic::SurfacePointsRole(),
           Logic::AcquiredFiducialsRole(), Logic::ReacquiredFiducialsRole() })
    {
      d->Observations.Observe(logic->GetNode(role), vtkCommand::ModifiedEvent);
    }
  }

  // The point to touch, on the model as it is drawn (through the model's transforms).
  QString label;
  double world[3] = { std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::quiet_NaN(),
    std::numeric_limits<double>::quiet_NaN() };
  vtkMRMLModelNode* model = logic->GetModelNode();
  if (orderList && model && nextIndex >= 0 && nextIndex < orderList->GetNumberOfControlPoints())
  {
    double p[3];
    orderList->GetNthControlPointPosition(nextIndex, p);
    vtkNew<vtkGeneralTransform> toWorld;
    model->GetParentTransformToWorld(toWorld);
    toWorld->TransformPoint(p, world);
    label = QString::fromStdString(nextLabel);
  }
  const bool pointChanged = label != d->LastPointLabel ||
    (!label.isEmpty() && (world[0] != d->LastPoint[0] || world[1] != d->LastPoint[1] || world[2] != d->LastPoint[2]));
  if (pointChanged || (!d->PointSignalled && !label.isEmpty()))
  {
    d->LastPointLabel = label;
    std::copy(world, world + 3, d->LastPoint);
    d->PointSignalled = true;
    emit this->pointToAcquireChanged(label, world[0], world[1], world[2]);
  }
  if (step != d->LastStep)
  {
    d->LastStep = step;
    emit this->stepChanged(step);
  }
}
