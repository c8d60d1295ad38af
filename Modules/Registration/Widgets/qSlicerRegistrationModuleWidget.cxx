#include "qSlicerRegistrationModuleWidget.h"

#include "qMRMLNodeComboBox.h"
#include "vtkSlicerRegistrationLogic.h"

#include "vtkMRMLLinearTransformNode.h"
#include "vtkMRMLMarkupsNode.h"
#include "vtkMRMLScene.h"

#include <QFormLayout>
#include <QHeaderView>
#include <QHBoxLayout>
#include <QLabel>
#include <QPushButton>
#include <QTableWidget>
#include <QVBoxLayout>

#include <vtkNew.h>

#include <cmath>
#include <limits>

struct qSlicerRegistrationModuleWidget::Private
{
  vtkNew<vtkSlicerRegistrationLogic> Logic;
  qMRMLNodeComboBox* Moving = nullptr;
  qMRMLNodeComboBox* Fixed = nullptr;
  qMRMLNodeComboBox* Output = nullptr;
  QPushButton* Run = nullptr;
  QPushButton* Undo = nullptr;
  QLabel* Result = nullptr;
  QTableWidget* Residuals = nullptr;
  double Fre = std::numeric_limits<double>::quiet_NaN();
  int Flagged = -1;
};

qSlicerRegistrationModuleWidget::qSlicerRegistrationModuleWidget(QWidget* parent)
  : QWidget(parent), d(new Private)
{
  auto* layout = new QVBoxLayout(this);
  auto* form = new QFormLayout;
  d->Moving = new qMRMLNodeComboBox(this);
  d->Fixed = new qMRMLNodeComboBox(this);
  d->Output = new qMRMLNodeComboBox(this);
  d->Moving->setNodeTypes({ "vtkMRMLMarkupsFiducialNode" });
  d->Fixed->setNodeTypes({ "vtkMRMLMarkupsFiducialNode" });
  d->Output->setNodeTypes({ "vtkMRMLLinearTransformNode" });
  d->Output->setNoneEnabled(true);
  form->addRow(tr("Moving points (model):"), d->Moving);
  form->addRow(tr("Fixed points (patient):"), d->Fixed);
  form->addRow(tr("Output transform:"), d->Output);
  layout->addLayout(form);
  auto* buttons = new QHBoxLayout;
  d->Run = new QPushButton(tr("Register"), this);
  d->Undo = new QPushButton(tr("Undo"), this);
  d->Undo->setEnabled(false);
  buttons->addWidget(d->Run);
  buttons->addWidget(d->Undo);
  layout->addLayout(buttons);
  d->Result = new QLabel(tr("Choose two lists of corresponding points."), this);
  d->Result->setWordWrap(true);
  d->Result->setTextInteractionFlags(Qt::TextSelectableByMouse);
  layout->addWidget(d->Result);
  d->Residuals = new QTableWidget(0, ResidualColumnCount, this);
  d->Residuals->setHorizontalHeaderLabels({ tr("Pair"), tr("Residual (mm)"), tr("Leave-one-out (mm)") });
  d->Residuals->horizontalHeader()->setSectionResizeMode(QHeaderView::Stretch);
  d->Residuals->verticalHeader()->setVisible(false);
  d->Residuals->setEditTriggers(QAbstractItemView::NoEditTriggers);
  layout->addWidget(d->Residuals, 1);
  connect(d->Run, &QPushButton::clicked, this, &qSlicerRegistrationModuleWidget::registerPairedPoints);
  connect(d->Undo, &QPushButton::clicked, this, &qSlicerRegistrationModuleWidget::undo);
}

qSlicerRegistrationModuleWidget::~qSlicerRegistrationModuleWidget() = default;

vtkSlicerRegistrationLogic* qSlicerRegistrationModuleWidget::logic() const
{
  return d->Logic;
}

qMRMLNodeComboBox* qSlicerRegistrationModuleWidget::movingSelector() const
{
  return d->Moving;
}

qMRMLNodeComboBox* qSlicerRegistrationModuleWidget::fixedSelector() const
{
  return d->Fixed;
}

qMRMLNodeComboBox* qSlicerRegistrationModuleWidget::outputSelector() const
{
  return d->Output;
}

QTableWidget* qSlicerRegistrationModuleWidget::residualTable() const
{
  return d->Residuals;
}

QString qSlicerRegistrationModuleWidget::resultText() const
{
  return d->Result->text();
}

