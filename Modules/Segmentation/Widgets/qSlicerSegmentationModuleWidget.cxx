#include "qSlicerSegmentationModuleWidget.h"

#include "qLapNavTaskRunner.h"
#include "qMRMLNodeComboBox.h"
#include "qMRMLObservations.h"
#include "qMRMLSliceView.h"
#include "qMRMLThreeDView.h"
#include "vtkSlicerSegmentationLogic.h"

#include "LabelMapSurface.h"
#include "SeededSegmentation.h"
#include "SegmentationComparison.h"

#include "vtkMRMLDisplayNode.h"
#include "vtkMRMLLabelMapVolumeNode.h"
#include "vtkMRMLMarkupsFiducialNode.h"
#include "vtkMRMLModelNode.h"
#include "vtkMRMLModelStorageNode.h"
#include "vtkMRMLScalarVolumeNode.h"
#include "vtkMRMLScene.h"
#include "vtkMRMLSegmentationNode.h"

#include <QButtonGroup>
#include <QCheckBox>
#include <QComboBox>
#include <QDoubleSpinBox>
#include <QEvent>
#include <QFileDialog>
#include <QFileInfo>
#include <QFormLayout>
#include <QGroupBox>
#include <QHBoxLayout>
#include <QLabel>
#include <QLineEdit>
#include <QListWidget>
#include <QPainter>
#include <QPointer>
#include <QProgressBar>
#include <QPushButton>
#include <QRadioButton>
#include <QSpinBox>
#include <QVBoxLayout>

#include <vtkCommand.h>
#include <vtkImageData.h>
#include <vtkNew.h>
#include <vtkPolyData.h>
#include <vtkSmartPointer.h>
#include <vtkWeakPointer.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace seg = lapnav::segmentation;

namespace
{
const double NaN = std::numeric_limits<double>::quiet_NaN();

// Seed markers drawn over a slice view, which shows only the CT and the
// outlines: a transparent child of the same size, mapping RAS to the widget
// the way the view draws its slice (square pixels, centred, whole slice).
class SeedOverlay : public QWidget
{
public:
  SeedOverlay(qMRMLSliceView* view) : QWidget(view), View(view)
  {
    this->setAttribute(Qt::WA_TransparentForMouseEvents);
    this->setAttribute(Qt::WA_NoSystemBackground);
    this->resize(view->size());
    view->installEventFilter(this);
  }
  vtkWeakPointer<vtkMRMLMarkupsFiducialNode> Foreground;
  vtkWeakPointer<vtkMRMLMarkupsFiducialNode> Background;

protected:
  bool eventFilter(QObject* object, QEvent* event) override
  {
    if (object == this->View && event->type() == QEvent::Resize)
    {
      this->resize(this->View->size());
    }
    return false;
  }
  void paintEvent(QPaintEvent*) override
  {
    const QImage slice = this->View->sliceImage();
    if (slice.isNull())
    {
      return;
    }
    const double scale = std::min(static_cast<double>(this->View->width()) / slice.width(),
      static_cast<double>(this->View->height()) / slice.height());
    const QPointF origin((this->View->width() - slice.width() * scale) / 2, (this->View->height() - slice.height() * scale) / 2);
    QPainter painter(this);
    painter.setRenderHint(QPainter::Antialiasing);
    // Seeds within half a slice of the plane: the view's own pixel-to-RAS
    // of the projected pixel is the point on the plane.
    auto draw = [&](vtkMRMLMarkupsFiducialNode* node, const QColor& colour) {
      if (!node)
      {
        return;
      }
      for (int i = 0; i < node->GetNumberOfControlPoints(); ++i)
      {
        double p[3];
        node->GetNthControlPointPositionWorld(i, p);
        const std::array<double, 2> pixel = this->View->rasToPixel({ p[0], p[1], p[2] });
        const std::array<double, 3> onPlane = this->View->pixelToRas(pixel[0], pixel[1]);
        const double off = std::abs(onPlane[0] - p[0]) + std::abs(onPlane[1] - p[1]) + std::abs(onPlane[2] - p[2]);
        const QPointF at(origin.x() + (pixel[0] + 0.5) * scale, origin.y() + (pixel[1] + 0.5) * scale);
        const bool inPlane = off < 2.0;
        // Seeds on other slices: hollow, where they lie in projection.
        QColor faint = colour;
        faint.setAlpha(170);
        painter.setPen(QPen(inPlane ? colour : faint, inPlane ? 2.0 : 1.5));
        painter.setBrush(inPlane ? QBrush(colour) : Qt::NoBrush);
        painter.drawEllipse(at, 4.0, 4.0);
        if (inPlane)
        {
          painter.drawText(at + QPointF(6, -6), QString::fromStdString(node->GetNthControlPoint(i)->Label));
        }
      }
    };
    draw(this->Foreground, QColor(60, 220, 60));
    draw(this->Background, QColor(80, 160, 255));
  }

private:
  qMRMLSliceView* View;
};

// What the worker computes from copies: the label map, its surface and the
// comparison with the reference, all on the CT's grid.
struct RunOutput
{
  seg::SeededSegmentationResult Algorithm;
  vtkSmartPointer<vtkPolyData> Surface;
  bool HasComparison = false;
  seg::SegmentationComparison Comparison;
};
} // namespace

