#include "vtkMRMLMarkupsStorageNode.h"

#include "vtkMRMLMarkupsNode.h"
#include "vtkMRMLXMLHelpers.h"

#include <cstring>
#include <stdexcept>

const char* vtkMRMLMarkupsStorageNode::GetCoordinateSystemAsString(int system)
{
  switch (system)
  {
    case CoordinateSystemRAS: return "RAS";
    case CoordinateSystemLPS: return "LPS";
    default: return "";
  }
}

int vtkMRMLMarkupsStorageNode::GetCoordinateSystemFromString(const std::string& name)
{
  if (name == "RAS" || name == "0")
  {
    return CoordinateSystemRAS;
  }
  if (name == "LPS" || name == "1")
  {
    return CoordinateSystemLPS;
  }
  return -1;
}

void vtkMRMLMarkupsStorageNode::SetCoordinateSystem(int system)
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

bool vtkMRMLMarkupsStorageNode::CanReadInReferenceNode(vtkMRMLNode* node)
{
  return node && node->IsA("vtkMRMLMarkupsNode");
}

void vtkMRMLMarkupsStorageNode::ReadXMLAttributes(const char** atts)
{
  int wasModifying = this->StartModify();
  this->Superclass::ReadXMLAttributes(atts);
  for (const char** a = atts; a && a[0] && a[1]; a += 2)
  {
    if (!std::strcmp(a[0], "coordinateSystem"))
    {
      int system = GetCoordinateSystemFromString(a[1]);
      if (system < 0)
      {
        throw std::runtime_error(std::string("attribute 'coordinateSystem': expected RAS or LPS (value \"") + a[1] +
          "\")");
      }
      this->SetCoordinateSystem(system);
    }
  }
  this->EndModify(wasModifying);
}

void vtkMRMLMarkupsStorageNode::WriteXML(ostream& of, int indent)
{
  this->Superclass::WriteXML(of, indent);
  mrmlxml::WriteAttribute(of, indent, "coordinateSystem", GetCoordinateSystemAsString(this->CoordinateSystem));
}

void vtkMRMLMarkupsStorageNode::Copy(vtkMRMLNode* node)
{
  int wasModifying = this->StartModify();
  this->Superclass::Copy(node);
  if (auto* other = vtkMRMLMarkupsStorageNode::SafeDownCast(node))
  {
    this->SetCoordinateSystem(other->CoordinateSystem);
  }
  this->EndModify(wasModifying);
}

void vtkMRMLMarkupsStorageNode::PrintSelf(ostream& os, vtkIndent indent)
{
  this->Superclass::PrintSelf(os, indent);
  os << indent << "CoordinateSystem: " << GetCoordinateSystemAsString(this->CoordinateSystem) << "\n";
}
