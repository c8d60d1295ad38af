#include "qMRMLSliceView.h"

#include "qMRMLObservations.h"

#include "vtkMRMLDisplayNode.h"
#include "vtkMRMLScalarVolumeNode.h"
#include "vtkMRMLSegmentationNode.h"

#include <QMouseEvent>
#include <QPainter>
#include <QWheelEvent>

#include <vtkCommand.h>
#include <vtkImageData.h>
#include <vtkImageReslice.h>
#include <vtkMatrix4x4.h>
#include <vtkNew.h>
#include <vtkSmartPointer.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>

namespace
{
// Slicer's SliceToRAS rotations: columns are the screen's x (right), y (up)
// and the slice normal, in RAS.
void SliceAxes(qMRMLSliceView::Orientation orientation, double axes[3][3])
{
  static const double axial[3][3] = { { -1, 0, 0 }, { 0, 1, 0 }, { 0, 0, 1 } };
  static const double coronal[3][3] = { { -1, 0, 0 }, { 0, 0, 1 }, { 0, 1, 0 } };
  static const double sagittal[3][3] = { { 0, 0, 1 }, { -1, 0, 0 }, { 0, 1, 0 } };
  const double(*m)[3] = orientation == qMRMLSliceView::Axial ? axial :
    orientation == qMRMLSliceView::Coronal ? coronal : sagittal;
  for (int i = 0; i < 3; ++i)
  {
    for (int j = 0; j < 3; ++j)
    {
      axes[i][j] = m[i][j];
    }
  }
}
} // namespace

class qMRMLSliceViewPrivate
{
public:
  explicit qMRMLSliceViewPrivate(qMRMLSliceView* q) : Q(q) {}

  qMRMLSliceView* Q;
  vtkSmartPointer<vtkMRMLScalarVolumeNode> Volume;
  vtkSmartPointer<vtkMRMLSegmentationNode> Segmentation;
  qMRMLSliceView::Orientation Orientation = qMRMLSliceView::Axial;
  double Offset = 0.0;
  qMRMLObservations Observations{ &qMRMLSliceViewPrivate::OnModified, this };

  // The slice grid: pixel (c, r) centre is Origin + c*Spacing*x - r*Spacing*y + Offset*n.
  double Axes[3][3] = {};
  double Spacing = 1.0;
  double XMin = 0.0, YMax = 0.0;
  int Columns = 0, Rows = 0;
  QImage Image;

  static void OnModified(vtkObject*, unsigned long, void* clientData, void*)
  {
    auto* self = static_cast<qMRMLSliceViewPrivate*>(clientData);
    self->Render();
    self->Q->update();
  }

  void Observe()
  {
    this->Observations.RemoveAll();
    this->Observations.Observe(this->Volume, vtkCommand::ModifiedEvent);
    this->Observations.Observe(this->Segmentation, vtkCommand::ModifiedEvent);
    if (this->Volume)
    {
      this->Observations.Observe(this->Volume->GetDisplayNode(), vtkCommand::ModifiedEvent);
    }
  }

  bool HasVolume() const { return this->Volume && this->Volume->GetImageData(); }

  std::array<double, 3> PixelToRas(double c, double r) const
  {
    std::array<double, 3> ras{};
    const double x = this->XMin + c * this->Spacing;
    const double y = this->YMax - r * this->Spacing;
    for (int i = 0; i < 3; ++i)
    {
      ras[i] = x * this->Axes[i][0] + y * this->Axes[i][1] + this->Offset * this->Axes[i][2];
    }
    return ras;
  }

