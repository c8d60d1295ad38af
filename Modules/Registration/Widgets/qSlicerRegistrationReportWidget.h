// qSlicerRegistrationReportWidget: the TRE reporting panel of the two-step
// registration workflow (issue 9; Joeres, Mielke and Hansen's evaluation):
// a table of targets with the TRE of every registration step (IA, ICP, SR and
// an FFD-refined SR when the workflow has one) and the Fitzpatrick
// prediction, a table of steps (FRE or RMS, mean, SD and maximum TRE), the
// per-fiducial residuals with the worst of each paired-point step in bold
// red, a grouped bar chart of the TRE per target (one bar per step) and the
// step comparison (mean +- SD per step, like the paper's Fig. 6); export as
// CSV and PNG. Every number comes from vtkSlicerRegistrationReportLogic; the
// panel only shows it, and recomputes when a node of the workflow changes.
#ifndef qSlicerRegistrationReportWidget_h
#define qSlicerRegistrationReportWidget_h

#include "vtkSlicerRegistrationReportLogic.h"

#include <QRectF>
#include <QSize>
#include <QString>
#include <QVector>
#include <QWidget>

#include <memory>

class QTableWidget;
class vtkMRMLScene;
class vtkMRMLScriptedModuleNode;

class qSlicerRegistrationReportWidget : public QWidget
{
  Q_OBJECT
public:
  explicit qSlicerRegistrationReportWidget(QWidget* parent = nullptr);
  ~qSlicerRegistrationReportWidget() override;

  vtkSlicerRegistrationReportLogic* logic() const;
  /// The workflow shown (the scene's first one unless set), or nullptr.
  vtkMRMLScriptedModuleNode* workflowNode() const;
  /// The report shown (empty before a workflow is found).
  const vtkSlicerRegistrationReportLogic::Report& report() const;
  /// "Ground truth: ..." or why nothing is shown.
  QString statusText() const;

  /// Column 0 the target label, then "TRE <step> (mm)" per step, "Predicted
  /// <step> (mm)" per paired-point step, and "SR - ICP (mm)"; the number shown
  /// is in Qt::UserRole (NaN cells show "n/a").
  QTableWidget* targetTable() const;
  /// One row per step: step, FRE/RMS, mean, SD, max TRE, mean prediction, FLE used.
  QTableWidget* stepTable() const;
  /// One row per fiducial of each paired-point step: step, fiducial, residual.
  QTableWidget* residualTable() const;
  /// Rows of residualTable() flagged as the worst of their step (bold, red).
  QVector<int> flaggedResidualRows() const;
  /// The two charts (what Export PNG draws).
  QWidget* chartsWidget() const;

  /// A bar as painted, for tests: its value (mm) and rectangle in the chart's pixels.
  struct Bar
  {
    QString Category; ///< target (TRE chart) or step (comparison chart)
    QString Series;   ///< step (TRE chart) or "mean" (comparison chart)
    double Value = 0.0;
    double Error = 0.0; ///< SD whisker half-length (mm), comparison chart only
    QRectF Rect;
  };
  /// The grouped TRE bars, target by target, step by step (empty without ground truth).
  QVector<Bar> treBars() const;
  /// The step comparison's bars (mean TRE, SD whiskers).
  QVector<Bar> stepBars() const;
  /// Pixels per mm of the TRE chart's and the comparison chart's value axis.
  double trePixelsPerMm() const;
  double stepPixelsPerMm() const;
  /// Size of the image Export PNG writes.
  static QSize pngSize() { return QSize(1200, 900); }

public slots:
  void setMRMLScene(vtkMRMLScene* scene);
  /// Shows this workflow (nullptr: the scene's first one).
  void setWorkflowNode(vtkMRMLScriptedModuleNode* node);
  /// Recomputes the report from the workflow's nodes (also done, once per
  /// event-loop turn, after any of them changed).
  void refresh();
  /// Writes the report's CSV; an empty path asks for one. False (status says why) on failure.
  bool exportCsv(const QString& path = QString());
  /// Writes both charts as a pngSize() PNG (atomically); an empty path asks for one.
  bool exportPng(const QString& path = QString());

signals:
  void reportUpdated();
  void exported(const QString& path);

private:
  struct Private;
  std::unique_ptr<Private> d;
  static void onMRMLEvent(vtkObject* caller, unsigned long event, void* clientData, void* callData);
  void scheduleRefresh();
};

#endif