double qSlicerRegistrationModuleWidget::lastFre() const
{
  return d->Fre;
}

int qSlicerRegistrationModuleWidget::flaggedRow() const
{
  return d->Flagged;
}

void qSlicerRegistrationModuleWidget::setMRMLScene(vtkMRMLScene* scene)
{
  d->Logic->SetMRMLScene(scene);
  for (qMRMLNodeComboBox* combo : { d->Moving, d->Fixed, d->Output })
  {
    combo->setMRMLScene(scene);
  }
  d->Undo->setEnabled(false);
}

bool qSlicerRegistrationModuleWidget::registerPairedPoints()
{
  auto* moving = vtkMRMLMarkupsNode::SafeDownCast(d->Moving->currentNode());
  auto* fixed = vtkMRMLMarkupsNode::SafeDownCast(d->Fixed->currentNode());
  auto* output = vtkMRMLLinearTransformNode::SafeDownCast(d->Output->currentNode());
  if (!moving || !fixed)
  {
    d->Result->setText(tr("Choose a moving and a fixed list of points."));
    emit this->registrationDone(false);
    return false;
  }
  const vtkSlicerRegistrationLogic::PairedPointResult result = d->Logic->RegisterPairedPoints(moving, fixed, output);
  d->Residuals->setRowCount(0);
  d->Flagged = -1;
  if (!result.Success)
  {
    d->Result->setText(tr("Not registered: %1").arg(QString::fromStdString(result.ErrorMessage)));
    emit this->registrationDone(false);
    return false;
  }
  if (result.OutputTransformCreated && result.OutputTransform)
  {
    d->Output->setCurrentNode(result.OutputTransform);
  }
  d->Fre = result.Fre;
  d->Result->setText(tr("FRE %1 mm over %2 pairs (paired %3); expected FRE %4 mm for FLE %5 mm%6.")
                       .arg(result.Fre, 0, 'f', 2)
                       .arg(result.Residuals.size())
                       .arg(QString::fromUtf8(vtkSlicerRegistrationLogic::PairingAsString(result.PairedBy)))
                       .arg(result.ExpectedFre, 0, 'f', 2)
                       .arg(result.Fle, 0, 'f', 2)
                       .arg(result.FleEstimated ? tr(" (estimated from the FRE)") : QString()));
  d->Residuals->setRowCount(static_cast<int>(result.Residuals.size()));
  for (int i = 0; i < static_cast<int>(result.Residuals.size()); ++i)
  {
    auto* label = new QTableWidgetItem(QString::fromStdString(result.Labels[i]));
    auto* residual = new QTableWidgetItem(QString::number(result.Residuals[i], 'f', 2));
    residual->setData(Qt::UserRole, result.Residuals[i]);
    auto* loo = new QTableWidgetItem(i < static_cast<int>(result.LeaveOneOutErrors.size()) ?
        QString::number(result.LeaveOneOutErrors[i], 'f', 2) : tr("n/a"));
    d->Residuals->setItem(i, LabelColumn, label);
    d->Residuals->setItem(i, ResidualColumn, residual);
    d->Residuals->setItem(i, LeaveOneOutColumn, loo);
  }
  // The worst pair, or the leave-one-out suspect when there is one, in red.
  d->Flagged = result.Suspect >= 0 ? result.Suspect : result.WorstPair;
  if (d->Flagged >= 0 && d->Flagged < d->Residuals->rowCount())
  {
    for (int c = 0; c < ResidualColumnCount; ++c)
    {
      d->Residuals->item(d->Flagged, c)->setForeground(QColor(200, 0, 0));
      d->Residuals->item(d->Flagged, c)->setToolTip(
        result.Suspect >= 0 ? tr("Leave-one-out suspect: re-acquire this point") : tr("Largest residual"));
    }
  }
  d->Undo->setEnabled(true);
  emit this->registrationDone(true);
  return true;
}

bool qSlicerRegistrationModuleWidget::undo()
{
  auto* output = vtkMRMLLinearTransformNode::SafeDownCast(d->Output->currentNode());
  const bool undone = output && d->Logic->Undo(output);
  d->Undo->setEnabled(output && d->Logic->GetNumberOfUndoSteps(output) > 0);
  if (undone)
  {
    d->Result->setText(tr("Undone: %1 has its previous matrix.").arg(QString::fromUtf8(output->GetName())));
    d->Residuals->setRowCount(0);
    d->Flagged = -1;
  }
  return undone;
}
