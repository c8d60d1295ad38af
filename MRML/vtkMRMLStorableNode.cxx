#include "vtkMRMLStorableNode.h"

#include "vtkMRMLScene.h"
#include "vtkMRMLStorageNode.h"

vtkMRMLStorageNode* vtkMRMLStorableNode::GetStorageNode() const
{
  return vtkMRMLStorageNode::SafeDownCast(this->GetNodeReference(StorageReferenceRole()));
}

void vtkMRMLStorableNode::SetAndObserveStorageNodeID(const std::string& id)
{
  this->SetNodeReferenceID(StorageReferenceRole(), id);
}

vtkMRMLStorageNode* vtkMRMLStorableNode::CreateDefaultStorageNode()
{
  std::string className = this->GetDefaultStorageNodeClassName();
  if (className.empty())
  {
    return nullptr;
  }
  vtkMRMLNode* node = vtkMRMLScene::CreateNodeByClassStatic(className);
  auto* storage = vtkMRMLStorageNode::SafeDownCast(node);
  if (!storage && node)
  {
    node->Delete();
  }
  return storage;
}

void vtkMRMLStorableNode::PrintSelf(ostream& os, vtkIndent indent)
{
  this->Superclass::PrintSelf(os, indent);
  const char* id = this->GetNodeReferenceID(StorageReferenceRole());
  os << indent << "StorageNodeID: " << (id ? id : "(none)") << "\n";
}
