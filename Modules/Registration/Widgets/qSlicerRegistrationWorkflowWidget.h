// qSlicerRegistrationWorkflowWidget: the registration wizard of the two-step
// OR workflow (Joeres, Mielke and Hansen, IJCARS), over
// vtkSlicerRegistrationWorkflowLogic: the five steps with the current one
// highlighted and the done ones ticked with their task completion time, the
// step's instructions, the point to touch next, the counts, the actions of
// the step (record a point, trace with the pedal held, register, store,
// skip, undo) and each step's result (FRE, RMS, TCT). Every number and every
// refusal comes from the logic; the panel only shows them. The pointer's tip
// is read from a lapnav::tracking::TrackedToolSource; the ICP runs on a
// qLapNavTaskRunner so the window stays responsive.
#ifndef qSlicerRegistrationWorkflowWidget_h
#define qSlicerRegistrationWorkflowWidget_h

#include <QString>
#include <QWidget>

#include <functional>
#include <memory>

class QLabel;
class QListWidget;
class QProgressBar;
class QPushButton;
class qLapNavTaskRunner;
class qMRMLNodeComboBox;
class vtkMRMLScene;
class vtkObject;
class vtkSlicerRegistrationWorkflowLogic;
namespace lapnav::tracking
{
class TrackedToolSource;
}

class qSlicerRegistrationWorkflowWidget : public QWidget
{
  Q_OBJECT
public:
  explicit qSlicerRegistrationWorkflowWidget(QWidget* parent = nullptr);
  ~qSlicerRegistrationWorkflowWidget() override;

  vtkSlicerRegistrationWorkflowLogic* logic() const;

  /// The pointer (not owned; it must outlive the panel or be reset to
  /// nullptr first). Its transform `toolName` is the calibrated tip.
  void setToolSource(lapnav::tracking::TrackedToolSource* source);
  lapnav::tracking::TrackedToolSource* toolSource() const;
  /// Default "StylusTipToTracker" (PLUS's name for the tip-calibrated pointer).
  void setToolName(const QString& name);
  QString toolName() const;

  /// Runs the ICP on `runner` (not owned; e.g. the main window's, so its
  /// status bar shows the progress). By default the panel has its own.
  void setTaskRunner(qLapNavTaskRunner* runner);
  qLapNavTaskRunner* taskRunner() const;

  /// How often the pointer is sampled while the pedal is held (ms, default 20).
  void setPedalSamplingInterval(int milliseconds);
  /// A foot pedal that types a key: held down = pedal down (default F8; 0 = none).
  void setPedalKey(int key);
  int pedalKey() const;

  /// Test hook: called on the worker thread with each progress fraction of
  /// the ICP (at least once, at 0, before it starts).
  void setComputeProgressHook(std::function<void(double fraction)> hook);

  // --- what the panel shows (the tests read these) ---
  qMRMLNodeComboBox* modelSelector() const;
  qMRMLNodeComboBox* landmarksSelector() const;
  /// The step highlighted in the list (vtkSlicerRegistrationWorkflowLogic::Step), -1 without a workflow.
  int shownStep() const;
  /// The list entry of a step ("✓ 2. Landmark acquisition (TCT 44.0 s)").
  QString stepText(int step) const;
  bool isStepTicked(int step) const;
  QString instructionsText() const;
  /// "Touch landmark 2 of 4: lower pole", or "" when no point is due.
  QString pointToAcquireText() const;
  /// "143 / 200 surface points (ICP from 200)".
  QString countsText() const;
  /// A completed step's result line ("Initial alignment: FRE 1.38 mm, TCT 44.0 s"), else "".
  QString resultText(int step) const;
  /// The optional FFD refinement's result line (after RefineSecondary), else "".
  QString refinementText() const;
  /// The logic's message of the last action (a refusal is drawn in red).
  QString messageText() const;
  bool messageIsRefusal() const;
  QString pointerStatusText() const;
  /// True while the ICP runs (every action is disabled then).
  bool isBusy() const;
  bool isPedalDown() const;
  /// Tip positions sampled since the pedal went down.
  int strokeSampleCount() const;

  QPushButton* startButton() const;
  QPushButton* planButton() const;
  QPushButton* suggestButton() const;
  QPushButton* startTimingButton() const;
  QPushButton* recordButton() const;
  QPushButton* pedalButton() const;
  QPushButton* registerButton() const;
  QPushButton* storeButton() const;
  QPushButton* skipButton() const;
  QPushButton* undoButton() const;
  QProgressBar* progressBar() const;

public slots:
  void setMRMLScene(vtkMRMLScene* scene);
  /// A new workflow on the selected model.
  bool startWorkflow();
  /// Resumes the scene's workflow parameter node (a reloaded scene); false when there is none.
  bool resumeWorkflow();
  /// Plans the selected markups list's points (model coordinates, with their labels).
  bool planLandmarks();
  /// Plans the poles and borders of the model (the simulator's planner).
  bool planSuggestedLandmarks();
  /// The current step's task starts now (the pointer's clock), e.g. after the resection.
  bool startStepTiming();
  /// Records the pointer tip as the step's next point (landmark, fiducial, re-acquired fiducial).
  bool recordPoint();
  /// Pedal down: sample the tip on a timer; pedal up: hand the stroke to the logic.
  void setPedalDown(bool down);
  /// One sample of the tip while the pedal is held (the timer calls it).
  void samplePointer();
  /// Initial alignment, primary (ICP, on the task runner: true = started) or secondary registration.
  bool registerStep();
  bool storeFiducials();
  bool skipFiducial();
  bool undo();
  /// Re-reads everything shown from the logic.
  void updateFromLogic();

signals:
  /// The point to touch next (world RAS: on the model as it is drawn), to
  /// centre the 3D view on it; an empty label (and NaN) when none is due.
  void pointToAcquireChanged(QString label, double r, double a, double s);
  /// After every action: the logic's answer.
  void actionDone(bool success, const QString& message);
  /// The workflow moved to another step (or another workflow became current).
  void stepChanged(int step);
  void primaryRegistrationFinished(bool success);

protected:
  bool eventFilter(QObject* watched, QEvent* event) override;

private:
  struct Private;
  std::unique_ptr<Private> d;
  void showResult(bool success, const QString& message);
  double now() const;
  bool readTip(double tip[3], double& timestamp, QString& problem) const;
  void scheduleUpdate();
  void finishPrimary(const QString& error, unsigned generation);
  static void onMRMLEvent(vtkObject* caller, unsigned long event, void* clientData, void* callData);
};

#endif
