#include "qSlicerRegistrationReportWidget.h"

#include "qMRMLObservations.h"
#include "vtkSlicerRegistrationWorkflowLogic.h"

#include "vtkMRMLScene.h"
#include "vtkMRMLScriptedModuleNode.h"

#include <QFileDialog>
#include <QFont>
#include <QHBoxLayout>
#include <QHeaderView>
#include <QImage>
#include <QLabel>
#include <QPainter>
#include <QPushButton>
#include <QSaveFile>
#include <QTableWidget>
#include <QTimer>
#include <QVBoxLayout>

#include <vtkCommand.h>
#include <vtkNew.h>
#include <vtkSmartPointer.h>

#include <algorithm>
#include <cmath>
#include <limits>

using ReportLogic = vtkSlicerRegistrationReportLogic;
using Workflow = vtkSlicerRegistrationWorkflowLogic;

namespace
{
constexpr double NaN = std::numeric_limits<double>::quiet_NaN();

QColor StepColour(const std::string& key, int index)
{
  // The paper's figures keep one colour per registration across charts.
  if (key == "IA")
  {
    return QColor(31, 119, 180);
  }
  if (key == "ICP")
  {
    return QColor(255, 127, 14);
  }
  if (key == "SR")
  {
    return QColor(44, 160, 44);
  }
  if (key == "SR+FFD")
  {
    return QColor(214, 39, 40);
  }
  static const QColor others[] = { QColor(148, 103, 189), QColor(140, 86, 75), QColor(227, 119, 194) };
  return others[index % 3];
}

QString Mm(double v)
{
  return std::isfinite(v) ? QString::number(v, 'f', 2) : QStringLiteral("n/a");
}

QTableWidgetItem* NumberItem(double v)
{
  auto* item = new QTableWidgetItem(Mm(v));
  item->setData(Qt::UserRole, v);
  item->setTextAlignment(Qt::AlignRight | Qt::AlignVCenter);
  return item;
}

/// The value axis's top and tick step: 1, 2 or 5 times a power of ten.
void NiceAxis(double maximum, double& top, double& step)
{
  if (!(maximum > 0.0) || !std::isfinite(maximum))
  {
    top = 1.0;
    step = 0.2;
    return;
  }
  const double raw = maximum * 1.1 / 5.0;
  const double power = std::pow(10.0, std::floor(std::log10(raw)));
  const double fraction = raw / power;
  step = (fraction <= 1.0 ? 1.0 : fraction <= 2.0 ? 2.0 : fraction <= 5.0 ? 5.0 : 10.0) * power;
  top = std::ceil(maximum * 1.05 / step) * step;
}

/// A bar chart painted with QPainter: groups of bars (one per series) per
/// category, an optional SD whisker, a value axis in mm and a legend.
class ReportChart : public QWidget
{
public:
  explicit ReportChart(QWidget* parent)
    : QWidget(parent)
  {
    this->setMinimumSize(260, 240);
    this->setAutoFillBackground(true);
    QPalette p = this->palette();
    p.setColor(QPalette::Window, Qt::white);
    this->setPalette(p);
  }

  QString Title, AxisLabel, EmptyMessage;
  QStringList Categories;
  QStringList Series;
  std::vector<QColor> Colours;            ///< per series, or per category when ColourByCategory
  std::vector<std::vector<double>> Values; ///< [series][category] (mm), NaN: no bar
  std::vector<std::vector<double>> Errors; ///< same shape or empty
  bool ColourByCategory = false;

  struct Layout
  {
    QRectF Plot;
    double Top = 1.0, Step = 0.2, PixelsPerMm = 0.0;
    QVector<qSlicerRegistrationReportWidget::Bar> Bars;
  };

