// qMRMLThreeDView: a 3D view of a scene's models and fiducial markups, in
// world (RAS) coordinates through each node's transform chain, after Slicer's
// qMRMLThreeDView and its displayable managers (one VTK actor per displayable
// node, kept in step with the node, its display node and its transforms by
// observation). Rendering goes through QVTKOpenGLNativeWidget.
#ifndef qMRMLThreeDView_h
#define qMRMLThreeDView_h

#include <QWidget>

#include <memory>

class vtkCamera;
class vtkMRMLScene;
class vtkRenderer;
class vtkRenderWindow;
class qMRMLThreeDViewPrivate;

class qMRMLThreeDView : public QWidget
{
  Q_OBJECT
public:
  explicit qMRMLThreeDView(QWidget* parent = nullptr);
  ~qMRMLThreeDView() override;

  vtkMRMLScene* mrmlScene() const;
  vtkRenderer* renderer() const;
  vtkRenderWindow* renderWindow() const;
  vtkCamera* camera() const;
  /// Actors currently shown (models and markups), for tests and screenshots.
  int visibleActorCount() const;
  /// Whether a synchronisation with the scene is pending (it runs from the event loop).
  bool isUpdatePending() const;

public slots:
  void setMRMLScene(vtkMRMLScene* scene);
  /// Brings every actor into view.
  void resetCamera();
  /// Synchronises with the scene now instead of at the next event-loop turn.
  void updateNow();

signals:
  /// The actors were rebuilt or moved (after a node, display or transform change).
  void sceneRendered();

private:
  std::unique_ptr<qMRMLThreeDViewPrivate> d;
  friend class qMRMLThreeDViewPrivate;
};

#endif