struct qSlicerSegmentationModuleWidget::Private
{
  qSlicerSegmentationModuleWidget* Q = nullptr;
  vtkNew<vtkSlicerSegmentationLogic> Logic;
  vtkSmartPointer<vtkMRMLScene> Scene;
  qMRMLObservations Observations{ &Private::OnSeedsModified, this };

  qMRMLNodeComboBox* Volume = nullptr;
  qMRMLNodeComboBox* Reference = nullptr;
  QSpinBox* ReferenceLabel = nullptr;
  QComboBox* Method = nullptr;
  QComboBox* Organ = nullptr;
  QCheckBox* Contrast = nullptr;
  QDoubleSpinBox* SeedRadius = nullptr;
  QDoubleSpinBox* SeedTolerance = nullptr;
  QDoubleSpinBox* EdgeScale = nullptr;
  QSpinBox* LevelSetIterations = nullptr;
  QDoubleSpinBox* RoiMargin = nullptr;
  QLabel* RoiText = nullptr;
  QLineEdit* SegmentName = nullptr;
  QRadioButton* ForegroundMode = nullptr;
  QRadioButton* BackgroundMode = nullptr;
  QListWidget* SeedList = nullptr;
  QPushButton* RemoveLast = nullptr;
  QPushButton* Clear = nullptr;
  QPushButton* Run = nullptr;
  QProgressBar* Progress = nullptr;
  QLabel* Result = nullptr;
  QLabel* Status = nullptr;
  QComboBox* ExportFormat = nullptr;
  QPushButton* Export = nullptr;

  qLapNavTaskRunner* OwnRunner = nullptr;
  QPointer<qLapNavTaskRunner> Runner;
  QPointer<qMRMLSliceView> SliceView;
  QPointer<SeedOverlay> Overlay;
  QPointer<qMRMLThreeDView> ThreeDView;
  QMetaObject::Connection ClickConnection;

  vtkSmartPointer<vtkMRMLMarkupsFiducialNode> Seeds;
  vtkSmartPointer<vtkMRMLMarkupsFiducialNode> BackgroundSeeds;
  vtkSmartPointer<vtkMRMLSegmentationNode> Segmentation;
  vtkSmartPointer<vtkMRMLModelNode> Model;
  seg::SeededSegmentationOptions Preset = seg::SegmentationPreset("kidney", false);
  bool HasRoi = false;
  seg::RasBox Roi;
  double VolumeMl = NaN;
  double Dice = NaN;
  std::function<void()> WorkerHook;
  bool Running = false;

  static void OnSeedsModified(vtkObject*, unsigned long, void* clientData, void*)
  {
    auto* self = static_cast<Private*>(clientData);
    self->RefreshSeedList();
  }

  vtkMRMLMarkupsFiducialNode* SeedNodeFor(bool background, bool create)
  {
    vtkSmartPointer<vtkMRMLMarkupsFiducialNode>& node = background ? this->BackgroundSeeds : this->Seeds;
    if (node && this->Scene && this->Scene->IsNodePresent(node))
    {
      return node;
    }
    node = nullptr;
    if (!create || !this->Scene)
    {
      return nullptr;
    }
    node = vtkMRMLMarkupsFiducialNode::SafeDownCast(
      this->Scene->AddNewNodeByClass("vtkMRMLMarkupsFiducialNode", background ? "BackgroundSeeds" : "Seeds"));
    this->ObserveSeeds();
    return node;
  }

  void ObserveSeeds()
  {
    this->Observations.RemoveAll();
    // A seed list deleted elsewhere (the data panel) leaves the list too.
    this->Observations.ObserveSceneContent(this->Scene);
    this->Observations.Observe(this->Seeds, vtkCommand::ModifiedEvent);
    this->Observations.Observe(this->BackgroundSeeds, vtkCommand::ModifiedEvent);
    this->RefreshSeedList();
  }

  void RefreshSeedList()
  {
    this->SeedList->clear();
    vtkMRMLMarkupsFiducialNode* foreground = this->SeedNodeFor(false, false);
    vtkMRMLMarkupsFiducialNode* backgroundNode = this->SeedNodeFor(true, false);
    for (vtkMRMLMarkupsFiducialNode* node : { foreground, backgroundNode })
    {
      if (!node)
      {
        continue;
      }
      const bool background = node == backgroundNode;
      for (int i = 0; i < node->GetNumberOfControlPoints(); ++i)
      {
        double p[3];
        node->GetNthControlPointPositionWorld(i, p);
        auto* item = new QListWidgetItem(QString("%1 %2: %3, %4, %5")
                                           .arg(background ? tr("background") : tr("organ"))
                                           .arg(QString::fromStdString(node->GetNthControlPoint(i)->Label))
                                           .arg(p[0], 0, 'f', 1)
                                           .arg(p[1], 0, 'f', 1)
                                           .arg(p[2], 0, 'f', 1));
        item->setForeground(background ? QColor(40, 100, 200) : QColor(20, 130, 20));
        this->SeedList->addItem(item);
      }
    }
    if (this->Overlay)
    {
      this->Overlay->Foreground = foreground;
      this->Overlay->Background = backgroundNode;
      this->Overlay->update();
    }
    this->UpdateButtons();
  }

