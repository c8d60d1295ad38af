#include "LabelMapSurface.h"

#include <vtkCellArray.h>
#include <vtkDataArray.h>
#include <vtkDecimatePro.h>
#include <vtkDiscreteFlyingEdges3D.h>
#include <vtkIdList.h>
#include <vtkImageData.h>
#include <vtkNew.h>
#include <vtkPointData.h>
#include <vtkPoints.h>
#include <vtkPolyData.h>
#include <vtkPolyDataNormals.h>
#include <vtkReverseSense.h>
#include <vtkTriangleFilter.h>
#include <vtkWindowedSincPolyDataFilter.h>

#include <Eigen/Geometry>
#include <Eigen/LU>

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace lapnav::segmentation
{
namespace
{
vtkDataArray* LabelScalars(vtkImageData* labelMap, const std::string& what)
{
  if (!labelMap || !labelMap->GetPointData() || !labelMap->GetPointData()->GetScalars())
    throw std::invalid_argument(what + ": no label map image");
  vtkDataArray* scalars = labelMap->GetPointData()->GetScalars();
  if (scalars->GetNumberOfComponents() != 1)
    throw std::invalid_argument(what + ": the label map has " + std::to_string(scalars->GetNumberOfComponents()) + " components per voxel, not 1");
  return scalars;
}
} // namespace

std::map<int, long long> LabelVoxelCounts(vtkImageData* labelMap)
{
  vtkDataArray* scalars = LabelScalars(labelMap, "LabelVoxelCounts");
  std::map<int, long long> counts;
  const vtkIdType n = scalars->GetNumberOfTuples();
  for (vtkIdType v = 0; v < n; ++v)
  {
    const double value = scalars->GetComponent(v, 0);
    if (value != 0.0)
      ++counts[static_cast<int>(std::lround(value))];
  }
  return counts;
}

double EnclosedVolume(vtkPolyData* surface)
{
  if (!surface || !surface->GetPoints())
    return 0.0;
  double volume = 0.0;
  vtkCellArray* polys = surface->GetPolys();
  vtkNew<vtkIdList> ids;
  double a[3], b[3], c[3];
  for (polys->InitTraversal(); polys->GetNextCell(ids);)
  {
    if (ids->GetNumberOfIds() < 3)
      continue;
    surface->GetPoint(ids->GetId(0), a);
    for (vtkIdType t = 1; t + 1 < ids->GetNumberOfIds(); ++t)
    {
      surface->GetPoint(ids->GetId(t), b);
      surface->GetPoint(ids->GetId(t + 1), c);
      volume += (a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0]) + a[2] * (b[0] * c[1] - b[1] * c[0])) / 6.0;
    }
  }
  return volume;
}

