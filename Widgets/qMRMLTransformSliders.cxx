#include "qMRMLTransformSliders.h"

#include "TrackedToolSource.h"
#include "vtkMRMLLinearTransformNode.h"

#include <QComboBox>
#include <QDoubleSpinBox>
#include <QGridLayout>
#include <QHBoxLayout>
#include <QLabel>
#include <QPushButton>
#include <QSignalBlocker>
#include <QSlider>
#include <QTimer>
#include <QVBoxLayout>

#include <vtkCamera.h>
#include <vtkMatrix4x4.h>
#include <vtkMath.h>
#include <vtkNew.h>
#include <vtkSmartPointer.h>
#include <vtkTransform.h>

#include <array>
#include <cmath>
#include <vector>

namespace
{
// Sliders are integers: tenths of a millimetre or a degree.
constexpr double SliderResolution = 10.0;

using Matrix = std::array<double, 16>;

Matrix ToArray(vtkMatrix4x4* m)
{
  Matrix a;
  for (int i = 0; i < 16; ++i)
  {
    a[i] = m->GetElement(i / 4, i % 4);
  }
  return a;
}

void FromArray(const Matrix& a, vtkMatrix4x4* m)
{
  for (int i = 0; i < 16; ++i)
  {
    m->SetElement(i / 4, i % 4, a[i]);
  }
}

Matrix FromEigen(const Eigen::Matrix4d& e)
{
  Matrix a;
  for (int i = 0; i < 16; ++i)
  {
    a[i] = e(i / 4, i % 4);
  }
  return a;
}
} // namespace

class qMRMLTransformSlidersPrivate
{
public:
  explicit qMRMLTransformSlidersPrivate(qMRMLTransformSliders* q) : Q(q) {}

  qMRMLTransformSliders* Q;
  vtkSmartPointer<vtkMRMLLinearTransformNode> Node;
  vtkCamera* Camera = nullptr;
  qMRMLTransformSliders::CoordinateFrame Frame = qMRMLTransformSliders::RasFrame;
  double Center[3] = { 0, 0, 0 };
  double Values[6] = { 0, 0, 0, 0, 0, 0 };
  Matrix GestureStart{};
  Matrix Original{};
  std::vector<Matrix> UndoStack;
  std::vector<Matrix> RedoStack;

  QComboBox* FrameSelector = nullptr;
  std::array<QSlider*, 6> Sliders{};
  std::array<QDoubleSpinBox*, 6> Boxes{};
  std::array<QLabel*, 6> Labels{};
  QPushButton* UndoButton = nullptr;
  QPushButton* RedoButton = nullptr;
  QPushButton* ResetButton = nullptr;

  lapnav::tracking::TrackedToolSource* Source = nullptr;
  QString ToolName;
  bool PickedUp = false;
  Matrix PickUpStart{};      ///< the node's matrix when picked up
  vtkNew<vtkMatrix4x4> BodyStartInverse; ///< the body's pose then, inverted
  QString Status;
  QTimer* PickUpTimer = nullptr;
  QPushButton* PickUpButton = nullptr;
  QLabel* PickUpLabel = nullptr;

  /// The body's newest valid pose, or null with Status saying why not.
  bool BodyPose(vtkMatrix4x4* pose)
  {
    if (!this->Source)
    {
      this->Status = QObject::tr("No tracker connected");
      return false;
    }
    const std::optional<lapnav::tracking::ToolPose> latest = this->Source->LatestPose(this->ToolName.toStdString());
    if (!latest || !latest->Valid)
    {
      this->Status = QObject::tr("%1 is not visible").arg(this->ToolName);
      return false;
    }
    FromArray(FromEigen(latest->Matrix), pose);
    return true;
  }

  void ShowPickUp()
  {
    QSignalBlocker block(this->PickUpButton);
    this->PickUpButton->setChecked(this->PickedUp);
    this->PickUpButton->setEnabled(this->Source != nullptr && this->Node != nullptr);
    this->PickUpLabel->setText(this->Status);
    for (QSlider* slider : this->Sliders)
    {
      slider->setEnabled(!this->PickedUp);
    }
    for (QDoubleSpinBox* box : this->Boxes)
    {
      box->setEnabled(!this->PickedUp);
    }
  }