  void UpdateButtons()
  {
    vtkMRMLMarkupsFiducialNode* foreground = this->SeedNodeFor(false, false);
    vtkMRMLMarkupsFiducialNode* background = this->SeedNodeFor(true, false);
    const bool hasSeeds = foreground && foreground->GetNumberOfControlPoints() > 0;
    const bool hasAny = hasSeeds || (background && background->GetNumberOfControlPoints() > 0);
    this->Run->setEnabled(!this->Running && hasSeeds && this->Volume->currentNode());
    this->RemoveLast->setEnabled(!this->Running && hasAny);
    this->Clear->setEnabled(!this->Running && hasAny);
    this->Export->setEnabled(!this->Running && this->Model && this->Scene && this->Scene->IsNodePresent(this->Model));
  }

  static QString tr(const char* text) { return qSlicerSegmentationModuleWidget::tr(text); }

  void ApplyPresetToControls()
  {
    this->SeedRadius->setValue(this->Preset.SeedRadius);
    this->SeedTolerance->setValue(this->Preset.SeedToleranceHu);
    this->EdgeScale->setValue(this->Preset.EdgeScaleHu);
    this->LevelSetIterations->setValue(this->Preset.LevelSetIterations);
    this->RoiMargin->setValue(this->Preset.DefaultRoiMargin);
  }

  void ShowVolume()
  {
    if (this->SliceView)
    {
      auto* volume = vtkMRMLScalarVolumeNode::SafeDownCast(this->Volume->currentNode());
      this->SliceView->setVolumeNode(volume);
    }
    this->UpdateButtons();
  }
};

qSlicerSegmentationModuleWidget::qSlicerSegmentationModuleWidget(QWidget* parent) : QWidget(parent), d(new Private)
{
  d->Q = this;
  d->OwnRunner = new qLapNavTaskRunner(this);
  d->Runner = d->OwnRunner;
  auto* layout = new QVBoxLayout(this);

  auto* input = new QGroupBox(tr("Input"), this);
  auto* inputForm = new QFormLayout(input);
  d->Volume = new qMRMLNodeComboBox(input);
  d->Volume->setNodeTypes({ "vtkMRMLScalarVolumeNode" });
  auto* loadVolume = new QPushButton(tr("Load CT..."), input);
  auto* volumeRow = new QHBoxLayout;
  volumeRow->addWidget(d->Volume, 1);
  volumeRow->addWidget(loadVolume);
  inputForm->addRow(tr("CT volume:"), volumeRow);
  d->Reference = new qMRMLNodeComboBox(input);
  d->Reference->setNodeTypes({ "vtkMRMLLabelMapVolumeNode" });
  d->Reference->setNoneEnabled(true);
  auto* loadReference = new QPushButton(tr("Load..."), input);
  d->ReferenceLabel = new QSpinBox(input);
  d->ReferenceLabel->setRange(1, 1000);
  d->ReferenceLabel->setValue(3);
  d->ReferenceLabel->setToolTip(tr("Label value of the organ in the reference (TotalSegmentator: 2 kidney_right, 3 kidney_left)"));
  auto* referenceRow = new QHBoxLayout;
  referenceRow->addWidget(d->Reference, 1);
  referenceRow->addWidget(new QLabel(tr("label"), input));
  referenceRow->addWidget(d->ReferenceLabel);
  referenceRow->addWidget(loadReference);
  inputForm->addRow(tr("Reference (Dice):"), referenceRow);
  d->SegmentName = new QLineEdit(tr("kidney"), input);
  inputForm->addRow(tr("Segment name:"), d->SegmentName);
  layout->addWidget(input);

  auto* method = new QGroupBox(tr("Method"), this);
  auto* methodForm = new QFormLayout(method);
  d->Method = new QComboBox(method);
  d->Method->addItem(tr("Random walker (Grady 2006)"), QString("random-walker"));
  d->Method->addItem(tr("Fast marching + level set"), QString("level-set"));
  methodForm->addRow(tr("Method:"), d->Method);
  d->Organ = new QComboBox(method);
  d->Organ->addItem(tr("kidney"), QString("kidney"));
  d->Organ->addItem(tr("liver"), QString("liver"));
  d->Contrast = new QCheckBox(tr("contrast (portal venous)"), method);
  auto* presetRow = new QHBoxLayout;
  presetRow->addWidget(d->Organ, 1);
  presetRow->addWidget(d->Contrast);
  methodForm->addRow(tr("Preset:"), presetRow);
  auto spin = [method](double low, double high, int decimals, const QString& suffix) {
    auto* box = new QDoubleSpinBox(method);
    box->setRange(low, high);
    box->setDecimals(decimals);
    box->setSuffix(suffix);
    return box;
  };
  d->SeedRadius = spin(0.5, 100.0, 1, tr(" mm"));
  d->SeedTolerance = spin(0.0, 1000.0, 1, tr(" HU"));
  d->EdgeScale = spin(0.1, 1000.0, 1, tr(" HU"));
  d->LevelSetIterations = new QSpinBox(method);
  d->LevelSetIterations->setRange(0, 5000);
  d->RoiMargin = spin(0.0, 300.0, 1, tr(" mm"));
  auto* seedRow = new QHBoxLayout;
  seedRow->addWidget(d->SeedRadius);
  seedRow->addWidget(new QLabel(tr("within"), method));
  seedRow->addWidget(d->SeedTolerance);
  methodForm->addRow(tr("Seed region radius:"), seedRow);
  methodForm->addRow(tr("Edge scale (random walker):"), d->EdgeScale);
  methodForm->addRow(tr("Iterations (level set):"), d->LevelSetIterations);
  d->RoiText = new QLabel(method);
  d->RoiText->setWordWrap(true);
  methodForm->addRow(tr("ROI margin:"), d->RoiMargin);
  methodForm->addRow(tr("ROI:"), d->RoiText);
  layout->addWidget(method);

  auto* seeds = new QGroupBox(tr("Seeds (click in the slice view)"), this);
  auto* seedLayout = new QVBoxLayout(seeds);
  auto* modeRow = new QHBoxLayout;
  d->ForegroundMode = new QRadioButton(tr("Organ"), seeds);
  d->BackgroundMode = new QRadioButton(tr("Background"), seeds);
  d->ForegroundMode->setChecked(true);
  auto* modes = new QButtonGroup(seeds);
  modes->addButton(d->ForegroundMode, ForegroundSeeds);
  modes->addButton(d->BackgroundMode, BackgroundSeeds);
  d->RemoveLast = new QPushButton(tr("Remove last"), seeds);
  d->Clear = new QPushButton(tr("Clear"), seeds);
  modeRow->addWidget(d->ForegroundMode);
  modeRow->addWidget(d->BackgroundMode);
  modeRow->addStretch(1);
  modeRow->addWidget(d->RemoveLast);
  modeRow->addWidget(d->Clear);
  seedLayout->addLayout(modeRow);
  d->SeedList = new QListWidget(seeds);
  d->SeedList->setMinimumHeight(60);
  seedLayout->addWidget(d->SeedList, 1);
  layout->addWidget(seeds, 1);

  d->Run = new QPushButton(tr("Segment"), this);
  layout->addWidget(d->Run);
  d->Progress = new QProgressBar(this);
  d->Progress->setRange(0, 1000);
  d->Progress->setValue(0);
  d->Progress->setFormat(tr("idle"));
  layout->addWidget(d->Progress);
  d->Result = new QLabel(tr("Load a CT, click seeds inside the organ, press Segment."), this);
  d->Result->setWordWrap(true);
  d->Result->setTextInteractionFlags(Qt::TextSelectableByMouse);
  layout->addWidget(d->Result);
  auto* exportRow = new QHBoxLayout;
  d->ExportFormat = new QComboBox(this);
  for (const char* format : { "stl", "obj", "vtp", "ply", "vtk" })
  {
    d->ExportFormat->addItem(QString(format).toUpper(), QString(format));
  }
  d->Export = new QPushButton(tr("Export surface..."), this);
  exportRow->addWidget(d->ExportFormat);
  exportRow->addWidget(d->Export, 1);
  layout->addLayout(exportRow);
  d->Status = new QLabel(this);
  d->Status->setWordWrap(true);
  d->Status->setTextInteractionFlags(Qt::TextSelectableByMouse);
  layout->addWidget(d->Status);

  d->ApplyPresetToControls();
  this->clearRoi();
  d->UpdateButtons();

  connect(loadVolume, &QPushButton::clicked, this, &qSlicerSegmentationModuleWidget::browseVolume);
  connect(loadReference, &QPushButton::clicked, this, &qSlicerSegmentationModuleWidget::browseReference);
  connect(d->Volume, &qMRMLNodeComboBox::currentNodeChanged, this, [this](vtkMRMLNode*) { d->ShowVolume(); });
  connect(d->Organ, QOverload<int>::of(&QComboBox::currentIndexChanged), this,
    [this](int) { this->setPreset(d->Organ->currentData().toString(), d->Contrast->isChecked()); });
  connect(d->Contrast, &QCheckBox::toggled, this,
    [this](bool on) { this->setPreset(d->Organ->currentData().toString(), on); });
  connect(modes, &QButtonGroup::idClicked, this,
    [this](int id) { this->setSeedMode(static_cast<SeedMode>(id)); });
  connect(d->RemoveLast, &QPushButton::clicked, this, &qSlicerSegmentationModuleWidget::removeLastSeed);
  connect(d->Clear, &QPushButton::clicked, this, &qSlicerSegmentationModuleWidget::clearSeeds);
  connect(d->Run, &QPushButton::clicked, this, &qSlicerSegmentationModuleWidget::run);
  connect(d->Export, &QPushButton::clicked, this, &qSlicerSegmentationModuleWidget::browseExport);
}

