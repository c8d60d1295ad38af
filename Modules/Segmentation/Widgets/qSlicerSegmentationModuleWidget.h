// qSlicerSegmentationModuleWidget: the Segmentation module's panel (issue 9),
// after Slicer's Segment Editor with its seed-based effects: load a CT, click
// seeds (inside the organ, optionally background) in a slice view, choose the
// method (random walker, Grady 2006; fast marching + geodesic active contour,
// the thesis's method) and its main parameters, run off the GUI thread, see
// the outline in the slice view and the surface in the 3D view, read the
// volume and the Dice against a reference label, export the surface.
// The numbers come from Logic/Segmentation and vtkSlicerSegmentationLogic;
// the panel only shows them.
#ifndef qSlicerSegmentationModuleWidget_h
#define qSlicerSegmentationModuleWidget_h

#include <QString>
#include <QWidget>

#include <functional>
#include <memory>

class QProgressBar;
class QPushButton;
class vtkMRMLMarkupsFiducialNode;
class vtkMRMLModelNode;
class vtkMRMLScalarVolumeNode;
class vtkMRMLScene;
class vtkMRMLSegmentationNode;
class vtkSlicerSegmentationLogic;
class qLapNavTaskRunner;
class qMRMLNodeComboBox;
class qMRMLSliceView;
class qMRMLThreeDView;

namespace lapnav::segmentation
{
struct SeededSegmentationOptions;
}

class qSlicerSegmentationModuleWidget : public QWidget
{
  Q_OBJECT
public:
  /// What a click in the slice view places.
  enum SeedMode
  {
    ForegroundSeeds = 0,
    BackgroundSeeds
  };
  Q_ENUM(SeedMode)

  explicit qSlicerSegmentationModuleWidget(QWidget* parent = nullptr);
  ~qSlicerSegmentationModuleWidget() override;

  vtkSlicerSegmentationLogic* logic() const;
  vtkMRMLScene* mrmlScene() const;
  qMRMLNodeComboBox* volumeSelector() const;
  qMRMLNodeComboBox* referenceSelector() const;
  qLapNavTaskRunner* taskRunner() const;
  qMRMLSliceView* sliceView() const;
  QProgressBar* progressBar() const;
  QPushButton* runButton() const;
  QPushButton* exportButton() const;

  vtkMRMLScalarVolumeNode* volumeNode() const;
  /// The seed lists the panel fills ("Seeds", "BackgroundSeeds"), created on demand.
  vtkMRMLMarkupsFiducialNode* seedNode() const;
  vtkMRMLMarkupsFiducialNode* backgroundSeedNode() const;
  /// The last result (nullptr before a successful run).
  vtkMRMLSegmentationNode* segmentationNode() const;
  vtkMRMLModelNode* modelNode() const;

  SeedMode seedMode() const;
  /// The options a run uses now (method, parameters, seeds from the lists, ROI).
  lapnav::segmentation::SeededSegmentationOptions currentOptions() const;
  /// The result line as shown ("kidney: 126.31 mL, Dice 0.910 ..."), or the refusal.
  QString resultText() const;
  /// The status line (what happened last: loading, a refused seed, export).
  QString statusText() const;
  /// Figures of the last successful run; NaN before (Dice: or without a reference).
  double lastVolumeMl() const;
  double lastDice() const;
  bool isRunning() const;

  /// Called on the worker thread before the segmentation starts (tests use it
  /// to check that the GUI thread keeps running; also a place to throttle).
  void setWorkerHook(std::function<void()> hook);

public slots:
  void setMRMLScene(vtkMRMLScene* scene);
  /// Connects clicks (positionClicked) to seed placement and shows the CT,
  /// the seeds and the result's outline in `view`.
  void setSliceView(qMRMLSliceView* view);
  /// The 3D view brings the surface into view after a run.
  void setThreeDView(qMRMLThreeDView* view);
  /// Use the application's runner (one long task at a time); the panel has its own otherwise.
  void setTaskRunner(qLapNavTaskRunner* runner);

  /// Reads a CT through the module logic and selects it; false (and the
  /// reader's message in the status) when it cannot be read.
  bool loadVolume(const QString& path);
  /// Reads a reference label map (for the Dice) and selects it.
  bool loadReference(const QString& path);
  /// File dialogs for the two above.
  void browseVolume();
  void browseReference();

  void setSeedMode(SeedMode mode);
  /// Adds a seed of the current mode at a RAS position (a slice-view click).
  void addSeedAt(double r, double a, double s);
  void addForegroundSeed(double r, double a, double s);
  void addBackgroundSeed(double r, double a, double s);
  void removeLastSeed();
  void clearSeeds();
  /// method: "random-walker" or "level-set"; organ preset: "kidney" or "liver".
  void setMethod(const QString& method);
  void setPreset(const QString& organ, bool contrast);
  /// Restricts the segmentation to a RAS box (mm); clearRoi() goes back to
  /// the seeds' box grown by the margin.
  void setRoi(double rMin, double rMax, double aMin, double aMax, double sMin, double sMax);
  void clearRoi();
  void setReferenceLabel(int label);
  void setSegmentName(const QString& name);

  /// Starts the segmentation off the GUI thread; false when refused at once
  /// (no CT, no seed, a task running). segmentationFinished() tells the outcome.
  bool run();
  /// Blocks (processing events) until the run finished; for tests.
  bool waitForFinished(int milliseconds);
  /// Writes the surface (STL, OBJ, VTP, VTK, PLY by the extension; LPS on
  /// disk as the scene's model storage writes it, atomically).
  bool exportModel(const QString& path);
  void browseExport();

signals:
  void volumeLoaded(vtkMRMLScalarVolumeNode* volume);
  void seedsChanged();
  void segmentationFinished(bool success);
  void modelExported(const QString& path);

private:
  struct Private;
  std::unique_ptr<Private> d;
};

#endif
