#include "vtkMRMLPointCloudStorageNode.h"

#include "vtkMRMLModelFileFormats.h"
#include "vtkMRMLPointCloudNode.h"

#include <vtkDataArray.h>
#include <vtkDoubleArray.h>
#include <vtkNew.h>
#include <vtkObjectFactory.h>
#include <vtkPointData.h>
#include <vtkPolyData.h>

#include <stdexcept>

vtkStandardNewMacro(vtkMRMLPointCloudStorageNode);

vtkMRMLNode* vtkMRMLPointCloudStorageNode::CreateNodeInstance()
{
  return vtkMRMLPointCloudStorageNode::New();
}

bool vtkMRMLPointCloudStorageNode::CanReadInReferenceNode(vtkMRMLNode* node)
{
  return node && node->IsA("vtkMRMLPointCloudNode");
}

std::vector<std::string> vtkMRMLPointCloudStorageNode::GetSupportedReadFileExtensions() const
{
  return { ".vtp", ".ply", ".xyz", ".txt" };
}

std::vector<std::string> vtkMRMLPointCloudStorageNode::GetSupportedWriteFileExtensions() const
{
  return { ".vtp", ".ply", ".xyz", ".txt" };
}

vtkSmartPointer<vtkPolyData> vtkMRMLPointCloudStorageNode::ReadFileData(const std::string& path, int& markedSystem)
{
  vtkSmartPointer<vtkPolyData> cloud =
    mrmlmodelio::ToPointCloud(this->Superclass::ReadFileData(path, markedSystem));
  // Timestamps written elsewhere may be float or integer: the node keeps double.
  vtkPointData* pointData = cloud->GetPointData();
  vtkDataArray* t = pointData->GetArray(vtkMRMLPointCloudNode::GetTimestampArrayName());
  if (t && !vtkDoubleArray::SafeDownCast(t))
  {
    if (t->GetNumberOfComponents() != 1)
    {
      throw std::runtime_error("the 'Timestamp' array must have one component");
    }
    vtkNew<vtkDoubleArray> converted;
    converted->DeepCopy(t);
    converted->SetName(vtkMRMLPointCloudNode::GetTimestampArrayName());
    pointData->RemoveArray(vtkMRMLPointCloudNode::GetTimestampArrayName());
    pointData->AddArray(converted);
  }
  return cloud;
}

void vtkMRMLPointCloudStorageNode::WriteFileData(vtkPolyData* fileData, const std::string& path)
{
  this->Superclass::WriteFileData(mrmlmodelio::ToPointCloud(fileData), path);
}
