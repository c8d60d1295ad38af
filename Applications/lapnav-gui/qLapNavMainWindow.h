// The lapnav-gui main window, laid out as Slicer's: a module selector and the
// module's panel on the left (Data, Segmentation, Alignment, Registration,
// Workflow, Report, Overlay), the views on the right (3D and CT slice, or
// the AR view of the laparoscope image), File > Open/Save scene
// through the scene library with recent files, and a question before
// unsaved changes are lost.
#ifndef qLapNavMainWindow_h
#define qLapNavMainWindow_h

#include <QMainWindow>
#include <QMessageBox>

#include <functional>
#include <memory>

class vtkMRMLScene;
class qLapNavTaskRunner;
class qMRMLDataTreeWidget;
class qMRMLSliceView;
class qMRMLThreeDView;
class qMRMLTransformSliders;
class qSlicerOverlayView;
class qSlicerRegistrationModuleWidget;
class qSlicerRegistrationReportWidget;
class qSlicerRegistrationWorkflowWidget;
class qSlicerSegmentationModuleWidget;
namespace lapnav
{
namespace tracking
{
class TrackedToolSource;
}
} // namespace lapnav

class qLapNavMainWindow : public QMainWindow
{
  Q_OBJECT
public:
  explicit qLapNavMainWindow(QWidget* parent = nullptr);
  ~qLapNavMainWindow() override;

  vtkMRMLScene* mrmlScene() const;
  qMRMLThreeDView* threeDView() const;
  qMRMLSliceView* sliceView() const;
  qMRMLDataTreeWidget* dataPanel() const;
  qMRMLTransformSliders* alignmentPanel() const;
  qSlicerRegistrationModuleWidget* registrationPanel() const;
  qSlicerSegmentationModuleWidget* segmentationPanel() const;
  qSlicerRegistrationWorkflowWidget* workflowPanel() const;
  qSlicerRegistrationReportWidget* reportPanel() const;
  /// The AR view (right-hand side, "AR view" tab).
  qSlicerOverlayView* overlayView() const;
  /// "3D and slice" or "AR view": the views shown on the right.
  QString currentViewLayout() const;
  qLapNavTaskRunner* taskRunner() const;

  /// Module panel names, in the selector's order ("Data", "Alignment", ...).
  QStringList moduleNames() const;
  QString currentModule() const;

  /// Whether the scene changed since it was opened or saved.
  bool hasUnsavedChanges() const;
  /// Replaces the question asked before unsaved changes are lost (tests):
  /// returns Save, Discard or Cancel.
  void setUnsavedChangesQuestion(std::function<QMessageBox::StandardButton()> question);
  /// Replaces the error box (tests): receives the message.
  void setErrorReporter(std::function<void(const QString&)> reporter);

  /// Loads a scene file (.mrml or .mrb), replacing the current scene after
  /// asking about unsaved changes. False, with the error reported and the
  /// current scene unchanged, when the file cannot be read.
  bool openScene(const QString& fileName);
  /// Saves atomically (a failed save keeps the old file) and reports errors.
  bool saveScene(const QString& fileName);
  /// Renders the whole window (views included) into a PNG.
  bool saveScreenshot(const QString& fileName);

  /// Connects to an OpenIGTLink tracking server (PLUS) on its own thread; the
  /// panels that read tracked tools (the alignment's pick-up mode, the
  /// registration workflow) use it. False (error reported) for a bad address.
  bool connectTracker(const QString& host, int port);
  void disconnectTracker();
  /// The tracker the panels read (not owned when set here; tests give a fake).
  void setTrackedToolSource(lapnav::tracking::TrackedToolSource* source);
  lapnav::tracking::TrackedToolSource* trackedToolSource() const;
  /// The tool whose pose picks up the aligned model ("PointerToTracker").
  void setPickUpToolName(const QString& transformName);
  /// "Tracker: not connected", "Tracker: OpenIGTLink 127.0.0.1:18944 (connected)".
  QString trackerStatus() const;

public slots:
  void selectModule(const QString& name);
  void newScene();

protected:
  void closeEvent(QCloseEvent* event) override;

private:
  struct Private;
  std::unique_ptr<Private> d;
  /// True when it is fine to drop the scene (saved, discarded, or unchanged).
  bool maybeSave();
  /// Gives the module panels the scene (again after it was replaced).
  void setPanelsScene();
};

#endif