  Layout ComputeLayout(const QRectF& area) const
  {
    Layout l;
    const bool legend = this->Series.size() > 1;
    const double top = area.top() + 26 + (legend ? 20 : 0);
    l.Plot = QRectF(QPointF(area.left() + 58, top), QPointF(area.right() - 12, area.bottom() - 58));
    double maximum = 0.0;
    for (size_t s = 0; s < this->Values.size(); ++s)
    {
      for (size_t c = 0; c < this->Values[s].size(); ++c)
      {
        const double e = s < this->Errors.size() && c < this->Errors[s].size() ? this->Errors[s][c] : 0.0;
        const double v = this->Values[s][c] + (std::isfinite(e) ? e : 0.0);
        maximum = std::isfinite(v) ? std::max(maximum, v) : maximum;
      }
    }
    NiceAxis(maximum, l.Top, l.Step);
    l.PixelsPerMm = l.Plot.height() / l.Top;
    const int categories = this->Categories.size();
    const int series = std::max(1, static_cast<int>(this->Series.size()));
    if (categories == 0 || l.Plot.width() <= 0 || l.Plot.height() <= 0)
    {
      return l;
    }
    const double group = l.Plot.width() / categories;
    const double barWidth = 0.8 * group / series;
    for (int c = 0; c < categories; ++c)
    {
      for (int s = 0; s < series && s < static_cast<int>(this->Values.size()); ++s)
      {
        if (c >= static_cast<int>(this->Values[s].size()) || !std::isfinite(this->Values[s][c]))
        {
          continue;
        }
        qSlicerRegistrationReportWidget::Bar bar;
        bar.Category = this->Categories[c];
        bar.Series = s < this->Series.size() ? this->Series[s] : QString();
        bar.Value = this->Values[s][c];
        bar.Error = s < static_cast<int>(this->Errors.size()) && c < static_cast<int>(this->Errors[s].size()) ?
          this->Errors[s][c] : 0.0;
        const double height = bar.Value * l.PixelsPerMm;
        bar.Rect = QRectF(l.Plot.left() + c * group + 0.1 * group + s * barWidth, l.Plot.bottom() - height, barWidth, height);
        l.Bars.push_back(bar);
      }
    }
    return l;
  }

  void Paint(QPainter& p, const QRectF& area) const
  {
    p.save();
    p.setRenderHint(QPainter::Antialiasing);
    p.fillRect(area, Qt::white);
    QFont font = p.font();
    QFont bold = font;
    bold.setBold(true);
    p.setFont(bold);
    p.setPen(Qt::black);
    p.drawText(QRectF(area.left(), area.top() + 2, area.width(), 22), Qt::AlignCenter, this->Title);
    p.setFont(font);
    const Layout l = this->ComputeLayout(area);
    if (this->Categories.isEmpty() || l.Bars.isEmpty())
    {
      p.setPen(Qt::darkGray);
      p.drawText(area.adjusted(10, 30, -10, -10), Qt::AlignCenter | Qt::TextWordWrap, this->EmptyMessage);
      p.restore();
      return;
    }
    // Legend, one entry per series.
    if (this->Series.size() > 1)
    {
      const QFontMetricsF fm(font);
      double x = l.Plot.left();
      for (int s = 0; s < this->Series.size(); ++s)
      {
        p.fillRect(QRectF(x, area.top() + 28, 12, 12), this->Colours[s]);
        p.setPen(Qt::black);
        p.drawText(QPointF(x + 16, area.top() + 39), this->Series[s]);
        x += 16 + fm.horizontalAdvance(this->Series[s]) + 14;
      }
    }
    // Value axis with its grid.
    p.setPen(QColor(225, 225, 225));
    for (double v = 0.0; v <= l.Top + 1e-9 * l.Top; v += l.Step)
    {
      const double y = l.Plot.bottom() - v * l.PixelsPerMm;
      p.setPen(QColor(225, 225, 225));
      p.drawLine(QPointF(l.Plot.left(), y), QPointF(l.Plot.right(), y));
      p.setPen(Qt::black);
      p.drawText(QRectF(area.left(), y - 8, 52, 16), Qt::AlignRight | Qt::AlignVCenter,
        QString::number(v, 'f', l.Step < 1.0 ? 1 : 0));
    }
    p.setPen(Qt::black);
    p.drawLine(l.Plot.bottomLeft(), l.Plot.topLeft());
    p.drawLine(l.Plot.bottomLeft(), l.Plot.bottomRight());
    p.save();
    p.translate(area.left() + 12, l.Plot.center().y());
    p.rotate(-90);
    p.drawText(QRectF(-l.Plot.height() / 2, -10, l.Plot.height(), 20), Qt::AlignCenter, this->AxisLabel);
    p.restore();
    // Bars and whiskers.
    for (const auto& bar : l.Bars)
    {
      const int s = std::max(0, static_cast<int>(this->Series.indexOf(bar.Series)));
      const int c = std::max(0, static_cast<int>(this->Categories.indexOf(bar.Category)));
      const size_t colour = static_cast<size_t>(this->ColourByCategory ? c : s);
      p.fillRect(bar.Rect, colour < this->Colours.size() ? this->Colours[colour] : QColor(Qt::gray));
      if (bar.Error > 0.0 && std::isfinite(bar.Error))
      {
        const double x = bar.Rect.center().x();
        const double y0 = l.Plot.bottom() - (bar.Value - bar.Error) * l.PixelsPerMm;
        const double y1 = l.Plot.bottom() - (bar.Value + bar.Error) * l.PixelsPerMm;
        p.setPen(QPen(Qt::black, 1.5));
        p.drawLine(QPointF(x, y0), QPointF(x, y1));
        p.drawLine(QPointF(x - 6, y0), QPointF(x + 6, y0));
        p.drawLine(QPointF(x - 6, y1), QPointF(x + 6, y1));
      }
    }
    // Category labels, slanted when they do not fit under their group.
    const QFontMetricsF fm(font);
    const double group = l.Plot.width() / this->Categories.size();
    double widest = 0.0;
    for (const QString& c : this->Categories)
    {
      widest = std::max(widest, fm.horizontalAdvance(c));
    }
    p.setPen(Qt::black);
    for (int c = 0; c < this->Categories.size(); ++c)
    {
      const double x = l.Plot.left() + (c + 0.5) * group;
      if (widest <= group - 4)
      {
        p.drawText(QRectF(x - group / 2, l.Plot.bottom() + 4, group, 18), Qt::AlignCenter, this->Categories[c]);
      }
      else
      {
        p.save();
        p.translate(x, l.Plot.bottom() + 6);
        p.rotate(-25);
        p.drawText(QRectF(-widest - 2, 0, widest, 16), Qt::AlignRight | Qt::AlignVCenter, this->Categories[c]);
        p.restore();
      }
    }
    p.restore();
  }

protected:
  void paintEvent(QPaintEvent*) override
  {
    QPainter p(this);
    this->Paint(p, QRectF(this->rect()));
  }
};
} // namespace

