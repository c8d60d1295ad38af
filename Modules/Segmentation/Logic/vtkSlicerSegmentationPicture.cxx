#include "vtkSlicerSegmentationPicture.h"

#include "OffScreenPicture.h"

#include "vtkMRMLDisplayNode.h"
#include "vtkMRMLMarkupsFiducialNode.h"
#include "vtkMRMLModelNode.h"
#include "vtkMRMLScalarVolumeNode.h"

#include <vtkActor.h>
#include <vtkCamera.h>
#include <vtkDataArray.h>
#include <vtkGlyph3DMapper.h>
#include <vtkImageActor.h>
#include <vtkImageData.h>
#include <vtkImageMapper3D.h>
#include <vtkImageProperty.h>
#include <vtkMatrix4x4.h>
#include <vtkNew.h>
#include <vtkPointData.h>
#include <vtkPoints.h>
#include <vtkPolyData.h>
#include <vtkPolyDataMapper.h>
#include <vtkProperty.h>
#include <vtkRenderWindow.h>
#include <vtkRenderer.h>
#include <vtkSphereSource.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace lapnav::segmentation
{
void WriteSegmentationPicture(vtkMRMLScalarVolumeNode* ct, const std::vector<vtkMRMLModelNode*>& models,
  vtkMRMLMarkupsFiducialNode* targets, const std::string& pngPath, const SegmentationPictureOptions& options)
{
  if (!ct || !ct->GetImageData())
    throw std::invalid_argument("WriteSegmentationPicture: no CT volume");
  if (models.empty())
    throw std::invalid_argument("WriteSegmentationPicture: no model to draw");

  // The models' common centre picks the slice.
  double lo[3] = { 1e300, 1e300, 1e300 }, hi[3] = { -1e300, -1e300, -1e300 };
  for (vtkMRMLModelNode* m : models)
  {
    double b[6];
    if (!m || !m->GetRASBounds(b))
      continue;
    for (int a = 0; a < 3; ++a)
    {
      lo[a] = std::min(lo[a], b[2 * a]);
      hi[a] = std::max(hi[a], b[2 * a + 1]);
    }
  }
  if (lo[0] > hi[0])
    throw std::invalid_argument("WriteSegmentationPicture: the models are empty");
  const double centre[3] = { 0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1]), 0.5 * (lo[2] + hi[2]) };

  vtkNew<vtkMatrix4x4> ijkToRas, rasToIjk;
  ct->GetIJKToRASMatrix(ijkToRas);
  ct->GetRASToIJKMatrix(rasToIjk);
  const double c[4] = { centre[0], centre[1], centre[2], 1.0 };
  double ijk[4];
  rasToIjk->MultiplyPoint(c, ijk);
  // The grid axis closest to superior is the slicing axis.
  int axis = 2;
  double best = 0.0;
  for (int a = 0; a < 3; ++a)
  {
    const double s = std::abs(ijkToRas->GetElement(2, a)) /
      std::sqrt(std::pow(ijkToRas->GetElement(0, a), 2) + std::pow(ijkToRas->GetElement(1, a), 2) + std::pow(ijkToRas->GetElement(2, a), 2));
    if (s > best)
    {
      best = s;
      axis = a;
    }
  }
  int dims[3];
  ct->GetImageData()->GetDimensions(dims);
  const int slice = std::clamp(static_cast<int>(std::lround(ijk[axis])), 0, dims[axis] - 1);

  auto window = lapnav::pictures::NewOffScreenWindow(options.Width, options.Height);
  vtkRenderer* renderer = lapnav::pictures::FirstRenderer(window);
  renderer->SetBackground(0.1, 0.1, 0.12);

  int extent[6] = { 0, dims[0] - 1, 0, dims[1] - 1, 0, dims[2] - 1 };
  extent[2 * axis] = extent[2 * axis + 1] = slice;
  // The slice in grey (window/level), on the CT's IJK grid (origin 0, spacing 1).
  vtkNew<vtkImageData> grey;
  grey->SetExtent(extent);
  grey->AllocateScalars(VTK_UNSIGNED_CHAR, 1);
  vtkDataArray* hu = ct->GetImageData()->GetPointData()->GetScalars();
  const double low = options.LevelHu - 0.5 * options.WindowHu;
  for (int k = extent[4]; k <= extent[5]; ++k)
    for (int j = extent[2]; j <= extent[3]; ++j)
      for (int i = extent[0]; i <= extent[1]; ++i)
      {
        const double v = hu->GetComponent((static_cast<vtkIdType>(k) * dims[1] + j) * dims[0] + i, 0);
        *static_cast<unsigned char*>(grey->GetScalarPointer(i, j, k)) =
          static_cast<unsigned char>(std::clamp((v - low) / options.WindowHu * 255.0, 0.0, 255.0));
      }
  vtkNew<vtkImageActor> image;
  image->GetMapper()->SetInputData(grey);
  // The image's own grid is IJK (origin 0, spacing 1): the actor places it in RAS.
  image->SetUserMatrix(ijkToRas);
  image->GetProperty()->SetInterpolationTypeToLinear();
  image->GetProperty()->SetOpacity(0.8); // the targets below the slice show through
  renderer->AddActor(image);

  for (vtkMRMLModelNode* m : models)
  {
    if (!m || !m->GetPolyData())
      continue;
    vtkNew<vtkPolyDataMapper> mapper;
    mapper->SetInputData(m->GetPolyData());
    mapper->ScalarVisibilityOff();
    vtkNew<vtkActor> actor;
    actor->SetMapper(mapper);
    double colour[3] = { 0.9, 0.5, 0.4 };
    if (vtkMRMLDisplayNode* display = m->GetDisplayNode())
      display->GetColor(colour);
    actor->GetProperty()->SetColor(colour);
    actor->GetProperty()->SetOpacity(options.ModelOpacity);
    actor->GetProperty()->SetSpecular(0.2);
    renderer->AddActor(actor);
  }
  if (targets && targets->GetNumberOfControlPoints() > 0)
  {
    vtkNew<vtkPoints> points;
    for (int n = 0; n < targets->GetNumberOfControlPoints(); ++n)
    {
      double p[3];
      targets->GetNthControlPointPositionWorld(n, p);
      points->InsertNextPoint(p);
    }
    vtkNew<vtkPolyData> cloud;
    cloud->SetPoints(points);
    vtkNew<vtkSphereSource> sphere;
    sphere->SetRadius(3.0);
    sphere->SetThetaResolution(24);
    sphere->SetPhiResolution(16);
    vtkNew<vtkGlyph3DMapper> glyphs;
    glyphs->SetInputData(cloud);
    glyphs->SetSourceConnection(sphere->GetOutputPort());
    glyphs->ScalarVisibilityOff();
    vtkNew<vtkActor> actor;
    actor->SetMapper(glyphs);
    actor->GetProperty()->SetColor(0.1, 0.9, 0.2);
    renderer->AddActor(actor);
  }

  // From anterior, superior and a little to the patient's left, superior up.
  vtkCamera* camera = renderer->GetActiveCamera();
  camera->SetFocalPoint(centre);
  camera->SetPosition(centre[0] + 120.0, centre[1] + 420.0, centre[2] + 330.0);
  camera->SetViewUp(0.0, -0.5, 1.0);
  renderer->ResetCamera(lo[0] - 40.0, hi[0] + 40.0, lo[1] - 40.0, hi[1] + 40.0, lo[2] - 20.0, hi[2] + 20.0);
  camera->Zoom(1.3);
  lapnav::pictures::WritePng(window, pngPath);
}
} // namespace lapnav::segmentation
