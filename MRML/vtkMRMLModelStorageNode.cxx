#include "vtkMRMLModelStorageNode.h"

#include "vtkMRMLModelFileFormats.h"
#include "vtkMRMLModelNode.h"
#include "vtkMRMLXMLHelpers.h"

#include <vtkObjectFactory.h>
#include <vtkPolyData.h>

#include <cstring>
#include <stdexcept>

vtkStandardNewMacro(vtkMRMLModelStorageNode);

vtkMRMLNode* vtkMRMLModelStorageNode::CreateNodeInstance()
{
  return vtkMRMLModelStorageNode::New();
}

void vtkMRMLModelStorageNode::SetCoordinateSystem(int system)
{
  if (system != CoordinateSystemRAS && system != CoordinateSystemLPS)
  {
    vtkErrorMacro("SetCoordinateSystem: " << system << " is neither RAS (0) nor LPS (1)");
    return;
  }
  if (this->CoordinateSystem == system)
  {
    return;
  }
  this->CoordinateSystem = system;
  this->Modified();
}

const char* vtkMRMLModelStorageNode::GetCoordinateSystemAsString(int system)
{
  const char* name = mrmlmodelio::GetCoordinateSystemAsString(system);
  return *name ? name : nullptr;
}

int vtkMRMLModelStorageNode::GetCoordinateSystemFromString(const char* name)
{
  return name ? mrmlmodelio::GetCoordinateSystemFromString(name) : -1;
}

bool vtkMRMLModelStorageNode::CanReadInReferenceNode(vtkMRMLNode* node)
{
  return node && node->IsA("vtkMRMLModelNode");
}

std::vector<std::string> vtkMRMLModelStorageNode::GetSupportedReadFileExtensions() const
{
  return { ".vtk", ".vtp", ".stl", ".ply", ".obj" };
}

std::vector<std::string> vtkMRMLModelStorageNode::GetSupportedWriteFileExtensions() const
{
  return { ".vtk", ".vtp", ".stl", ".ply", ".obj" };
}

vtkSmartPointer<vtkPolyData> vtkMRMLModelStorageNode::ReadFileData(const std::string& path, int& markedSystem)
{
  mrmlmodelio::ReadResult result = mrmlmodelio::ReadFile(path, GetLowercaseExtension(path));
  markedSystem = result.MarkedCoordinateSystem;
  return result.PolyData;
}

void vtkMRMLModelStorageNode::WriteFileData(vtkPolyData* fileData, const std::string& path)
{
  mrmlmodelio::WriteOptions options;
  options.CoordinateSystem = this->CoordinateSystem;
  options.Binary = this->UseCompression;
  mrmlmodelio::WriteFile(fileData, path, GetLowercaseExtension(path), options);
}

bool vtkMRMLModelStorageNode::ReadDataInternal(vtkMRMLNode* node, const std::string& path)
{
  auto* model = vtkMRMLModelNode::SafeDownCast(node);
  int marked = mrmlmodelio::CoordinateSystemUnknown;
  vtkSmartPointer<vtkPolyData> fileData = this->ReadFileData(path, marked);
  int system = marked != mrmlmodelio::CoordinateSystemUnknown ? marked : this->CoordinateSystem;
  vtkSmartPointer<vtkPolyData> ras =
    system == CoordinateSystemLPS ? mrmlmodelio::ConvertBetweenRASAndLPS(fileData) : fileData;
  // Everything is read and checked: only now does the node change.
  model->SetAndObservePolyData(ras);
  if (marked != mrmlmodelio::CoordinateSystemUnknown)
  {
    this->SetCoordinateSystem(marked);
  }
  return true;
}

bool vtkMRMLModelStorageNode::WriteDataInternal(vtkMRMLNode* node, const std::string& path)
{
  auto* model = vtkMRMLModelNode::SafeDownCast(node);
  vtkPolyData* ras = model->GetPolyData();
  if (!ras || ras->GetNumberOfPoints() == 0)
  {
    this->SetErrorMessage("the model has no points to write");
    return false;
  }
  vtkSmartPointer<vtkPolyData> fileData = ras;
  if (this->CoordinateSystem == CoordinateSystemLPS)
  {
    fileData = mrmlmodelio::ConvertBetweenRASAndLPS(ras);
  }
  this->WriteFileData(fileData, path);
  return true;
}

void vtkMRMLModelStorageNode::ReadXMLAttributes(const char** atts)
{
  int wasModifying = this->StartModify();
  this->Superclass::ReadXMLAttributes(atts);
  this->CoordinateSystem = this->GetCoordinateSystemOfLegacyScenes();
  for (const char** a = atts; a && a[0] && a[1]; a += 2)
  {
    if (!std::strcmp(a[0], "coordinateSystem"))
    {
      // Slicer's enum values "0"/"1" appear in some scenes as well.
      int system = !std::strcmp(a[1], "0") ? CoordinateSystemRAS
                                            : (!std::strcmp(a[1], "1") ? CoordinateSystemLPS
                                                                        : GetCoordinateSystemFromString(a[1]));
      if (system < 0)
      {
        throw std::runtime_error(std::string("attribute 'coordinateSystem': expected RAS or LPS (value \"") + a[1] +
          "\")");
      }
      this->CoordinateSystem = system;
    }
    else if (!std::strcmp(a[0], "useCompression"))
    {
      this->UseCompression = mrmlxml::ParseBool(a[0], a[1]);
    }
  }
  this->Modified();
  this->EndModify(wasModifying);
}

void vtkMRMLModelStorageNode::WriteXML(ostream& of, int indent)
{
  this->Superclass::WriteXML(of, indent);
  // Slicer writes useCompression as 0/1.
  mrmlxml::WriteAttribute(of, indent, "useCompression", this->UseCompression ? "1" : "0");
  mrmlxml::WriteAttribute(of, indent, "coordinateSystem", GetCoordinateSystemAsString(this->CoordinateSystem));
}

void vtkMRMLModelStorageNode::Copy(vtkMRMLNode* node)
{
  int wasModifying = this->StartModify();
  this->Superclass::Copy(node);
  if (auto* other = vtkMRMLModelStorageNode::SafeDownCast(node))
  {
    this->CoordinateSystem = other->CoordinateSystem;
    this->UseCompression = other->UseCompression;
  }
  this->EndModify(wasModifying);
}

void vtkMRMLModelStorageNode::PrintSelf(ostream& os, vtkIndent indent)
{
  this->Superclass::PrintSelf(os, indent);
  os << indent << "CoordinateSystem: " << GetCoordinateSystemAsString(this->CoordinateSystem) << "\n";
  os << indent << "UseCompression: " << this->UseCompression << "\n";
}