struct qSlicerRegistrationReportWidget::Private
{
  explicit Private(qSlicerRegistrationReportWidget* self)
    : Observations(&qSlicerRegistrationReportWidget::onMRMLEvent, self)
  {
  }
  vtkNew<ReportLogic> Logic;
  vtkSmartPointer<vtkMRMLScene> Scene;
  vtkSmartPointer<vtkMRMLScriptedModuleNode> Workflow;
  bool WorkflowChosen = false; ///< set by setWorkflowNode, not found in the scene
  ReportLogic::Report Report;
  qMRMLObservations Observations;
  bool RefreshPending = false;
  QLabel* Status = nullptr;
  QTableWidget* Targets = nullptr;
  QTableWidget* Steps = nullptr;
  QTableWidget* Residuals = nullptr;
  QVector<int> Flagged;
  QWidget* Charts = nullptr;
  ReportChart* TreChart = nullptr;
  ReportChart* StepChart = nullptr;
  QPushButton* ExportCsv = nullptr;
  QPushButton* ExportPng = nullptr;
};

qSlicerRegistrationReportWidget::qSlicerRegistrationReportWidget(QWidget* parent)
  : QWidget(parent), d(new Private(this))
{
  auto* layout = new QVBoxLayout(this);
  d->Status = new QLabel(tr("No registration workflow in the scene."), this);
  d->Status->setWordWrap(true);
  d->Status->setTextInteractionFlags(Qt::TextSelectableByMouse);
  layout->addWidget(d->Status);

  auto makeTable = [this](const QStringList& headers) {
    auto* t = new QTableWidget(0, headers.size(), this);
    t->setHorizontalHeaderLabels(headers);
    t->verticalHeader()->setVisible(false);
    t->setEditTriggers(QAbstractItemView::NoEditTriggers);
    t->setSelectionBehavior(QAbstractItemView::SelectRows);
    t->horizontalHeader()->setSectionResizeMode(QHeaderView::ResizeToContents);
    t->horizontalHeader()->setStretchLastSection(true);
    t->verticalHeader()->setDefaultSectionSize(t->fontMetrics().height() + 8);
    return t;
  };
  d->Targets = makeTable({ tr("Target") });
  layout->addWidget(d->Targets);
  d->Steps = makeTable({ tr("Step"), tr("FRE / RMS (mm)"), tr("Mean TRE (mm)"), tr("SD (mm)"), tr("Max TRE (mm)"),
    tr("FLE (mm)"), tr("FLE from") });
  layout->addWidget(d->Steps);

  auto* lower = new QHBoxLayout;
  d->Residuals = makeTable({ tr("Step"), tr("Fiducial"), tr("Residual (mm)") });
  lower->addWidget(d->Residuals, 1);
  d->Charts = new QWidget(this);
  auto* charts = new QHBoxLayout(d->Charts);
  charts->setContentsMargins(0, 0, 0, 0);
  d->TreChart = new ReportChart(d->Charts);
  d->TreChart->Title = tr("TRE per target");
  d->TreChart->AxisLabel = tr("TRE (mm)");
  d->StepChart = new ReportChart(d->Charts);
  d->StepChart->Title = tr("Mean TRE ± SD per step");
  d->StepChart->AxisLabel = tr("TRE (mm)");
  d->StepChart->ColourByCategory = true;
  d->StepChart->setMinimumWidth(200);
  charts->addWidget(d->TreChart, 2);
  charts->addWidget(d->StepChart, 1);
  lower->addWidget(d->Charts, 3);
  layout->addLayout(lower, 1);

  auto* buttons = new QHBoxLayout;
  auto* refreshButton = new QPushButton(tr("Refresh"), this);
  d->ExportCsv = new QPushButton(tr("Export CSV..."), this);
  d->ExportPng = new QPushButton(tr("Export PNG..."), this);
  buttons->addWidget(refreshButton);
  buttons->addStretch(1);
  buttons->addWidget(d->ExportCsv);
  buttons->addWidget(d->ExportPng);
  layout->addLayout(buttons);
  connect(refreshButton, &QPushButton::clicked, this, &qSlicerRegistrationReportWidget::refresh);
  connect(d->ExportCsv, &QPushButton::clicked, this, [this]() { this->exportCsv(); });
  connect(d->ExportPng, &QPushButton::clicked, this, [this]() { this->exportPng(); });
  this->refresh();
}