qSlicerSegmentationModuleWidget::~qSlicerSegmentationModuleWidget()
{
  // A running task captures `d`: let it finish before the panel goes.
  if (d->Runner && d->Running)
  {
    d->Runner->waitForFinished(60000);
  }
  d->Observations.RemoveAll();
}

vtkSlicerSegmentationLogic* qSlicerSegmentationModuleWidget::logic() const { return d->Logic; }
vtkMRMLScene* qSlicerSegmentationModuleWidget::mrmlScene() const { return d->Scene; }
qMRMLNodeComboBox* qSlicerSegmentationModuleWidget::volumeSelector() const { return d->Volume; }
qMRMLNodeComboBox* qSlicerSegmentationModuleWidget::referenceSelector() const { return d->Reference; }
qLapNavTaskRunner* qSlicerSegmentationModuleWidget::taskRunner() const { return d->Runner; }
qMRMLSliceView* qSlicerSegmentationModuleWidget::sliceView() const { return d->SliceView; }
QProgressBar* qSlicerSegmentationModuleWidget::progressBar() const { return d->Progress; }
QPushButton* qSlicerSegmentationModuleWidget::runButton() const { return d->Run; }
QPushButton* qSlicerSegmentationModuleWidget::exportButton() const { return d->Export; }

vtkMRMLScalarVolumeNode* qSlicerSegmentationModuleWidget::volumeNode() const
{
  return vtkMRMLScalarVolumeNode::SafeDownCast(d->Volume->currentNode());
}