  // Columns: the frame's axes in parent coordinates.
  void FrameAxes(double axes[3][3]) const
  {
    for (int i = 0; i < 3; ++i)
    {
      for (int j = 0; j < 3; ++j)
      {
        axes[i][j] = i == j ? 1.0 : 0.0;
      }
    }
    if (this->Frame != qMRMLTransformSliders::ViewFrame || !this->Camera)
    {
      return;
    }
    double up[3], towardsViewer[3], right[3];
    this->Camera->GetViewUp(up);
    this->Camera->GetDirectionOfProjection(towardsViewer);
    for (double& v : towardsViewer)
    {
      v = -v;
    }
    vtkMath::Cross(up, towardsViewer, right);
    vtkMath::Normalize(right);
    vtkMath::Cross(towardsViewer, right, up);
    vtkMath::Normalize(up);
    vtkMath::Normalize(towardsViewer);
    for (int i = 0; i < 3; ++i)
    {
      axes[i][0] = right[i];
      axes[i][1] = up[i];
      axes[i][2] = towardsViewer[i];
    }
  }

  void UpdateLabels()
  {
    static const char* ras[6] = { "LR", "PA", "IS", "Rotate LR", "Rotate PA", "Rotate IS" };
    static const char* view[6] = { "Right", "Up", "Towards viewer", "Tilt (about right)", "Turn (about up)",
      "Roll (about view axis)" };
    const bool isView = this->Frame == qMRMLTransformSliders::ViewFrame;
    for (int i = 0; i < 6; ++i)
    {
      this->Labels[i]->setText(QObject::tr(isView ? view[i] : ras[i]));
    }
  }

  void ShowValues()
  {
    for (int i = 0; i < 6; ++i)
    {
      QSignalBlocker blockSlider(this->Sliders[i]);
      QSignalBlocker blockBox(this->Boxes[i]);
      this->Sliders[i]->setValue(static_cast<int>(std::lround(this->Values[i] * SliderResolution)));
      this->Boxes[i]->setValue(this->Values[i]);
    }
  }

  void ApplyLive()
  {
    if (!this->Node)
    {
      return;
    }
    vtkNew<vtkMatrix4x4> start, delta, result;
    FromArray(this->GestureStart, start);
    this->Q->deltaMatrix(this->Values, delta);
    vtkMatrix4x4::Multiply4x4(delta, start, result);
    this->Node->SetMatrixTransformToParent(result);
    emit this->Q->transformChanged();
  }

  bool GestureActive() const
  {
    for (double v : this->Values)
    {
      if (v != 0.0)
      {
        return true;
      }
    }
    return false;
  }

  Matrix Current() const
  {
    return ToArray(this->Node->GetMatrixTransformToParent());
  }

  void SetMatrix(const Matrix& m)
  {
    vtkNew<vtkMatrix4x4> matrix;
    FromArray(m, matrix);
    this->Node->SetMatrixTransformToParent(matrix);
    this->GestureStart = m;
    for (double& v : this->Values)
    {
      v = 0.0;
    }
    this->ShowValues();
    emit this->Q->transformChanged();
  }

  void UpdateButtons()
  {
    this->UndoButton->setEnabled(!this->UndoStack.empty());
    this->RedoButton->setEnabled(!this->RedoStack.empty());
    this->ResetButton->setEnabled(this->Node != nullptr);
    emit this->Q->undoRedoChanged();
  }
};

