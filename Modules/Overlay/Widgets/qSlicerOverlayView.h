// qSlicerOverlayView: the augmented-reality view of the Overlay module
// (issue 9): the laparoscope frame with the scene's models, targets and
// fiducials drawn by vtkSlicerOverlayLogic (Logic/Projection, after the
// liver paper, Thompson et al., SPIE 2015, sections 2.6 and 3.5), shown
// scaled to fit with its aspect kept. It takes a frame (PNG) or a video to
// step through, a camera calibration (a folder of calib.*.txt files in either
// spelling, or OpenCV YAML), the CameraToWorld transform node and an opacity,
// and redraws when the scene's models, markups or transforms change. With
// model landmarks and the pixels picked for them it shows the projected
// error (pixels, and mm on the plane at each landmark's depth).
#ifndef qSlicerOverlayView_h
#define qSlicerOverlayView_h

#include <QImage>
#include <QString>
#include <QWidget>

#include <Eigen/Core>

#include <functional>
#include <memory>
#include <vector>

class vtkMRMLNode;
class vtkMRMLScene;
class vtkSlicerOverlayLogic;
class qMRMLNodeComboBox;

namespace lapnav
{
namespace calibration
{
struct CameraModel;
}
namespace reconstruction
{
struct Image;
}
} // namespace lapnav

class qSlicerOverlayView : public QWidget
{
  Q_OBJECT
public:
  explicit qSlicerOverlayView(QWidget* parent = nullptr);
  ~qSlicerOverlayView() override;

  vtkSlicerOverlayLogic* logic() const;
  vtkMRMLScene* mrmlScene() const;
  qMRMLNodeComboBox* cameraPoseSelector() const;
  qMRMLNodeComboBox* landmarkSelector() const;

  /// The picture as shown (the logic's result, RGB, at the frame's size);
  /// the bare frame when nothing could be drawn; null without a frame.
  QImage shownImage() const;
  /// Where the canvas draws it in the widget (aspect kept, centred).
  QRectF imageRectInWidget() const;
  /// The message shown instead of, or over, the overlay ("" when drawn).
  QString messageText() const;
  /// The target legend as shown, one line per marker ("tumour (Targets):
  /// hidden"; above eight markers a count line and the first hidden ones),
  /// and the projected-error line.
  QString legendText() const;
  QString projectedErrorText() const;
  /// Whether the last redraw produced an overlay, and its markers' states.
  bool hasOverlay() const;
  int markerCount() const;
  Eigen::Vector2d markerPixel(int index) const;
  bool markerVisible(int index) const;
  /// Projected error of the last redraw (NaN without landmarks).
  double projectedErrorRmsPixels() const;
  double projectedErrorRmsMillimetres() const;

  bool hasCalibration() const;
  int frameCount() const;
  int frameIndex() const;
  double opacity() const;
  /// A redraw is queued or running (the picture is rendered off screen on
  /// a worker thread from a copy of the scene's models, markups and
  /// transforms; the window stays responsive).
  bool isUpdatePending() const;
  /// Processes events until the picture is up to date; false on timeout. For tests.
  bool waitForUpdate(int milliseconds);
  /// Called on the worker thread before each redraw renders (tests use it to
  /// check that the GUI thread keeps running).
  void setWorkerHook(std::function<void()> hook);

public slots:
  void setMRMLScene(vtkMRMLScene* scene);
  /// A PNG (or any image OpenCV reads) as the only frame.
  bool loadFrame(const QString& path);
  /// The frames of a video file (at most `maxFrames`), shown one at a time.
  bool loadVideo(const QString& path, int maxFrames = 300);
  void setFrame(const lapnav::reconstruction::Image& frame);
  void setFrameIndex(int index);
  /// A calibration folder (calib.left.intrinsic(s).txt, ...) or file; for a
  /// folder the camera of `side` ("left" or "right").
  bool loadCalibration(const QString& folderOrFile, const QString& side = QString("left"));
  void setCamera(const lapnav::calibration::CameraModel& camera);
  void setCameraPoseNode(vtkMRMLNode* cameraToWorld);
  /// Replaces every model's opacity, in [0, 1].
  void setOpacity(double opacity);
  /// The frame is already undistorted (no distortion applied to the models).
  void setFrameUndistorted(bool undistorted);
  void setDrawLabels(bool draw);
  void setLandmarkNode(vtkMRMLNode* markups);
  /// Pixels picked on the frame for the landmarks, in order ("x y" per line).
  bool loadPickedPixels(const QString& path);
  void setPickedPixels(const std::vector<Eigen::Vector2d>& pixels);
  void browseFrame();
  void browseVideo();
  void browseCalibration();
  void browsePickedPixels();
  /// Redraws now, on the GUI thread, instead of from the event loop.
  void updateNow();
  /// Writes the shown picture (PNG).
  bool saveImage(const QString& path) const;

signals:
  void overlayUpdated();

private:
  struct Private;
  std::unique_ptr<Private> d;
};

#endif