  // Extent of the volume along the slice axes: the projections of its RAS box corners.
  void Layout()
  {
    SliceAxes(this->Orientation, this->Axes);
    double bounds[6];
    this->Volume->GetRASBounds(bounds);
    double low[3] = { 1e300, 1e300, 1e300 }, high[3] = { -1e300, -1e300, -1e300 };
    for (int corner = 0; corner < 8; ++corner)
    {
      const double p[3] = { bounds[corner & 1], bounds[2 + ((corner >> 1) & 1)], bounds[4 + ((corner >> 2) & 1)] };
      for (int axis = 0; axis < 3; ++axis)
      {
        const double v = p[0] * this->Axes[0][axis] + p[1] * this->Axes[1][axis] + p[2] * this->Axes[2][axis];
        low[axis] = std::min(low[axis], v);
        high[axis] = std::max(high[axis], v);
      }
    }
    const double* spacing = this->Volume->GetSpacing();
    this->Spacing = std::min({ spacing[0], spacing[1], spacing[2] });
    this->XMin = low[0] + 0.5 * this->Spacing;
    this->YMax = high[1] - 0.5 * this->Spacing;
    this->Columns = std::max(1, static_cast<int>(std::floor((high[0] - low[0]) / this->Spacing)));
    this->Rows = std::max(1, static_cast<int>(std::floor((high[1] - low[1]) / this->Spacing)));
  }

  // Resamples an IJK image of the given geometry on the slice grid.
  vtkSmartPointer<vtkImageData> Reslice(vtkImageData* image, vtkMatrix4x4* rasToIjk, bool nearest) const
  {
    // Output coordinates are (column, row, 0) pixels; the axes map them to IJK.
    vtkNew<vtkMatrix4x4> pixelToRas;
    const std::array<double, 3> origin = this->PixelToRas(0, 0);
    for (int i = 0; i < 3; ++i)
    {
      pixelToRas->SetElement(i, 0, this->Axes[i][0] * this->Spacing);
      pixelToRas->SetElement(i, 1, -this->Axes[i][1] * this->Spacing);
      pixelToRas->SetElement(i, 2, this->Axes[i][2]);
      pixelToRas->SetElement(i, 3, origin[i]);
    }
    vtkNew<vtkMatrix4x4> pixelToIjk;
    vtkMatrix4x4::Multiply4x4(rasToIjk, pixelToRas, pixelToIjk);
    vtkNew<vtkImageReslice> reslice;
    reslice->SetInputData(image);
    reslice->SetResliceAxes(pixelToIjk);
    reslice->SetOutputOrigin(0, 0, 0);
    reslice->SetOutputSpacing(1, 1, 1);
    reslice->SetOutputExtent(0, this->Columns - 1, 0, this->Rows - 1, 0, 0);
    reslice->SetBackgroundLevel(nearest ? 0.0 : -1024.0);
    if (nearest)
    {
      reslice->SetInterpolationModeToNearestNeighbor();
    }
    else
    {
      reslice->SetInterpolationModeToLinear();
    }
    reslice->Update();
    vtkSmartPointer<vtkImageData> result = reslice->GetOutput();
    return result;
  }