qMRMLTransformSliders::qMRMLTransformSliders(QWidget* parent)
  : QWidget(parent), d(new qMRMLTransformSlidersPrivate(this))
{
  auto* layout = new QVBoxLayout(this);
  auto* frameRow = new QHBoxLayout;
  frameRow->addWidget(new QLabel(tr("Frame:"), this));
  d->FrameSelector = new QComboBox(this);
  d->FrameSelector->addItem(tr("View (screen)"), ViewFrame);
  d->FrameSelector->addItem(tr("RAS"), RasFrame);
  d->FrameSelector->setCurrentIndex(1);
  frameRow->addWidget(d->FrameSelector, 1);
  layout->addLayout(frameRow);

  // One grid, so that the sliders of both groups line up: a heading row, then
  // a label, a slider and a number per axis.
  auto* grid = new QGridLayout;
  grid->addWidget(new QLabel(tr("<b>Translation</b>"), this), 0, 0, 1, 3);
  grid->addWidget(new QLabel(tr("<b>Rotation</b>"), this), 4, 0, 1, 3);
  for (int i = 0; i < 6; ++i)
  {
    const bool rotation = i >= 3;
    const int row = i + 1 + (rotation ? 1 : 0);
    d->Labels[i] = new QLabel(this);
    d->Sliders[i] = new QSlider(Qt::Horizontal, this);
    d->Boxes[i] = new QDoubleSpinBox(this);
    const double range = rotation ? 180.0 : 100.0;
    d->Sliders[i]->setRange(static_cast<int>(-range * SliderResolution), static_cast<int>(range * SliderResolution));
    d->Boxes[i]->setRange(-range, range);
    d->Boxes[i]->setDecimals(1);
    d->Boxes[i]->setSuffix(rotation ? QStringLiteral(" °") : QStringLiteral(" mm"));
    d->Sliders[i]->setObjectName(QStringLiteral("slider%1").arg(i));
    d->Boxes[i]->setObjectName(QStringLiteral("value%1").arg(i));
    grid->addWidget(d->Labels[i], row, 0);
    grid->addWidget(d->Sliders[i], row, 1);
    grid->addWidget(d->Boxes[i], row, 2);
    connect(d->Sliders[i], &QSlider::valueChanged, this,
      [this, i](int v) { this->setSliderValue(i, v / SliderResolution); });
    connect(d->Sliders[i], &QSlider::sliderReleased, this, &qMRMLTransformSliders::commit);
    connect(d->Boxes[i], &QDoubleSpinBox::editingFinished, this, [this, i] {
      this->setSliderValue(i, d->Boxes[i]->value());
      this->commit();
    });
  }
  grid->setColumnStretch(1, 1);
  layout->addLayout(grid);

  auto* buttons = new QHBoxLayout;
  d->UndoButton = new QPushButton(tr("Undo"), this);
  d->RedoButton = new QPushButton(tr("Redo"), this);
  d->ResetButton = new QPushButton(tr("Reset"), this);
  buttons->addWidget(d->UndoButton);
  buttons->addWidget(d->RedoButton);
  buttons->addWidget(d->ResetButton);
  layout->addLayout(buttons);

  auto* pickUpRow = new QHBoxLayout;
  d->PickUpButton = new QPushButton(tr("Pick up with tracked tool"), this);
  d->PickUpButton->setCheckable(true);
  d->PickUpButton->setObjectName(QStringLiteral("pickUp"));
  d->PickUpLabel = new QLabel(this);
  d->PickUpLabel->setWordWrap(true);
  pickUpRow->addWidget(d->PickUpButton);
  pickUpRow->addWidget(d->PickUpLabel, 1);
  layout->addLayout(pickUpRow);
  layout->addStretch(1);
  d->PickUpTimer = new QTimer(this);
  d->PickUpTimer->setInterval(33);
  connect(d->PickUpTimer, &QTimer::timeout, this, &qMRMLTransformSliders::updatePickUp);
  connect(d->PickUpButton, &QPushButton::toggled, this, [this](bool on) {
    if (on)
    {
      this->pickUp();
    }
    else
    {
      this->release();
    }
  });
  d->Status = tr("No tracker connected");
  d->ShowPickUp();
  connect(d->UndoButton, &QPushButton::clicked, this, &qMRMLTransformSliders::undo);
  connect(d->RedoButton, &QPushButton::clicked, this, &qMRMLTransformSliders::redo);
  connect(d->ResetButton, &QPushButton::clicked, this, &qMRMLTransformSliders::reset);
  connect(d->FrameSelector, QOverload<int>::of(&QComboBox::currentIndexChanged), this,
    [this](int) { this->setCoordinateFrame(static_cast<CoordinateFrame>(d->FrameSelector->currentData().toInt())); });
  d->UpdateLabels();
  d->UpdateButtons();
  this->setEnabled(false);
}