qSlicerRegistrationReportWidget::~qSlicerRegistrationReportWidget()
{
  d->Observations.RemoveAll();
}

vtkSlicerRegistrationReportLogic* qSlicerRegistrationReportWidget::logic() const
{
  return d->Logic;
}

vtkMRMLScriptedModuleNode* qSlicerRegistrationReportWidget::workflowNode() const
{
  return d->Workflow;
}

const vtkSlicerRegistrationReportLogic::Report& qSlicerRegistrationReportWidget::report() const
{
  return d->Report;
}

QString qSlicerRegistrationReportWidget::statusText() const
{
  return d->Status->text();
}

QTableWidget* qSlicerRegistrationReportWidget::targetTable() const
{
  return d->Targets;
}

QTableWidget* qSlicerRegistrationReportWidget::stepTable() const
{
  return d->Steps;
}

QTableWidget* qSlicerRegistrationReportWidget::residualTable() const
{
  return d->Residuals;
}

QVector<int> qSlicerRegistrationReportWidget::flaggedResidualRows() const
{
  return d->Flagged;
}

QWidget* qSlicerRegistrationReportWidget::chartsWidget() const
{
  return d->Charts;
}

QVector<qSlicerRegistrationReportWidget::Bar> qSlicerRegistrationReportWidget::treBars() const
{
  return d->TreChart->ComputeLayout(QRectF(d->TreChart->rect())).Bars;
}

QVector<qSlicerRegistrationReportWidget::Bar> qSlicerRegistrationReportWidget::stepBars() const
{
  return d->StepChart->ComputeLayout(QRectF(d->StepChart->rect())).Bars;
}

double qSlicerRegistrationReportWidget::trePixelsPerMm() const
{
  return d->TreChart->ComputeLayout(QRectF(d->TreChart->rect())).PixelsPerMm;
}

double qSlicerRegistrationReportWidget::stepPixelsPerMm() const
{
  return d->StepChart->ComputeLayout(QRectF(d->StepChart->rect())).PixelsPerMm;
}

