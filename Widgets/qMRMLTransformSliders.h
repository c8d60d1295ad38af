// qMRMLTransformSliders: the interactive alignment panel, after Slicer's
// qMRMLTransformSliders. Translation (mm) and rotation (degrees) sliders with
// numeric entry, in RAS or in the view (screen) frame, which the liver paper
// (Thompson et al., SPIE 2015, section 2.4) found the intuitive way to move a
// model over the laparoscope image. Each slider is a change relative to the
// matrix at the start of the gesture; releasing it (or finishing a numeric
// entry) commits the change to the undo stack and returns the slider to 0.
// The sliders act in the transform node's parent coordinates (RAS when the
// node has no parent); rotations turn about a centre point in those coordinates.
//
// Pick-up mode: the model follows a tracked rigid body (a pointer or a
// reference held by the surgeon), as if picked up by it -- each update sets
// M = B(t) B(t0)^-1 M(t0), B the body's pose, so the model keeps its pose
// relative to the body from the moment it was picked up. The body's poses are
// read in the node's parent frame (the tracker frame is the world frame, as in
// the registration workflow). Releasing commits one undo step.
#ifndef qMRMLTransformSliders_h
#define qMRMLTransformSliders_h

#include <QWidget>

#include <memory>

class vtkCamera;
class vtkMatrix4x4;
class vtkMRMLLinearTransformNode;
class qMRMLTransformSlidersPrivate;
namespace lapnav
{
namespace tracking
{
class TrackedToolSource;
}
} // namespace lapnav

class qMRMLTransformSliders : public QWidget
{
  Q_OBJECT
public:
  enum CoordinateFrame
  {
    RasFrame,  ///< axes L->R, P->A, I->S
    ViewFrame, ///< axes screen right, screen up, towards the viewer (from the view's camera)
  };
  Q_ENUM(CoordinateFrame)

  explicit qMRMLTransformSliders(QWidget* parent = nullptr);
  ~qMRMLTransformSliders() override;

  vtkMRMLLinearTransformNode* mrmlTransformNode() const;
  CoordinateFrame coordinateFrame() const;
  /// The camera whose axes define the view frame (not owned; may be null).
  void setViewCamera(vtkCamera* camera);
  void setCenterOfRotation(double x, double y, double z);
  /// Slider ranges: translation +/- mm, rotation +/- degrees.
  void setTranslationRange(double mm);

  /// The change the sliders (axis 0..2 translation, 3..5 rotation) make to
  /// the gesture's starting matrix, in the parent frame. Exposed for tests
  /// and for the pick-up mode that drives the same composition.
  void deltaMatrix(const double values[6], vtkMatrix4x4* delta) const;

  bool canUndo() const;
  bool canRedo() const;

  /// The tracked body that drives the pick-up mode (not owned; null disables
  /// it) and its transform name ("PointerToTracker").
  void setTrackedToolSource(lapnav::tracking::TrackedToolSource* source, const QString& transformName);
  bool isPickedUp() const;
  /// What the pick-up mode is doing or why it cannot ("Following PointerToTracker", ...).
  QString pickUpStatus() const;
  /// How often (Hz) the body's pose is read while picked up.
  void setPickUpRate(double hertz);

public slots:
  void setMRMLTransformNode(vtkMRMLLinearTransformNode* node);
  void setCoordinateFrame(CoordinateFrame frame);
  /// Sets slider `axis` (0..2 translation in mm, 3..5 rotation in degrees) and
  /// moves the node live, as dragging does; commit() ends the gesture.
  void setSliderValue(int axis, double value);
  /// Ends the gesture: the change goes on the undo stack, sliders return to 0.
  void commit();
  /// Back to the matrix the node had when it was set (undoable).
  void reset();
  void undo();
  void redo();
  /// Starts following the tracked body; false (status says why) without a
  /// node, a source or a valid pose of the body.
  bool pickUp();
  /// Reads the body's newest pose and moves the node (called by the timer;
  /// public for tests). An invisible body leaves the node where it is.
  void updatePickUp();
  /// Stops following; the whole pick-up becomes one undo step.
  void release();

signals:
  /// The node's matrix was changed by this panel.
  void transformChanged();
  void undoRedoChanged();

private:
  std::unique_ptr<qMRMLTransformSlidersPrivate> d;
  friend class qMRMLTransformSlidersPrivate;
};

#endif