qMRMLTransformSliders::~qMRMLTransformSliders() = default;

vtkMRMLLinearTransformNode* qMRMLTransformSliders::mrmlTransformNode() const
{
  return d->Node;
}

void qMRMLTransformSliders::setMRMLTransformNode(vtkMRMLLinearTransformNode* node)
{
  if (node == d->Node)
  {
    return;
  }
  this->release();
  d->Node = node;
  d->UndoStack.clear();
  d->RedoStack.clear();
  for (double& v : d->Values)
  {
    v = 0.0;
  }
  if (node)
  {
    d->Original = d->Current();
    d->GestureStart = d->Original;
  }
  d->ShowValues();
  d->UpdateButtons();
  d->ShowPickUp();
  this->setEnabled(node != nullptr);
}

qMRMLTransformSliders::CoordinateFrame qMRMLTransformSliders::coordinateFrame() const
{
  return d->Frame;
}

void qMRMLTransformSliders::setCoordinateFrame(CoordinateFrame frame)
{
  if (d->GestureActive())
  {
    this->commit();
  }
  d->Frame = frame;
  {
    QSignalBlocker block(d->FrameSelector);
    d->FrameSelector->setCurrentIndex(d->FrameSelector->findData(frame));
  }
  d->UpdateLabels();
}

void qMRMLTransformSliders::setViewCamera(vtkCamera* camera)
{
  d->Camera = camera;
}

void qMRMLTransformSliders::setCenterOfRotation(double x, double y, double z)
{
  d->Center[0] = x;
  d->Center[1] = y;
  d->Center[2] = z;
}

void qMRMLTransformSliders::setTranslationRange(double mm)
{
  for (int i = 0; i < 3; ++i)
  {
    d->Sliders[i]->setRange(static_cast<int>(-mm * SliderResolution), static_cast<int>(mm * SliderResolution));
    d->Boxes[i]->setRange(-mm, mm);
  }
}

void qMRMLTransformSliders::deltaMatrix(const double values[6], vtkMatrix4x4* delta) const
{
  double axes[3][3];
  d->FrameAxes(axes);
  // Rotations about the frame's axes (x, then y, then z) around the centre,
  // then the translation along the frame's axes.
  vtkNew<vtkTransform> t;
  t->PostMultiply();
  t->Translate(-d->Center[0], -d->Center[1], -d->Center[2]);
  for (int axis = 0; axis < 3; ++axis)
  {
    if (values[3 + axis] != 0.0)
    {
      t->RotateWXYZ(values[3 + axis], axes[0][axis], axes[1][axis], axes[2][axis]);
    }
  }
  t->Translate(d->Center[0], d->Center[1], d->Center[2]);
  double move[3] = { 0, 0, 0 };
  for (int axis = 0; axis < 3; ++axis)
  {
    for (int i = 0; i < 3; ++i)
    {
      move[i] += values[axis] * axes[i][axis];
    }
  }
  t->Translate(move);
  delta->DeepCopy(t->GetMatrix());
}

void qMRMLTransformSliders::setSliderValue(int axis, double value)
{
  if (axis < 0 || axis > 5 || !d->Node)
  {
    return;
  }
  if (!d->GestureActive())
  {
    d->GestureStart = d->Current();
  }
  d->Values[axis] = value;
  d->ShowValues();
  d->ApplyLive();
}

void qMRMLTransformSliders::commit()
{
  if (!d->Node || !d->GestureActive())
  {
    return;
  }
  d->UndoStack.push_back(d->GestureStart);
  d->RedoStack.clear();
  d->GestureStart = d->Current();
  for (double& v : d->Values)
  {
    v = 0.0;
  }
  d->ShowValues();
  d->UpdateButtons();
}