vtkMRMLMarkupsFiducialNode* qSlicerSegmentationModuleWidget::seedNode() const { return d->SeedNodeFor(false, false); }
vtkMRMLMarkupsFiducialNode* qSlicerSegmentationModuleWidget::backgroundSeedNode() const
{
  return d->SeedNodeFor(true, false);
}

vtkMRMLSegmentationNode* qSlicerSegmentationModuleWidget::segmentationNode() const
{
  return d->Segmentation && d->Scene && d->Scene->IsNodePresent(d->Segmentation) ? d->Segmentation.GetPointer() : nullptr;
}

vtkMRMLModelNode* qSlicerSegmentationModuleWidget::modelNode() const
{
  return d->Model && d->Scene && d->Scene->IsNodePresent(d->Model) ? d->Model.GetPointer() : nullptr;
}

qSlicerSegmentationModuleWidget::SeedMode qSlicerSegmentationModuleWidget::seedMode() const
{
  return d->BackgroundMode->isChecked() ? BackgroundSeeds : ForegroundSeeds;
}

seg::SeededSegmentationOptions qSlicerSegmentationModuleWidget::currentOptions() const
{
  seg::SeededSegmentationOptions options = d->Preset;
  options.Method = seg::SegmentationMethodFromName(d->Method->currentData().toString().toStdString());
  options.SeedRadius = d->SeedRadius->value();
  options.SeedToleranceHu = d->SeedTolerance->value();
  options.EdgeScaleHu = d->EdgeScale->value();
  options.LevelSetIterations = d->LevelSetIterations->value();
  options.DefaultRoiMargin = d->RoiMargin->value();
  options.HasRoi = d->HasRoi;
  options.Roi = d->Roi;
  for (vtkMRMLMarkupsFiducialNode* node : { this->seedNode(), this->backgroundSeedNode() })
  {
    if (!node)
    {
      continue;
    }
    std::vector<Eigen::Vector3d>& list = node == this->seedNode() ? options.ForegroundSeeds : options.BackgroundSeeds;
    for (int i = 0; i < node->GetNumberOfControlPoints(); ++i)
    {
      double p[3];
      node->GetNthControlPointPositionWorld(i, p);
      list.emplace_back(p[0], p[1], p[2]);
    }
  }
  return options;
}

QString qSlicerSegmentationModuleWidget::resultText() const { return d->Result->text(); }
QString qSlicerSegmentationModuleWidget::statusText() const { return d->Status->text(); }
double qSlicerSegmentationModuleWidget::lastVolumeMl() const { return d->VolumeMl; }
double qSlicerSegmentationModuleWidget::lastDice() const { return d->Dice; }
bool qSlicerSegmentationModuleWidget::isRunning() const { return d->Running; }

void qSlicerSegmentationModuleWidget::setWorkerHook(std::function<void()> hook)
{
  d->WorkerHook = std::move(hook);
}

void qSlicerSegmentationModuleWidget::setMRMLScene(vtkMRMLScene* scene)
{
  if (d->Running && d->Runner)
  {
    d->Runner->waitForFinished(60000);
  }
  d->Scene = scene;
  d->Logic->SetMRMLScene(scene);
  d->Volume->setMRMLScene(scene);
  d->Reference->setMRMLScene(scene);
  d->Seeds = nullptr;
  d->BackgroundSeeds = nullptr;
  d->Segmentation = nullptr;
  d->Model = nullptr;
  // Seed lists of a loaded scene are picked up by name.
  if (scene)
  {
    d->Seeds = vtkMRMLMarkupsFiducialNode::SafeDownCast(scene->GetFirstNodeByName("Seeds"));
    d->BackgroundSeeds = vtkMRMLMarkupsFiducialNode::SafeDownCast(scene->GetFirstNodeByName("BackgroundSeeds"));
  }
  d->ObserveSeeds();
  d->ShowVolume();
}

void qSlicerSegmentationModuleWidget::setSliceView(qMRMLSliceView* view)
{
  if (d->SliceView)
  {
    disconnect(d->ClickConnection);
    delete d->Overlay;
  }
  d->SliceView = view;
  if (!view)
  {
    return;
  }
  d->ClickConnection = connect(view, &qMRMLSliceView::positionClicked, this, &qSlicerSegmentationModuleWidget::addSeedAt);
  d->Overlay = new SeedOverlay(view);
  d->Overlay->show();
  connect(view, &qMRMLSliceView::sliceChanged, d->Overlay.data(), QOverload<>::of(&QWidget::update));
  d->ObserveSeeds();
  d->ShowVolume();
  if (this->segmentationNode())
  {
    view->setSegmentationNode(this->segmentationNode());
  }
}

void qSlicerSegmentationModuleWidget::setThreeDView(qMRMLThreeDView* view)
{
  d->ThreeDView = view;
}

void qSlicerSegmentationModuleWidget::setTaskRunner(qLapNavTaskRunner* runner)
{
  d->Runner = runner ? runner : d->OwnRunner;
}