void qSlicerRegistrationReportWidget::setMRMLScene(vtkMRMLScene* scene)
{
  d->Scene = scene;
  d->Workflow = nullptr;
  d->WorkflowChosen = false;
  this->refresh();
}

void qSlicerRegistrationReportWidget::setWorkflowNode(vtkMRMLScriptedModuleNode* node)
{
  d->Workflow = node;
  d->WorkflowChosen = node != nullptr;
  this->refresh();
}

void qSlicerRegistrationReportWidget::onMRMLEvent(vtkObject*, unsigned long, void* clientData, void*)
{
  static_cast<qSlicerRegistrationReportWidget*>(clientData)->scheduleRefresh();
}

void qSlicerRegistrationReportWidget::scheduleRefresh()
{
  // Many events arrive per user action (a workflow step touches several
  // nodes): recompute once, on the next turn of the event loop.
  if (!d->RefreshPending)
  {
    d->RefreshPending = true;
    QTimer::singleShot(0, this, &qSlicerRegistrationReportWidget::refresh);
  }
}

void qSlicerRegistrationReportWidget::refresh()
{
  d->RefreshPending = false;
  d->Observations.RemoveAll();
  if (d->Workflow && (!d->Scene || !d->Scene->IsNodePresent(d->Workflow)))
  {
    d->Workflow = nullptr;
    d->WorkflowChosen = false;
  }
  if (!d->Workflow && !d->WorkflowChosen)
  {
    d->Workflow = Workflow::FindParameterNode(d->Scene);
  }
  d->Observations.ObserveSceneContent(d->Scene);
  d->Report = ReportLogic::Report();
  QString status;
  if (!d->Workflow)
  {
    status = d->Scene ? tr("No registration workflow in the scene.") : tr("No scene.");
  }
  else
  {
    // Every node the report reads: a change to any of them changes the report.
    d->Observations.Observe(d->Workflow, vtkCommand::ModifiedEvent);
    std::vector<std::string> roles = { Workflow::TargetsRole(), ReportLogic::MeasuredTargetsRole(),
      ReportLogic::MeasuredTargetsSecondaryRole() };
    for (const ReportLogic::StepDefinition& s : d->Logic->GetSteps())
    {
      for (const std::string& r : { s.TransformRole, s.TruthRole, s.ModelPointsRole, s.TrackerPointsRole })
      {
        roles.push_back(r);
      }
    }
    std::sort(roles.begin(), roles.end());
    roles.erase(std::unique(roles.begin(), roles.end()), roles.end());
    for (const std::string& role : roles)
    {
      if (!role.empty())
      {
        d->Observations.Observe(d->Workflow->GetNodeReference(role), vtkCommand::AnyEvent);
      }
    }
    try
    {
      d->Report = d->Logic->Compute(d->Workflow);
      const std::string& g = d->Report.GroundTruth;
      const QString truth = g == "transforms" ? tr("true transforms (simulated session)") :
        g == "measured targets"               ? tr("target positions in tracker coordinates") :
        g == "none"                           ? tr("none: TRE not available, predicted TRE shown") :
                                                QString::fromStdString(g);
      status = tr("Workflow '%1' at '%2'; %3 targets; ground truth: %4.")
                 .arg(QString::fromUtf8(d->Workflow->GetName() ? d->Workflow->GetName() : ""))
                 .arg(QString::fromStdString(d->Report.WorkflowStep))
                 .arg(d->Report.TargetLabels.size())
                 .arg(truth);
      if (!d->Report.TreIncrease.empty())
      {
        const auto& s = d->Report.TreIncreaseSummary;
        status += tr(" TRE increase primary → secondary: %1%2 ± %3 mm (mean ± SD).")
                    .arg(s.Mean >= 0 ? "+" : "")
                    .arg(s.Mean, 0, 'f', 2)
                    .arg(s.StandardDeviation, 0, 'f', 2);
      }
      if (d->Report.Steps.empty())
      {
        status += tr(" No registration computed yet.");
      }
    }
    catch (const std::exception& e)
    {
      status = tr("No report: %1").arg(QString::fromUtf8(e.what()));
    }
  }
  d->Status->setText(status);

  const ReportLogic::Report& r = d->Report;
  // Target table: TRE per step, then the predictions, then SR - ICP.
  QStringList headers = { tr("Target") };
  std::vector<std::pair<int, bool>> columns; // step index, predicted?
  for (int s = 0; s < static_cast<int>(r.Steps.size()); ++s)
  {
    headers << tr("TRE %1 (mm)").arg(QString::fromStdString(r.Steps[s].Definition.Key));
    columns.push_back({ s, false });
  }
  for (int s = 0; s < static_cast<int>(r.Steps.size()); ++s)
  {
    if (!r.Steps[s].PredictedTre.empty())
    {
      headers << tr("Predicted %1 (mm)").arg(QString::fromStdString(r.Steps[s].Definition.Key));
      columns.push_back({ s, true });
    }
  }
  const bool increase = !r.TreIncrease.empty();
  if (increase)
  {
    headers << tr("SR − ICP (mm)");
  }
  d->Targets->clear();
  d->Targets->setColumnCount(headers.size());
  d->Targets->setHorizontalHeaderLabels(headers);
  d->Targets->setRowCount(static_cast<int>(r.TargetLabels.size()));
  for (int t = 0; t < static_cast<int>(r.TargetLabels.size()); ++t)
  {
    d->Targets->setItem(t, 0, new QTableWidgetItem(QString::fromStdString(r.TargetLabels[t])));
    for (int c = 0; c < static_cast<int>(columns.size()); ++c)
    {
      const ReportLogic::StepReport& s = r.Steps[columns[c].first];
      const std::vector<double>& values = columns[c].second ? s.PredictedTre : s.Tre;
      d->Targets->setItem(t, c + 1, NumberItem(t < static_cast<int>(values.size()) ? values[t] : NaN));
    }
    if (increase)
    {
      d->Targets->setItem(t, static_cast<int>(columns.size()) + 1, NumberItem(r.TreIncrease[t]));
    }
  }

  // Step table.
  d->Steps->setRowCount(static_cast<int>(r.Steps.size()));
  for (int s = 0; s < static_cast<int>(r.Steps.size()); ++s)
  {
    const ReportLogic::StepReport& step = r.Steps[s];
    auto* name = new QTableWidgetItem(QString::fromStdString(step.Definition.Key + " " + step.Definition.ErrorName));
    name->setToolTip(QString::fromStdString(step.Definition.Name));
    d->Steps->setItem(s, 0, name);
    d->Steps->setItem(s, 1, NumberItem(step.Error));
    d->Steps->setItem(s, 2, NumberItem(step.HasTre ? step.TreSummary.Mean : NaN));
    d->Steps->setItem(s, 3, NumberItem(step.HasTre ? step.TreSummary.StandardDeviation : NaN));
    d->Steps->setItem(s, 4, NumberItem(step.HasTre ? step.TreSummary.Maximum : NaN));
    d->Steps->setItem(s, 5, NumberItem(step.Fle));
    auto* source = new QTableWidgetItem(step.FleSource.empty() ? QStringLiteral("-") : QString::fromStdString(step.FleSource));
    source->setToolTip(source->text());
    d->Steps->setItem(s, 6, source);
  }

  // Residual table, the worst of each step flagged.
  d->Flagged.clear();
  int rows = 0;
  for (const ReportLogic::StepReport& step : r.Steps)
  {
    rows += static_cast<int>(step.Residuals.size());
  }
  d->Residuals->setRowCount(rows);
  int row = 0;
  for (const ReportLogic::StepReport& step : r.Steps)
  {
    for (int i = 0; i < static_cast<int>(step.Residuals.size()); ++i, ++row)
    {
      d->Residuals->setItem(row, 0, new QTableWidgetItem(QString::fromStdString(step.Definition.Key)));
      d->Residuals->setItem(row, 1, new QTableWidgetItem(QString::fromStdString(step.FiducialLabels[i])));
      d->Residuals->setItem(row, 2, NumberItem(step.Residuals[i]));
      if (i == step.WorstFiducial)
      {
        d->Flagged.push_back(row);
        for (int c = 0; c < 3; ++c)
        {
          QTableWidgetItem* item = d->Residuals->item(row, c);
          QFont f = item->font();
          f.setBold(true);
          item->setFont(f);
          item->setForeground(QColor(200, 0, 0));
          item->setToolTip(tr("Largest residual of the %1").arg(QString::fromStdString(step.Definition.Name)));
        }
      }
    }
  }

  // Charts.
  ReportChart* tre = d->TreChart;
  tre->Categories.clear();
  tre->Series.clear();
  tre->Values.clear();
  tre->Colours.clear();
  tre->EmptyMessage = r.Steps.empty() ? tr("No registration computed yet.") :
    r.TargetLabels.empty()            ? tr("No targets: reference a markups list under the workflow's 'targets' role.") :
                                        tr("No ground truth: the TRE needs the true transforms or measured targets.");
  ReportChart* cmp = d->StepChart;
  cmp->Categories.clear();
  cmp->Series = QStringList{ tr("mean") };
  cmp->Values.assign(1, {});
  cmp->Errors.assign(1, {});
  cmp->Colours.clear();
  cmp->EmptyMessage = tre->EmptyMessage;
  for (const std::string& label : r.TargetLabels)
  {
    tre->Categories << QString::fromStdString(label);
  }
  for (int s = 0; s < static_cast<int>(r.Steps.size()); ++s)
  {
    const ReportLogic::StepReport& step = r.Steps[s];
    if (!step.HasTre)
    {
      continue;
    }
    const QString key = QString::fromStdString(step.Definition.Key);
    tre->Series << key;
    tre->Values.push_back(step.Tre);
    tre->Colours.push_back(StepColour(step.Definition.Key, s));
    cmp->Categories << key;
    cmp->Values[0].push_back(step.TreSummary.Mean);
    cmp->Errors[0].push_back(step.TreSummary.StandardDeviation);
    cmp->Colours.push_back(StepColour(step.Definition.Key, s));
  }
  if (tre->Series.isEmpty())
  {
    tre->Categories.clear();
  }
  tre->update();
  cmp->update();
  // The target and step tables as tall as their rows (up to 12), so the
  // charts get the rest of the panel.
  for (QTableWidget* table : { d->Targets, d->Steps })
  {
    const int shown = std::min(12, std::max(1, table->rowCount()));
    table->setFixedHeight(table->horizontalHeader()->sizeHint().height() + shown * table->verticalHeader()->defaultSectionSize() +
      2 * table->frameWidth() + (table->rowCount() > 12 ? 0 : 2));
  }
  d->ExportCsv->setEnabled(!r.Steps.empty());
  d->ExportPng->setEnabled(!r.Steps.empty());
  emit this->reportUpdated();
}