void qMRMLTransformSliders::reset()
{
  if (!d->Node)
  {
    return;
  }
  this->release();
  this->commit();
  if (d->Current() == d->Original)
  {
    return;
  }
  d->UndoStack.push_back(d->Current());
  d->RedoStack.clear();
  d->SetMatrix(d->Original);
  d->UpdateButtons();
}

void qMRMLTransformSliders::undo()
{
  this->release();
  this->commit();
  if (!d->Node || d->UndoStack.empty())
  {
    return;
  }
  d->RedoStack.push_back(d->Current());
  const Matrix previous = d->UndoStack.back();
  d->UndoStack.pop_back();
  d->SetMatrix(previous);
  d->UpdateButtons();
}

void qMRMLTransformSliders::redo()
{
  if (!d->Node || d->RedoStack.empty())
  {
    return;
  }
  d->UndoStack.push_back(d->Current());
  const Matrix next = d->RedoStack.back();
  d->RedoStack.pop_back();
  d->SetMatrix(next);
  d->UpdateButtons();
}

bool qMRMLTransformSliders::canUndo() const
{
  return !d->UndoStack.empty();
}

bool qMRMLTransformSliders::canRedo() const
{
  return !d->RedoStack.empty();
}

void qMRMLTransformSliders::setTrackedToolSource(lapnav::tracking::TrackedToolSource* source, const QString& transformName)
{
  this->release();
  d->Source = source;
  d->ToolName = transformName;
  d->Status = source ? tr("Ready to follow %1").arg(transformName) : tr("No tracker connected");
  d->ShowPickUp();
}

bool qMRMLTransformSliders::isPickedUp() const
{
  return d->PickedUp;
}

QString qMRMLTransformSliders::pickUpStatus() const
{
  return d->Status;
}

void qMRMLTransformSliders::setPickUpRate(double hertz)
{
  if (hertz > 0.0)
  {
    d->PickUpTimer->setInterval(static_cast<int>(std::lround(1000.0 / hertz)));
  }
}

bool qMRMLTransformSliders::pickUp()
{
  if (d->PickedUp)
  {
    return true;
  }
  vtkNew<vtkMatrix4x4> body;
  if (!d->Node)
  {
    d->Status = tr("No transform to move");
  }
  else if (d->BodyPose(body))
  {
    this->commit();
    vtkMatrix4x4::Invert(body, d->BodyStartInverse);
    d->PickUpStart = d->Current();
    d->PickedUp = true;
    d->Status = tr("Following %1").arg(d->ToolName);
    d->PickUpTimer->start();
  }
  d->ShowPickUp();
  return d->PickedUp;
}

void qMRMLTransformSliders::updatePickUp()
{
  if (!d->PickedUp || !d->Node)
  {
    return;
  }
  vtkNew<vtkMatrix4x4> body, relative, start, result;
  if (!d->BodyPose(body))
  {
    d->ShowPickUp();
    return;
  }
  d->Status = tr("Following %1").arg(d->ToolName);
  vtkMatrix4x4::Multiply4x4(body, d->BodyStartInverse, relative);
  FromArray(d->PickUpStart, start);
  vtkMatrix4x4::Multiply4x4(relative, start, result);
  d->Node->SetMatrixTransformToParent(result);
  d->GestureStart = d->Current();
  d->ShowPickUp();
  emit this->transformChanged();
}

void qMRMLTransformSliders::release()
{
  if (!d->PickedUp)
  {
    return;
  }
  d->PickUpTimer->stop();
  d->PickedUp = false;
  if (d->Node && d->Current() != d->PickUpStart)
  {
    d->UndoStack.push_back(d->PickUpStart);
    d->RedoStack.clear();
  }
  if (d->Node)
  {
    d->GestureStart = d->Current();
  }
  d->Status = d->Source ? tr("Ready to follow %1").arg(d->ToolName) : tr("No tracker connected");
  d->UpdateButtons();
  d->ShowPickUp();
}
