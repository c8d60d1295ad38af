#include "vtkMRMLPointCloudNode.h"

#include "vtkMRMLModelFileFormats.h"

#include <vtkCellArray.h>
#include <vtkDoubleArray.h>
#include <vtkNew.h>
#include <vtkObjectFactory.h>
#include <vtkPointData.h>
#include <vtkPoints.h>
#include <vtkPolyData.h>
#include <vtkUnsignedCharArray.h>

#include <limits>
#include <vector>

vtkStandardNewMacro(vtkMRMLPointCloudNode);

vtkMRMLNode* vtkMRMLPointCloudNode::CreateNodeInstance()
{
  return vtkMRMLPointCloudNode::New();
}

vtkPolyData* vtkMRMLPointCloudNode::GetOrCreatePolyData()
{
  if (!this->PolyData)
  {
    vtkNew<vtkPolyData> polyData;
    vtkNew<vtkPoints> points;
    points->SetDataTypeToDouble();
    polyData->SetPoints(points);
    vtkNew<vtkCellArray> verts;
    polyData->SetVerts(verts);
    this->SetAndObservePolyData(polyData);
  }
  if (!this->PolyData->GetPoints())
  {
    vtkNew<vtkPoints> points;
    points->SetDataTypeToDouble();
    this->PolyData->SetPoints(points);
  }
  if (!this->PolyData->GetVerts())
  {
    vtkNew<vtkCellArray> verts;
    this->PolyData->SetVerts(verts);
  }
  return this->PolyData;
}

void vtkMRMLPointCloudNode::SetPoints(vtkPoints* points)
{
  vtkNew<vtkPolyData> polyData;
  vtkNew<vtkPoints> copy;
  copy->SetDataTypeToDouble();
  if (points)
  {
    copy->DeepCopy(points);
  }
  polyData->SetPoints(copy);
  vtkSmartPointer<vtkPolyData> cloud = mrmlmodelio::ToPointCloud(polyData);
  this->SetAndObservePolyData(cloud);
}

vtkPoints* vtkMRMLPointCloudNode::GetPoints() const
{
  return this->PolyData ? this->PolyData->GetPoints() : nullptr;
}

vtkIdType vtkMRMLPointCloudNode::AddPoint(double x, double y, double z, double timestamp)
{
  int wasModifying = this->StartModify();
  vtkPolyData* polyData = this->GetOrCreatePolyData();
  vtkIdType previous = polyData->GetNumberOfPoints();
  vtkPointData* pointData = polyData->GetPointData();
  vtkDataArray* existing = pointData->GetArray(GetTimestampArrayName());
  if (existing && !vtkDoubleArray::SafeDownCast(existing) && existing->GetNumberOfComponents() == 1)
  {
    // Times from elsewhere may be float: keep one array, in double.
    vtkNew<vtkDoubleArray> converted;
    converted->DeepCopy(existing);
    converted->SetName(GetTimestampArrayName());
    pointData->RemoveArray(GetTimestampArrayName());
    pointData->AddArray(converted);
  }
  vtkDoubleArray* timestamps = this->GetTimestamps();
  if (!timestamps)
  {
    vtkNew<vtkDoubleArray> created;
    created->SetName(GetTimestampArrayName());
    created->SetNumberOfTuples(previous);
    created->FillValue(0.0);
    pointData->AddArray(created);
    timestamps = created;
  }
  vtkIdType id = polyData->GetPoints()->InsertNextPoint(x, y, z);
  polyData->GetVerts()->InsertNextCell(1, &id);
  timestamps->InsertNextValue(timestamp);
  for (int a = 0; a < pointData->GetNumberOfArrays(); ++a)
  {
    vtkDataArray* array = pointData->GetArray(a);
    if (array && array != timestamps && array->GetNumberOfTuples() == previous)
    {
      std::vector<double> zero(static_cast<size_t>(array->GetNumberOfComponents()), 0.0);
      array->InsertNextTuple(zero.data());
    }
  }
  // The cell map would be stale after the vertex array grew.
  polyData->DeleteCells();
  polyData->GetPoints()->Modified();
  polyData->Modified();
  this->EndModify(wasModifying);
  return id;
}