  void Render()
  {
    if (!this->HasVolume())
    {
      this->Image = QImage();
      return;
    }
    this->Layout();
    vtkNew<vtkMatrix4x4> rasToIjk;
    this->Volume->GetRASToIJKMatrix(rasToIjk);
    vtkSmartPointer<vtkImageData> slice = this->Reslice(this->Volume->GetImageData(), rasToIjk, false);
    double window = 400.0, level = 40.0;
    if (auto* display = vtkMRMLScalarVolumeDisplayNode::SafeDownCast(this->Volume->GetDisplayNode()))
    {
      window = std::max(1e-6, display->GetWindow());
      level = display->GetLevel();
    }
    QImage image(this->Columns, this->Rows, QImage::Format_RGB32);
    for (int r = 0; r < this->Rows; ++r)
    {
      QRgb* line = reinterpret_cast<QRgb*>(image.scanLine(r));
      for (int c = 0; c < this->Columns; ++c)
      {
        const double v = slice->GetScalarComponentAsDouble(c, r, 0, 0);
        const int grey = static_cast<int>(std::clamp((v - (level - 0.5 * window)) / window, 0.0, 1.0) * 255.0 + 0.5);
        line[c] = qRgb(grey, grey, grey);
      }
    }
    if (this->Segmentation && this->Segmentation->GetLabelMap())
    {
      vtkNew<vtkMatrix4x4> labelRasToIjk;
      this->Segmentation->GetRASToIJKMatrix(labelRasToIjk);
      vtkSmartPointer<vtkImageData> labels = this->Reslice(this->Segmentation->GetLabelMap(), labelRasToIjk, true);
      std::map<int, QRgb> colours;
      for (int i = 0; i < this->Segmentation->GetNumberOfSegments(); ++i)
      {
        const auto* segment = this->Segmentation->GetNthSegment(i);
        colours[segment->LabelValue] = qRgb(static_cast<int>(segment->Color[0] * 255),
          static_cast<int>(segment->Color[1] * 255), static_cast<int>(segment->Color[2] * 255));
      }
      auto label = [&](int c, int r) {
        return (c < 0 || r < 0 || c >= this->Columns || r >= this->Rows) ?
          0 : static_cast<int>(labels->GetScalarComponentAsDouble(c, r, 0, 0));
      };
      // The outline: pixels of a segment with a 4-neighbour outside it.
      for (int r = 0; r < this->Rows; ++r)
      {
        QRgb* line = reinterpret_cast<QRgb*>(image.scanLine(r));
        for (int c = 0; c < this->Columns; ++c)
        {
          const int l = label(c, r);
          if (l == 0 || !colours.count(l))
          {
            continue;
          }
          if (label(c - 1, r) != l || label(c + 1, r) != l || label(c, r - 1) != l || label(c, r + 1) != l)
          {
            line[c] = colours[l];
          }
        }
      }
    }
    this->Image = image;
  }
};

qMRMLSliceView::qMRMLSliceView(QWidget* parent) : QWidget(parent), d(new qMRMLSliceViewPrivate(this))
{
  this->setMinimumSize(160, 160);
  this->setSizePolicy(QSizePolicy::Expanding, QSizePolicy::Expanding);
}

qMRMLSliceView::~qMRMLSliceView() = default;

vtkMRMLScalarVolumeNode* qMRMLSliceView::volumeNode() const
{
  return d->Volume;
}

vtkMRMLSegmentationNode* qMRMLSliceView::segmentationNode() const
{
  return d->Segmentation;
}

qMRMLSliceView::Orientation qMRMLSliceView::orientation() const
{
  return d->Orientation;
}

double qMRMLSliceView::sliceOffset() const
{
  return d->Offset;
}

void qMRMLSliceView::sliceOffsetRange(double& low, double& high) const
{
  low = high = 0.0;
  if (!d->HasVolume())
  {
    return;
  }
  double bounds[6], axes[3][3];
  d->Volume->GetRASBounds(bounds);
  SliceAxes(d->Orientation, axes);
  low = 1e300;
  high = -1e300;
  for (int corner = 0; corner < 8; ++corner)
  {
    const double p[3] = { bounds[corner & 1], bounds[2 + ((corner >> 1) & 1)], bounds[4 + ((corner >> 2) & 1)] };
    const double v = p[0] * axes[0][2] + p[1] * axes[1][2] + p[2] * axes[2][2];
    low = std::min(low, v);
    high = std::max(high, v);
  }
}

void qMRMLSliceView::setVolumeNode(vtkMRMLScalarVolumeNode* volume)
{
  d->Volume = volume;
  d->Observe();
  if (d->HasVolume())
  {
    double low, high;
    this->sliceOffsetRange(low, high);
    d->Offset = 0.5 * (low + high);
  }
  d->Render();
  this->update();
  emit this->sliceChanged();
}

void qMRMLSliceView::setSegmentationNode(vtkMRMLSegmentationNode* segmentation)
{
  d->Segmentation = segmentation;
  d->Observe();
  d->Render();
  this->update();
}

void qMRMLSliceView::setOrientation(Orientation orientation)
{
  d->Orientation = orientation;
  double low, high;
  this->sliceOffsetRange(low, high);
  d->Offset = std::clamp(d->Offset, low, high);
  d->Render();
  this->update();
  emit this->sliceChanged();
}

