// qMRMLSliceView: one slice of a CT volume with the outlines of a
// segmentation's segments, after Slicer's slice views (qMRMLSliceWidget,
// vtkMRMLSliceNode's SliceToRAS for the axial, coronal and sagittal
// orientations, radiological left-right). The slice is resampled with
// vtkImageReslice and drawn with QPainter, so it needs no OpenGL. A click
// reports its RAS position (seed placement for segmentation).
#ifndef qMRMLSliceView_h
#define qMRMLSliceView_h

#include <QImage>
#include <QWidget>

#include <array>
#include <memory>

class vtkMRMLScalarVolumeNode;
class vtkMRMLSegmentationNode;
class qMRMLSliceViewPrivate;

class qMRMLSliceView : public QWidget
{
  Q_OBJECT
public:
  enum Orientation
  {
    Axial,
    Coronal,
    Sagittal
  };
  Q_ENUM(Orientation)

  explicit qMRMLSliceView(QWidget* parent = nullptr);
  ~qMRMLSliceView() override;

  vtkMRMLScalarVolumeNode* volumeNode() const;
  vtkMRMLSegmentationNode* segmentationNode() const;
  Orientation orientation() const;
  /// Position of the slice plane along its normal (RAS mm: S for axial, A for
  /// coronal, R for sagittal).
  double sliceOffset() const;
  /// The range of offsets that cut the volume.
  void sliceOffsetRange(double& low, double& high) const;

  /// The slice as drawn (before scaling to the widget), for tests and screenshots.
  QImage sliceImage() const;
  /// RAS position of a pixel of sliceImage() (its centre), and the reverse.
  std::array<double, 3> pixelToRas(double column, double row) const;
  std::array<double, 2> rasToPixel(const std::array<double, 3>& ras) const;
  /// RAS position of a widget point (false outside the slice).
  bool widgetToRas(const QPointF& point, std::array<double, 3>& ras) const;
  /// Widget position of a RAS point projected onto the slice (NaN without a volume).
  QPointF rasToWidget(const std::array<double, 3>& ras) const;
  /// Where the slice image is drawn in the widget (null without a volume).
  QRectF imageRect() const;

public slots:
  void setVolumeNode(vtkMRMLScalarVolumeNode* volume);
  void setSegmentationNode(vtkMRMLSegmentationNode* segmentation);
  void setOrientation(Orientation orientation);
  void setSliceOffset(double offset);
  /// Centres the slice on a RAS point (its offset along the normal).
  void setSliceThrough(double r, double a, double s);

signals:
  /// A left click on the slice, at this RAS position.
  void positionClicked(double r, double a, double s);
  void sliceChanged();

protected:
  void paintEvent(QPaintEvent* event) override;
  void mousePressEvent(QMouseEvent* event) override;
  void wheelEvent(QWheelEvent* event) override;

private:
  std::unique_ptr<qMRMLSliceViewPrivate> d;
  friend class qMRMLSliceViewPrivate;
};

#endif