bool qSlicerSegmentationModuleWidget::loadVolume(const QString& path)
{
  try
  {
    vtkMRMLScalarVolumeNode* volume =
      d->Logic->LoadVolume(path.toStdString(), QFileInfo(path).completeBaseName().section('.', 0, 0).toStdString());
    d->Volume->setCurrentNode(volume);
    d->Status->setText(tr("Loaded %1.").arg(QFileInfo(path).fileName()));
    d->ShowVolume();
    if (d->SliceView)
    {
      double low = 0, high = 0;
      d->SliceView->sliceOffsetRange(low, high);
      d->SliceView->setSliceOffset(0.5 * (low + high));
    }
    emit this->volumeLoaded(volume);
    return true;
  }
  catch (const std::exception& e)
  {
    d->Status->setText(tr("Not loaded: %1").arg(QString::fromLocal8Bit(e.what())));
    return false;
  }
}

bool qSlicerSegmentationModuleWidget::loadReference(const QString& path)
{
  try
  {
    vtkMRMLScalarVolumeNode* labels = d->Logic->LoadVolume(
      path.toStdString(), QFileInfo(path).completeBaseName().section('.', 0, 0).toStdString() + "_reference", true);
    d->Reference->setCurrentNode(labels);
    d->Status->setText(tr("Loaded the reference %1.").arg(QFileInfo(path).fileName()));
    return true;
  }
  catch (const std::exception& e)
  {
    d->Status->setText(tr("Not loaded: %1").arg(QString::fromLocal8Bit(e.what())));
    return false;
  }
}

void qSlicerSegmentationModuleWidget::browseVolume()
{
  const QString path = QFileDialog::getOpenFileName(this, tr("Load CT"), QString(),
    tr("Volumes (*.nii *.nii.gz *.nrrd *.nhdr *.mha *.mhd *.dcm);;All files (*)"));
  if (!path.isEmpty())
  {
    this->loadVolume(path);
  }
}

void qSlicerSegmentationModuleWidget::browseReference()
{
  const QString path = QFileDialog::getOpenFileName(this, tr("Load reference label map"), QString(),
    tr("Label maps (*.nii *.nii.gz *.nrrd *.seg.nrrd *.mha);;All files (*)"));
  if (!path.isEmpty())
  {
    this->loadReference(path);
  }
}

void qSlicerSegmentationModuleWidget::setSeedMode(SeedMode mode)
{
  (mode == BackgroundSeeds ? d->BackgroundMode : d->ForegroundMode)->setChecked(true);
}

void qSlicerSegmentationModuleWidget::addSeedAt(double r, double a, double s)
{
  if (this->seedMode() == BackgroundSeeds)
  {
    this->addBackgroundSeed(r, a, s);
  }
  else
  {
    this->addForegroundSeed(r, a, s);
  }
}

void qSlicerSegmentationModuleWidget::addForegroundSeed(double r, double a, double s)
{
  if (d->Running || !d->Scene || !std::isfinite(r) || !std::isfinite(a) || !std::isfinite(s))
  {
    return;
  }
  const double p[3] = { r, a, s };
  d->SeedNodeFor(false, true)->AddControlPoint(p);
  emit this->seedsChanged();
}

void qSlicerSegmentationModuleWidget::addBackgroundSeed(double r, double a, double s)
{
  if (d->Running || !d->Scene || !std::isfinite(r) || !std::isfinite(a) || !std::isfinite(s))
  {
    return;
  }
  const double p[3] = { r, a, s };
  d->SeedNodeFor(true, true)->AddControlPoint(p);
  emit this->seedsChanged();
}

void qSlicerSegmentationModuleWidget::removeLastSeed()
{
  vtkMRMLMarkupsFiducialNode* node =
    this->seedMode() == BackgroundSeeds ? this->backgroundSeedNode() : this->seedNode();
  if (!d->Running && node && node->GetNumberOfControlPoints() > 0)
  {
    node->RemoveNthControlPoint(node->GetNumberOfControlPoints() - 1);
    emit this->seedsChanged();
  }
}

void qSlicerSegmentationModuleWidget::clearSeeds()
{
  if (d->Running)
  {
    return;
  }
  for (vtkMRMLMarkupsFiducialNode* node : { this->seedNode(), this->backgroundSeedNode() })
  {
    if (node)
    {
      node->RemoveAllControlPoints();
    }
  }
  emit this->seedsChanged();
}

void qSlicerSegmentationModuleWidget::setMethod(const QString& method)
{
  const int index = d->Method->findData(method);
  if (index >= 0)
  {
    d->Method->setCurrentIndex(index);
  }
}

void qSlicerSegmentationModuleWidget::setPreset(const QString& organ, bool contrast)
{
  try
  {
    d->Preset = seg::SegmentationPreset(organ.toStdString(), contrast);
  }
  catch (const std::exception& e)
  {
    d->Status->setText(QString::fromLocal8Bit(e.what()));
    return;
  }
  const QSignalBlocker organBlocker(d->Organ), contrastBlocker(d->Contrast);
  d->Organ->setCurrentIndex(std::max(0, d->Organ->findData(organ)));
  d->Contrast->setChecked(contrast);
  d->ApplyPresetToControls();
}

