#include "vtkMRMLDisplayableNode.h"

#include "vtkMRMLDisplayNode.h"
#include "vtkMRMLScene.h"

#include <vtkSmartPointer.h>

vtkMRMLDisplayableNode::vtkMRMLDisplayableNode()
{
  this->ObserveReferenceRole(DisplayReferenceRole(), DisplayModifiedEvent);
}

vtkMRMLDisplayNode* vtkMRMLDisplayableNode::GetDisplayNode() const
{
  return this->GetNthDisplayNode(0);
}

vtkMRMLDisplayNode* vtkMRMLDisplayableNode::GetNthDisplayNode(int n) const
{
  return vtkMRMLDisplayNode::SafeDownCast(this->GetNodeReference(DisplayReferenceRole(), n));
}

void vtkMRMLDisplayableNode::SetAndObserveDisplayNodeID(const std::string& id)
{
  this->SetNodeReferenceID(DisplayReferenceRole(), id);
}

void vtkMRMLDisplayableNode::AddAndObserveDisplayNodeID(const std::string& id)
{
  this->AddNodeReferenceID(DisplayReferenceRole(), id);
}

void vtkMRMLDisplayableNode::CreateDefaultDisplayNodes()
{
  if (this->GetDisplayNode() || !this->Scene)
  {
    return;
  }
  std::string className = this->GetDefaultDisplayNodeClassName();
  if (className.empty())
  {
    return;
  }
  vtkSmartPointer<vtkMRMLNode> display;
  display.TakeReference(vtkMRMLScene::CreateNodeByClassStatic(className));
  if (!display)
  {
    return;
  }
  this->Scene->AddNode(display);
  this->SetAndObserveDisplayNodeID(display->GetID());
}
