// qSlicerRegistrationModuleWidget: the Registration module's panel for
// paired-point registration of two markups lists (as SlicerIGT's Fiducial
// Registration Wizard): choose moving, fixed and output, run, and read the
// FRE, each pair's residual with the worst flagged, the leave-one-out errors
// and the expected FRE (Fitzpatrick, West and Maurer 1998); undo the run.
// The numbers come from vtkSlicerRegistrationLogic; the panel only shows them.
#ifndef qSlicerRegistrationModuleWidget_h
#define qSlicerRegistrationModuleWidget_h

#include <QWidget>

#include <memory>

class QTableWidget;
class vtkMRMLScene;
class vtkSlicerRegistrationLogic;
class qMRMLNodeComboBox;

class qSlicerRegistrationModuleWidget : public QWidget
{
  Q_OBJECT
public:
  enum ResidualColumn
  {
    LabelColumn = 0,
    ResidualColumn,
    LeaveOneOutColumn,
    ResidualColumnCount
  };

  explicit qSlicerRegistrationModuleWidget(QWidget* parent = nullptr);
  ~qSlicerRegistrationModuleWidget() override;

  vtkSlicerRegistrationLogic* logic() const;
  qMRMLNodeComboBox* movingSelector() const;
  qMRMLNodeComboBox* fixedSelector() const;
  qMRMLNodeComboBox* outputSelector() const;
  /// The residual table (one row per pair).
  QTableWidget* residualTable() const;
  /// The result line as shown ("FRE 0.52 mm (expected 0.49 mm ...)"), or the refusal.
  QString resultText() const;
  /// The FRE of the last successful run (mm), NaN before.
  double lastFre() const;
  /// The row flagged as the worst pair, -1 when none.
  int flaggedRow() const;

public slots:
  void setMRMLScene(vtkMRMLScene* scene);
  /// Runs the registration with the current selection.
  bool registerPairedPoints();
  /// Restores the output transform's previous matrix.
  bool undo();

signals:
  void registrationDone(bool success);

private:
  struct Private;
  std::unique_ptr<Private> d;
};

#endif