void qSlicerSegmentationModuleWidget::setRoi(double rMin, double rMax, double aMin, double aMax, double sMin, double sMax)
{
  d->HasRoi = true;
  d->Roi.Minimum = Eigen::Vector3d(std::min(rMin, rMax), std::min(aMin, aMax), std::min(sMin, sMax));
  d->Roi.Maximum = Eigen::Vector3d(std::max(rMin, rMax), std::max(aMin, aMax), std::max(sMin, sMax));
  d->RoiMargin->setEnabled(false);
  d->RoiText->setText(tr("R %1..%2, A %3..%4, S %5..%6 mm")
                        .arg(d->Roi.Minimum.x(), 0, 'f', 0).arg(d->Roi.Maximum.x(), 0, 'f', 0)
                        .arg(d->Roi.Minimum.y(), 0, 'f', 0).arg(d->Roi.Maximum.y(), 0, 'f', 0)
                        .arg(d->Roi.Minimum.z(), 0, 'f', 0).arg(d->Roi.Maximum.z(), 0, 'f', 0));
}

void qSlicerSegmentationModuleWidget::clearRoi()
{
  d->HasRoi = false;
  d->RoiMargin->setEnabled(true);
  d->RoiText->setText(tr("the seeds' box grown by the margin"));
}

void qSlicerSegmentationModuleWidget::setReferenceLabel(int label)
{
  d->ReferenceLabel->setValue(label);
}

void qSlicerSegmentationModuleWidget::setSegmentName(const QString& name)
{
  d->SegmentName->setText(name);
}

bool qSlicerSegmentationModuleWidget::run()
{
  vtkMRMLScalarVolumeNode* ct = this->volumeNode();
  if (d->Running || !d->Runner || d->Runner->isRunning())
  {
    d->Status->setText(tr("Another task is running."));
    return false;
  }
  if (!d->Scene || !ct || !ct->GetImageData())
  {
    d->Result->setText(tr("Not segmented: load or choose a CT volume."));
    emit this->segmentationFinished(false);
    return false;
  }
  seg::SeededSegmentationOptions options;
  try
  {
    options = this->currentOptions();
  }
  catch (const std::exception& e)
  {
    d->Result->setText(tr("Not segmented: %1").arg(QString::fromLocal8Bit(e.what())));
    emit this->segmentationFinished(false);
    return false;
  }
  if (options.ForegroundSeeds.empty())
  {
    d->Result->setText(tr("Not segmented: click at least one seed inside the organ."));
    emit this->segmentationFinished(false);
    return false;
  }
  const std::string name = d->SegmentName->text().trimmed().isEmpty() ? "organ" : d->SegmentName->text().trimmed().toStdString();

  // Copies in: the worker never touches the scene.
  vtkSmartPointer<vtkImageData> image = vtkSmartPointer<vtkImageData>::New();
  image->DeepCopy(ct->GetImageData());
  const vtkMRMLImageGeometry geometry = ct->GetGeometry();
  const Eigen::Matrix4d ijkToRas = vtkSlicerSegmentationLogic::GetIJKToRAS(geometry);
  vtkSmartPointer<vtkImageData> reference;
  auto* referenceNode = vtkMRMLScalarVolumeNode::SafeDownCast(d->Reference->currentNode());
  const int referenceLabel = d->ReferenceLabel->value();
  if (referenceNode && referenceNode->GetImageData())
  {
    reference = vtkSmartPointer<vtkImageData>::New();
    reference->DeepCopy(referenceNode->GetImageData());
  }
  const std::string referenceName = referenceNode ? referenceNode->GetName() : "";
  auto output = std::make_shared<RunOutput>();
  std::function<void()> hook = d->WorkerHook;
  const vtkWeakPointer<vtkMRMLScalarVolumeNode> source = ct;

  d->Running = true;
  d->UpdateButtons();
  d->Volume->setEnabled(false);
  d->Progress->setValue(0);
  d->Progress->setFormat(tr("%p% starting"));
  d->Result->setText(tr("Segmenting %1 ...").arg(QString::fromStdString(name)));
  auto progress = connect(d->Runner, &qLapNavTaskRunner::progress, this, [this](double fraction, const QString& stage) {
    d->Progress->setValue(static_cast<int>(std::lround(std::clamp(fraction, 0.0, 1.0) * 1000)));
    d->Progress->setFormat(tr("%p% %1").arg(stage));
  });
  const bool started = d->Runner->start(tr("Segmentation"),
    [=](const std::function<void(double, const QString&)>& report) {
      if (hook)
      {
        hook();
      }
      seg::SeededSegmentationOptions work = options;
      // The surface and comparison are the last tenth.
      work.Progress = [&report](double fraction, const std::string& stage) {
        report(0.9 * fraction, QString::fromStdString(stage));
      };
      output->Algorithm = seg::SegmentFromSeeds(image, ijkToRas, work);
      report(0.9, "surface");
      output->Surface = seg::LabelMapToClosedSurface(output->Algorithm.LabelMap, ijkToRas, 1, seg::ClosedSurfaceOptions());
      if (reference)
      {
        report(0.95, "comparison");
        output->Comparison = seg::CompareSegmentations(output->Algorithm.LabelMap, 1, reference, referenceLabel, ijkToRas);
        output->HasComparison = true;
      }
      report(1.0, "done");
    },
    [=](const QString& error) {
      disconnect(progress);
      d->Running = false;
      d->Volume->setEnabled(true);
      if (!error.isEmpty())
      {
        d->Progress->setValue(0);
        d->Progress->setFormat(tr("failed"));
        d->Result->setText(tr("Not segmented: %1").arg(error));
        d->UpdateButtons();
        emit this->segmentationFinished(false);
        return;
      }
      // Apply on the GUI thread: the previous result is replaced.
      if (!d->Scene)
      {
        d->UpdateButtons();
        emit this->segmentationFinished(false);
        return;
      }
      for (vtkMRMLNode* old : { static_cast<vtkMRMLNode*>(this->modelNode()), static_cast<vtkMRMLNode*>(this->segmentationNode()) })
      {
        if (old)
        {
          d->Scene->RemoveNode(old);
        }
      }
      vtkNew<vtkMRMLSegmentationNode> segmentation;
      segmentation->SetName((name + " segmentation").c_str());
      vtkMRMLSegmentationNode::Segment segment;
      segment.Name = name;
      segment.LabelValue = 1;
      // Orange: seen on grey CT and apart from the green seeds.
      segment.Color[0] = 1.0;
      segment.Color[1] = 0.55;
      segment.Color[2] = 0.15;
      segment.Tags["Segmentation.Method"] = seg::SegmentationMethodName(options.Method);
      if (!segmentation->SetContent(output->Algorithm.LabelMap, geometry, { segment }))
      {
        d->Result->setText(tr("Not segmented: the segmentation node refused the label map"));
        d->UpdateButtons();
        emit this->segmentationFinished(false);
        return;
      }
      d->Scene->AddNode(segmentation);
      if (source && d->Scene->IsNodePresent(source))
      {
        segmentation->SetNodeReferenceID("sourceVolume", source->GetID());
      }
      segmentation->CreateDefaultDisplayNodes();
      d->Segmentation = segmentation.GetPointer();
      vtkNew<vtkMRMLModelNode> model;
      model->SetName(name.c_str());
      model->SetAndObservePolyData(output->Surface);
      d->Scene->AddNode(model);
      model->CreateDefaultDisplayNodes();
      if (vtkMRMLDisplayNode* display = model->GetDisplayNode())
      {
        display->SetColor(segment.Color[0], segment.Color[1], segment.Color[2]);
      }
      model->SetNodeReferenceID("segmentation", segmentation->GetID());
      model->SetAttribute("Segmentation.SegmentID", segmentation->GetNthSegment(0)->ID);
      d->Model = model.GetPointer();

      d->VolumeMl = output->Algorithm.VolumeMl;
      d->Dice = output->HasComparison ? output->Comparison.Dice : NaN;
      QString text = tr("%1 (%2, %3 seeds): %4 mL, %5 voxels; %6 iterations; surface %7 points.")
                       .arg(QString::fromStdString(name))
                       .arg(QString::fromUtf8(seg::SegmentationMethodName(options.Method)))
                       .arg(options.ForegroundSeeds.size())
                       .arg(output->Algorithm.VolumeMl, 0, 'f', 2)
                       .arg(output->Algorithm.VoxelCount)
                       .arg(output->Algorithm.Iterations)
                       .arg(output->Surface ? output->Surface->GetNumberOfPoints() : 0);
      if (output->HasComparison)
      {
        text += tr("\nAgainst %1 label %2: Dice %3, HD95 %4 mm, MSD %5 mm.")
                  .arg(QString::fromStdString(referenceName))
                  .arg(referenceLabel)
                  .arg(output->Comparison.Dice, 0, 'f', 3)
                  .arg(output->Comparison.HausdorffDistance95, 0, 'f', 1)
                  .arg(output->Comparison.MeanSurfaceDistance, 0, 'f', 2);
      }
      d->Result->setText(text);
      d->Progress->setValue(1000);
      d->Progress->setFormat(tr("%p% done"));
      if (d->SliceView)
      {
        d->SliceView->setSegmentationNode(segmentation);
      }
      if (d->ThreeDView)
      {
        d->ThreeDView->updateNow();
        d->ThreeDView->resetCamera();
      }
      d->UpdateButtons();
      emit this->segmentationFinished(true);
    });
  if (!started)
  {
    disconnect(progress);
    d->Running = false;
    d->Volume->setEnabled(true);
    d->UpdateButtons();
    d->Status->setText(tr("Another task is running."));
    return false;
  }
  return true;
}