bool vtkMRMLPointCloudNode::GetPoint(vtkIdType index, double point[3]) const
{
  if (index < 0 || index >= this->GetNumberOfPoints())
  {
    return false;
  }
  this->PolyData->GetPoint(index, point);
  return true;
}

void vtkMRMLPointCloudNode::RemoveAllPoints()
{
  this->SetPoints(nullptr);
}

vtkDataArray* vtkMRMLPointCloudNode::GetNormals() const
{
  return this->PolyData ? this->PolyData->GetPointData()->GetNormals() : nullptr;
}

bool vtkMRMLPointCloudNode::SetNormals(vtkDataArray* normals)
{
  if (!this->PolyData || !normals || normals->GetNumberOfComponents() != 3 ||
    normals->GetNumberOfTuples() != this->GetNumberOfPoints())
  {
    vtkErrorMacro("SetNormals: need 3 components and one tuple per point (" << this->GetNumberOfPoints() << ")");
    return false;
  }
  vtkSmartPointer<vtkDataArray> copy = vtk::TakeSmartPointer(normals->NewInstance());
  copy->DeepCopy(normals);
  copy->SetName("Normals");
  this->PolyData->GetPointData()->SetNormals(copy);
  this->PolyData->Modified();
  return true;
}

vtkUnsignedCharArray* vtkMRMLPointCloudNode::GetColors() const
{
  return this->PolyData ? mrmlmodelio::FindColorArray(this->PolyData) : nullptr;
}

bool vtkMRMLPointCloudNode::SetColors(vtkUnsignedCharArray* colors)
{
  if (!this->PolyData || !colors || colors->GetNumberOfComponents() != 3 ||
    colors->GetNumberOfTuples() != this->GetNumberOfPoints())
  {
    vtkErrorMacro("SetColors: need 3 components (RGB) and one tuple per point (" << this->GetNumberOfPoints() << ")");
    return false;
  }
  vtkNew<vtkUnsignedCharArray> copy;
  copy->DeepCopy(colors);
  copy->SetName(GetColorArrayName());
  this->PolyData->GetPointData()->SetScalars(copy);
  this->PolyData->Modified();
  return true;
}

vtkDoubleArray* vtkMRMLPointCloudNode::GetTimestamps() const
{
  if (!this->PolyData)
  {
    return nullptr;
  }
  auto* t = vtkDoubleArray::SafeDownCast(this->PolyData->GetPointData()->GetArray(GetTimestampArrayName()));
  return (t && t->GetNumberOfComponents() == 1) ? t : nullptr;
}

bool vtkMRMLPointCloudNode::SetTimestamps(vtkDoubleArray* timestamps)
{
  if (!this->PolyData || !timestamps || timestamps->GetNumberOfComponents() != 1 ||
    timestamps->GetNumberOfTuples() != this->GetNumberOfPoints())
  {
    vtkErrorMacro("SetTimestamps: need one value per point (" << this->GetNumberOfPoints() << ")");
    return false;
  }
  vtkNew<vtkDoubleArray> copy;
  copy->DeepCopy(timestamps);
  copy->SetName(GetTimestampArrayName());
  this->PolyData->GetPointData()->RemoveArray(GetTimestampArrayName());
  this->PolyData->GetPointData()->AddArray(copy);
  this->PolyData->Modified();
  return true;
}

double vtkMRMLPointCloudNode::GetTimestamp(vtkIdType index) const
{
  vtkDoubleArray* t = this->GetTimestamps();
  if (!t || index < 0 || index >= t->GetNumberOfTuples())
  {
    return std::numeric_limits<double>::quiet_NaN();
  }
  return t->GetValue(index);
}

void vtkMRMLPointCloudNode::PrintSelf(ostream& os, vtkIndent indent)
{
  this->Superclass::PrintSelf(os, indent);
  os << indent << "HasNormals: " << (this->GetNormals() != nullptr) << "\n";
  os << indent << "HasColors: " << (this->GetColors() != nullptr) << "\n";
  os << indent << "HasTimestamps: " << (this->GetTimestamps() != nullptr) << "\n";
}