void qMRMLSliceView::setSliceOffset(double offset)
{
  double low, high;
  this->sliceOffsetRange(low, high);
  d->Offset = std::clamp(offset, low, high);
  d->Render();
  this->update();
  emit this->sliceChanged();
}

void qMRMLSliceView::setSliceThrough(double r, double a, double s)
{
  double axes[3][3];
  SliceAxes(d->Orientation, axes);
  this->setSliceOffset(r * axes[0][2] + a * axes[1][2] + s * axes[2][2]);
}

QImage qMRMLSliceView::sliceImage() const
{
  return d->Image;
}

std::array<double, 3> qMRMLSliceView::pixelToRas(double column, double row) const
{
  return d->PixelToRas(column, row);
}

std::array<double, 2> qMRMLSliceView::rasToPixel(const std::array<double, 3>& ras) const
{
  const double x = ras[0] * d->Axes[0][0] + ras[1] * d->Axes[1][0] + ras[2] * d->Axes[2][0];
  const double y = ras[0] * d->Axes[0][1] + ras[1] * d->Axes[1][1] + ras[2] * d->Axes[2][1];
  return { (x - d->XMin) / d->Spacing, (d->YMax - y) / d->Spacing };
}

QRectF qMRMLSliceView::imageRect() const
{
  if (d->Image.isNull())
  {
    return QRectF();
  }
  // Square pixels, the whole slice in view, centred.
  const double scale = std::min(static_cast<double>(this->width()) / d->Image.width(),
    static_cast<double>(this->height()) / d->Image.height());
  const QSizeF size(d->Image.width() * scale, d->Image.height() * scale);
  return QRectF(QPointF((this->width() - size.width()) / 2, (this->height() - size.height()) / 2), size);
}

bool qMRMLSliceView::widgetToRas(const QPointF& point, std::array<double, 3>& ras) const
{
  const QRectF target = this->imageRect();
  if (target.isNull() || !target.contains(point))
  {
    return false;
  }
  const double scale = target.width() / d->Image.width();
  ras = d->PixelToRas((point.x() - target.left()) / scale - 0.5, (point.y() - target.top()) / scale - 0.5);
  return true;
}

QPointF qMRMLSliceView::rasToWidget(const std::array<double, 3>& ras) const
{
  const QRectF target = this->imageRect();
  if (target.isNull())
  {
    return QPointF(std::nan(""), std::nan(""));
  }
  const double scale = target.width() / d->Image.width();
  const std::array<double, 2> pixel = this->rasToPixel(ras);
  return QPointF(target.left() + (pixel[0] + 0.5) * scale, target.top() + (pixel[1] + 0.5) * scale);
}

void qMRMLSliceView::paintEvent(QPaintEvent*)
{
  QPainter painter(this);
  painter.fillRect(this->rect(), Qt::black);
  if (d->Image.isNull())
  {
    painter.setPen(Qt::gray);
    painter.drawText(this->rect(), Qt::AlignCenter, tr("No volume"));
    return;
  }
  const QRectF target = this->imageRect();
  painter.setRenderHint(QPainter::SmoothPixmapTransform, false);
  painter.drawImage(target, d->Image);
  painter.setPen(Qt::yellow);
  static const char* names[3] = { "Axial", "Coronal", "Sagittal" };
  painter.drawText(QPointF(6, 16), tr("%1  %2 mm").arg(names[d->Orientation]).arg(d->Offset, 0, 'f', 1));
}

void qMRMLSliceView::mousePressEvent(QMouseEvent* event)
{
  std::array<double, 3> ras;
  if (event->button() == Qt::LeftButton && this->widgetToRas(event->pos(), ras))
  {
    emit this->positionClicked(ras[0], ras[1], ras[2]);
  }
}

void qMRMLSliceView::wheelEvent(QWheelEvent* event)
{
  // One voxel per wheel step.
  const double steps = event->angleDelta().y() / 120.0;
  this->setSliceOffset(d->Offset + steps * d->Spacing);
}