bool qSlicerSegmentationModuleWidget::waitForFinished(int milliseconds)
{
  return !d->Running || (d->Runner && d->Runner->waitForFinished(milliseconds));
}

bool qSlicerSegmentationModuleWidget::exportModel(const QString& path)
{
  vtkMRMLModelNode* model = this->modelNode();
  if (!model || !model->GetPolyData())
  {
    d->Status->setText(tr("Not exported: segment first."));
    return false;
  }
  vtkNew<vtkMRMLModelStorageNode> storage;
  storage->SetFileName(path.toStdString());
  if (!storage->WriteData(model))
  {
    d->Status->setText(tr("Not exported: %1").arg(QString::fromStdString(storage->GetErrorMessage())));
    return false;
  }
  d->Status->setText(tr("Exported %1 (%2 points, LPS on disk).")
                       .arg(QFileInfo(path).fileName())
                       .arg(model->GetPolyData()->GetNumberOfPoints()));
  emit this->modelExported(path);
  return true;
}

void qSlicerSegmentationModuleWidget::browseExport()
{
  const QString format = d->ExportFormat->currentData().toString();
  QString name = d->SegmentName->text().trimmed();
  if (name.isEmpty())
  {
    name = "organ";
  }
  const QString path = QFileDialog::getSaveFileName(this, tr("Export surface"), name + "." + format,
    tr("Surface (*.%1);;All files (*)").arg(format));
  if (!path.isEmpty())
  {
    this->exportModel(path);
  }
}
