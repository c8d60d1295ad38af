#include "RegistrationVtk.h"

#include <vtkCellArray.h>
#include <vtkDataArray.h>
#include <vtkIdList.h>
#include <vtkMatrix4x4.h>
#include <vtkNew.h>
#include <vtkPointData.h>
#include <vtkPoints.h>
#include <vtkPolyData.h>

#include <stdexcept>

namespace lapnav::registration
{

Points PointsFromPolyData(vtkPolyData* polyData)
{
  if (!polyData)
  {
    throw std::invalid_argument("PointsFromPolyData: the poly data is null");
  }
  Points points(static_cast<size_t>(polyData->GetNumberOfPoints()));
  for (vtkIdType i = 0; i < polyData->GetNumberOfPoints(); ++i)
  {
    polyData->GetPoint(i, points[i].data());
  }
  RequireFinite(points, "PointsFromPolyData");
  return points;
}

Surface SurfaceFromPolyData(vtkPolyData* polyData)
{
  Surface surface;
  surface.points = PointsFromPolyData(polyData);
  const vtkIdType count = polyData->GetNumberOfPoints();
  auto valid = [count](vtkIdType id) { return id >= 0 && id < count; };
  vtkNew<vtkIdList> ids;
  if (vtkCellArray* polys = polyData->GetPolys())
  {
    for (vtkIdType cell = 0; cell < polys->GetNumberOfCells(); ++cell)
    {
      polys->GetCellAtId(cell, ids);
      for (vtkIdType k = 1; k + 1 < ids->GetNumberOfIds(); ++k)
      {
        const vtkIdType a = ids->GetId(0), b = ids->GetId(k), c = ids->GetId(k + 1);
        if (valid(a) && valid(b) && valid(c))
        {
          surface.triangles.push_back({ static_cast<int>(a), static_cast<int>(b), static_cast<int>(c) });
        }
      }
    }
  }
  if (vtkCellArray* strips = polyData->GetStrips())
  {
    for (vtkIdType cell = 0; cell < strips->GetNumberOfCells(); ++cell)
    {
      strips->GetCellAtId(cell, ids);
      for (vtkIdType k = 0; k + 2 < ids->GetNumberOfIds(); ++k)
      {
        // Every other triangle of a strip runs the other way round: swap to keep one orientation.
        vtkIdType a = ids->GetId(k), b = ids->GetId(k + 1), c = ids->GetId(k + 2);
        if (k % 2 == 1)
        {
          std::swap(a, b);
        }
        if (valid(a) && valid(b) && valid(c))
        {
          surface.triangles.push_back({ static_cast<int>(a), static_cast<int>(b), static_cast<int>(c) });
        }
      }
    }
  }
  vtkDataArray* normals = polyData->GetPointData() ? polyData->GetPointData()->GetNormals() : nullptr;
  if (normals && normals->GetNumberOfComponents() == 3 && normals->GetNumberOfTuples() == count)
  {
    surface.normals.resize(static_cast<size_t>(count));
    for (vtkIdType i = 0; i < count; ++i)
    {
      normals->GetTuple(i, surface.normals[i].data());
      const double length = surface.normals[i].norm();
      if (length > 0.0 && std::isfinite(length))
      {
        surface.normals[i] /= length;
      }
    }
  }
  return surface;
}

void ToVtkMatrix(const Eigen::Matrix4d& transform, vtkMatrix4x4* matrix)
{
  for (int r = 0; r < 4; ++r)
  {
    for (int c = 0; c < 4; ++c)
    {
      matrix->SetElement(r, c, transform(r, c));
    }
  }
}

Eigen::Matrix4d FromVtkMatrix(vtkMatrix4x4* matrix)
{
  Eigen::Matrix4d transform;
  for (int r = 0; r < 4; ++r)
  {
    for (int c = 0; c < 4; ++c)
    {
      transform(r, c) = matrix->GetElement(r, c);
    }
  }
  return transform;
}

} // namespace lapnav::registration
