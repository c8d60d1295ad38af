#include "vtkMRMLTransformableNode.h"

#include "vtkMRMLScene.h"
#include "vtkMRMLTransformNode.h"

#include <vtkGeneralTransform.h>
#include <vtkMatrix4x4.h>
#include <vtkTransform.h>

#include <set>

vtkMRMLTransformableNode::vtkMRMLTransformableNode()
{
  this->ObserveReferenceRole(TransformReferenceRole(), TransformModifiedEvent);
}

vtkMRMLTransformNode* vtkMRMLTransformableNode::GetParentTransformNode() const
{
  return vtkMRMLTransformNode::SafeDownCast(this->GetNodeReference(TransformReferenceRole()));
}

bool vtkMRMLTransformableNode::SetAndObserveTransformNodeID(const std::string& transformNodeID)
{
  if (!transformNodeID.empty() && this->Scene)
  {
    // Walk up from the proposed parent: meeting this node means a cycle.
    std::set<const vtkMRMLNode*> seen;
    auto* t = vtkMRMLTransformNode::SafeDownCast(this->Scene->GetNodeByID(transformNodeID));
    while (t)
    {
      if (t == this || !seen.insert(t).second)
      {
        vtkErrorMacro("SetAndObserveTransformNodeID: " << transformNodeID << " would make a transform cycle with "
                                                       << this->GetID());
        return false;
      }
      t = t->GetParentTransformNode();
    }
  }
  this->SetNodeReferenceID(TransformReferenceRole(), transformNodeID);
  this->InvokeEvent(TransformModifiedEvent);
  return true;
}

bool vtkMRMLTransformableNode::ApplyTransform(vtkAbstractTransform*)
{
  vtkErrorMacro(<< this->GetClassName() << " has no data to transform");
  return false;
}

bool vtkMRMLTransformableNode::HardenTransform()
{
  vtkMRMLTransformNode* parent = this->GetParentTransformNode();
  if (!parent)
  {
    return true;
  }
  if (!parent->IsTransformToWorldLinear() && !this->CanApplyNonLinearTransforms())
  {
    vtkErrorMacro("HardenTransform: " << this->GetClassName() << " '" << (this->Name ? this->Name : "")
                                      << "' cannot take a non-linear transform");
    return false;
  }
  if (parent->IsTransformToWorldLinear())
  {
    vtkNew<vtkMatrix4x4> matrix;
    parent->GetMatrixTransformToWorld(matrix);
    vtkNew<vtkTransform> linear;
    linear->SetMatrix(matrix);
    if (!this->ApplyTransform(linear))
    {
      return false; // the node said why; it stays under its parent, unmoved
    }
  }
  else
  {
    vtkNew<vtkGeneralTransform> toWorld;
    this->GetParentTransformToWorld(toWorld);
    if (!this->ApplyTransform(toWorld))
    {
      return false;
    }
  }
  this->SetAndObserveTransformNodeID("");
  return true;
}

void vtkMRMLTransformableNode::GetParentTransformToWorld(vtkGeneralTransform* transform) const
{
  transform->Identity();
  transform->PostMultiply();
  if (vtkMRMLTransformNode* parent = this->GetParentTransformNode())
  {
    parent->GetTransformToWorld(transform);
  }
}

void vtkMRMLTransformableNode::UpdateScene(vtkMRMLScene* scene)
{
  this->Superclass::UpdateScene(scene);
}

void vtkMRMLTransformableNode::PrintSelf(ostream& os, vtkIndent indent)
{
  this->Superclass::PrintSelf(os, indent);
  const char* id = this->GetNodeReferenceID(TransformReferenceRole());
  os << indent << "TransformNodeID: " << (id ? id : "(none)") << "\n";
}