vtkSmartPointer<vtkPolyData> LabelMapToClosedSurface(vtkImageData* labelMap, const Eigen::Matrix4d& ijkToRas,
  int labelValue, const ClosedSurfaceOptions& options)
{
  const std::string what = "LabelMapToClosedSurface";
  vtkDataArray* scalars = LabelScalars(labelMap, what);
  if (!ijkToRas.allFinite() || !(std::abs(ijkToRas.topLeftCorner<3, 3>().determinant()) > 1e-12))
    throw std::invalid_argument(what + ": the IJK-to-RAS matrix is singular or not finite");
  if (!(options.SmoothingFactor >= 0.0 && options.SmoothingFactor <= 1.0))
    throw std::invalid_argument(what + ": the smoothing factor must be in [0, 1], not " + std::to_string(options.SmoothingFactor));
  if (!(options.DecimationFactor >= 0.0 && options.DecimationFactor < 1.0))
    throw std::invalid_argument(what + ": the decimation factor must be in [0, 1), not " + std::to_string(options.DecimationFactor));
  if (labelValue == 0)
    throw std::invalid_argument(what + ": label 0 is the background");

  int dims[3];
  labelMap->GetDimensions(dims);
  int lo[3] = { dims[0], dims[1], dims[2] }, hi[3] = { -1, -1, -1 };
  for (int k = 0; k < dims[2]; ++k)
    for (int j = 0; j < dims[1]; ++j)
      for (int i = 0; i < dims[0]; ++i)
        if (scalars->GetComponent((static_cast<vtkIdType>(k) * dims[1] + j) * dims[0] + i, 0) == labelValue)
        {
          const int ijk[3] = { i, j, k };
          for (int a = 0; a < 3; ++a)
          {
            lo[a] = std::min(lo[a], ijk[a]);
            hi[a] = std::max(hi[a], ijk[a]);
          }
        }
  if (hi[0] < 0)
    throw std::invalid_argument(what + ": empty label " + std::to_string(labelValue) + ": no voxel has this value");

  // A binary block with one voxel of background around it, so the surface closes.
  vtkNew<vtkImageData> block;
  block->SetDimensions(hi[0] - lo[0] + 3, hi[1] - lo[1] + 3, hi[2] - lo[2] + 3);
  block->SetOrigin(lo[0] - 1, lo[1] - 1, lo[2] - 1);
  block->AllocateScalars(VTK_UNSIGNED_CHAR, 1);
  auto* bits = static_cast<unsigned char*>(block->GetScalarPointer());
  int bdims[3];
  block->GetDimensions(bdims);
  for (int k = 0; k < bdims[2]; ++k)
    for (int j = 0; j < bdims[1]; ++j)
      for (int i = 0; i < bdims[0]; ++i)
      {
        const int si = i + lo[0] - 1, sj = j + lo[1] - 1, sk = k + lo[2] - 1;
        const bool in = si >= 0 && sj >= 0 && sk >= 0 && si < dims[0] && sj < dims[1] && sk < dims[2] &&
          scalars->GetComponent((static_cast<vtkIdType>(sk) * dims[1] + sj) * dims[0] + si, 0) == labelValue;
        bits[(static_cast<vtkIdType>(k) * bdims[1] + j) * bdims[0] + i] = in ? 1 : 0;
      }

  vtkNew<vtkDiscreteFlyingEdges3D> contour;
  contour->SetInputData(block);
  contour->SetValue(0, 1);
  contour->ComputeGradientsOff();
  contour->ComputeNormalsOff();
  contour->ComputeScalarsOff();
  contour->Update();

  // To RAS before smoothing, so that anisotropic voxels smooth in mm (as Slicer,
  // whose label maps carry their spacing).
  auto surface = vtkSmartPointer<vtkPolyData>::New();
  surface->DeepCopy(contour->GetOutput());
  vtkPoints* points = surface->GetPoints();
  for (vtkIdType p = 0; p < points->GetNumberOfPoints(); ++p)
  {
    double x[3];
    points->GetPoint(p, x);
    const Eigen::Vector3d ras = ijkToRas.topLeftCorner<3, 3>() * Eigen::Vector3d(x[0], x[1], x[2]) + ijkToRas.topRightCorner<3, 1>();
    points->SetPoint(p, ras.data());
  }
  surface->GetPointData()->Initialize();

  if (options.SmoothingFactor > 0.0)
  {
    vtkNew<vtkWindowedSincPolyDataFilter> smoother;
    smoother->SetInputData(surface);
    smoother->SetNumberOfIterations(static_cast<int>(20 + options.SmoothingFactor * 40));
    smoother->SetPassBand(std::pow(10.0, -4.0 * options.SmoothingFactor));
    smoother->BoundarySmoothingOff();
    smoother->FeatureEdgeSmoothingOff();
    smoother->NonManifoldSmoothingOn();
    smoother->NormalizeCoordinatesOn();
    smoother->Update();
    surface = smoother->GetOutput();
  }
  if (options.DecimationFactor > 0.0)
  {
    vtkNew<vtkTriangleFilter> triangles;
    triangles->SetInputData(surface);
    vtkNew<vtkDecimatePro> decimate;
    decimate->SetInputConnection(triangles->GetOutputPort());
    decimate->SetTargetReduction(options.DecimationFactor);
    decimate->PreserveTopologyOn();
    decimate->SplittingOff();
    decimate->BoundaryVertexDeletionOff();
    decimate->Update();
    surface = decimate->GetOutput();
  }
  long long labelVoxels = 0;
  for (int k = lo[2]; k <= hi[2]; ++k)
    for (int j = lo[1]; j <= hi[1]; ++j)
      for (int i = lo[0]; i <= hi[0]; ++i)
        labelVoxels += scalars->GetComponent((static_cast<vtkIdType>(k) * dims[1] + j) * dims[0] + i, 0) == labelValue;
  const double labelVolume = labelVoxels * std::abs(ijkToRas.topLeftCorner<3, 3>().determinant());
  if (options.PreserveVolume && options.SmoothingFactor > 0.0)
  {
    // Newton on the offset d along the unit point normals (dV/dd = area),
    // each step at most half the finest voxel size and halved while it does
    // not bring the volume closer: a thin shape's normals turn over otherwise.
    const double maximumStep = 0.5 * std::min({ ijkToRas.block<3, 1>(0, 0).norm(), ijkToRas.block<3, 1>(0, 1).norm(),
                                     ijkToRas.block<3, 1>(0, 2).norm() });
    double error = std::abs(std::abs(EnclosedVolume(surface)) - labelVolume);
    double damping = 1.0;
    for (int iteration = 0; iteration < 40 && error > 1e-3 * labelVolume && damping > 1.0 / 64.0; ++iteration)
    {
      const double signedVolume = EnclosedVolume(surface);
      // The triangles' own order defines the normals; inward ones flip the offset.
      const double outward = signedVolume >= 0.0 ? 1.0 : -1.0;
      vtkNew<vtkPolyDataNormals> normals;
      normals->SetInputData(surface);
      normals->ComputePointNormalsOn();
      normals->ComputeCellNormalsOff();
      normals->SplittingOff();
      normals->ConsistencyOff();
      normals->AutoOrientNormalsOff();
      normals->Update();
      vtkPolyData* withNormals = normals->GetOutput();
      double area = 0.0;
      vtkNew<vtkIdList> ids;
      vtkCellArray* polys = withNormals->GetPolys();
      for (polys->InitTraversal(); polys->GetNextCell(ids);)
      {
        double a[3], b[3], c[3];
        withNormals->GetPoint(ids->GetId(0), a);
        for (vtkIdType t = 1; t + 1 < ids->GetNumberOfIds(); ++t)
        {
          withNormals->GetPoint(ids->GetId(t), b);
          withNormals->GetPoint(ids->GetId(t + 1), c);
          const Eigen::Vector3d u(b[0] - a[0], b[1] - a[1], b[2] - a[2]), v(c[0] - a[0], c[1] - a[1], c[2] - a[2]);
          area += 0.5 * u.cross(v).norm();
        }
      }
      vtkDataArray* n = withNormals->GetPointData()->GetNormals();
      if (!(area > 0.0) || !n)
        break;
      const double offset = damping *
        std::clamp(outward * (labelVolume - std::abs(signedVolume)) / area, -maximumStep, maximumStep);
      auto candidate = vtkSmartPointer<vtkPolyData>::New();
      candidate->DeepCopy(withNormals);
      vtkPoints* moved = candidate->GetPoints();
      for (vtkIdType p = 0; p < moved->GetNumberOfPoints(); ++p)
      {
        double x[3], d[3];
        moved->GetPoint(p, x);
        n->GetTuple(p, d);
        for (int a = 0; a < 3; ++a)
          x[a] += offset * d[a];
        moved->SetPoint(p, x);
      }
      candidate->GetPointData()->Initialize();
      const double candidateError = std::abs(std::abs(EnclosedVolume(candidate)) - labelVolume);
      if (candidateError < error)
      {
        surface = candidate;
        error = candidateError;
        damping = 1.0;
      }
      else
      {
        damping *= 0.5;
      }
    }
  }
  // One rule for every grid handedness: triangles face outwards.
  if (EnclosedVolume(surface) < 0.0)
  {
    vtkNew<vtkReverseSense> reverse;
    reverse->SetInputData(surface);
    reverse->ReverseCellsOn();
    reverse->ReverseNormalsOff();
    reverse->Update();
    surface = reverse->GetOutput();
  }
  if (options.ComputeNormals)
  {
    vtkNew<vtkPolyDataNormals> normals;
    normals->SetInputData(surface);
    normals->ComputePointNormalsOn();
    normals->ComputeCellNormalsOff();
    normals->SplittingOff();
    normals->ConsistencyOn();
    normals->AutoOrientNormalsOff();
    normals->Update();
    surface = normals->GetOutput();
  }
  auto result = vtkSmartPointer<vtkPolyData>::New();
  result->ShallowCopy(surface);
  return result;
}

} // namespace lapnav::segmentation