bool qSlicerRegistrationReportWidget::exportCsv(const QString& requested)
{
  QString path = requested;
  if (path.isEmpty())
  {
    path = QFileDialog::getSaveFileName(this, tr("Export the TRE report"), QString(), tr("CSV (*.csv)"));
    if (path.isEmpty())
    {
      return false;
    }
  }
  try
  {
    ReportLogic::WriteCsv(d->Report, path.toStdString());
  }
  catch (const std::exception& e)
  {
    d->Status->setText(tr("CSV not written: %1").arg(QString::fromUtf8(e.what())));
    return false;
  }
  emit this->exported(path);
  return true;
}

bool qSlicerRegistrationReportWidget::exportPng(const QString& requested)
{
  QString path = requested;
  if (path.isEmpty())
  {
    path = QFileDialog::getSaveFileName(this, tr("Export the TRE charts"), QString(), tr("PNG (*.png)"));
    if (path.isEmpty())
    {
      return false;
    }
  }
  const QSize size = pngSize();
  QImage image(size, QImage::Format_RGB32);
  image.fill(Qt::white);
  {
    // Drawn at half size and scaled: text and margins keep the panel's proportions.
    QPainter p(&image);
    p.scale(2.0, 2.0);
    const double w = size.width() / 2.0, half = size.height() / 4.0;
    d->TreChart->Paint(p, QRectF(0, 0, w, half));
    d->StepChart->Paint(p, QRectF(w * 0.2, half, w * 0.6, half));
  }
  // QSaveFile writes beside the target and renames on commit: a failed
  // export leaves the previous picture.
  QSaveFile file(path);
  if (!file.open(QIODevice::WriteOnly) || !image.save(&file, "PNG") || !file.commit())
  {
    d->Status->setText(tr("PNG not written: cannot write %1: %2").arg(path, file.errorString()));
    file.cancelWriting();
    return false;
  }
  emit this->exported(path);
  return true;
}
