#include "vtkMRMLTransformNode.h"

#include <vtkAbstractTransform.h>
#include <vtkGeneralTransform.h>
#include <vtkLinearTransform.h>
#include <vtkMatrix4x4.h>
#include <vtkNew.h>
#include <vtkTransform.h>

#include <set>

namespace
{
// Guards against a cyclic hierarchy in a hostile or corrupted scene.
constexpr int MaximumHierarchyDepth = 1000;
} // namespace

vtkMRMLTransformNode::vtkMRMLTransformNode() = default;

vtkAbstractTransform* vtkMRMLTransformNode::GetTransformFromParent()
{
  vtkAbstractTransform* toParent = this->GetTransformToParent();
  if (!toParent)
  {
    return nullptr;
  }
  // vtkAbstractTransform::GetInverse keeps itself in step with the forward transform.
  return toParent->GetInverse();
}

void vtkMRMLTransformNode::TransformChanged()
{
  this->Modified();
}

bool vtkMRMLTransformNode::IsTransformToWorldLinear() const
{
  int depth = 0;
  for (const vtkMRMLTransformNode* t = this; t && depth < MaximumHierarchyDepth; t = t->GetParentTransformNode(), ++depth)
  {
    if (!t->IsLinear())
    {
      return false;
    }
  }
  return true;
}

void vtkMRMLTransformNode::GetTransformToWorld(vtkGeneralTransform* transform) const
{
  // Callers may have started the concatenation (a transformable node does); add ours after it.
  transform->PostMultiply();
  int depth = 0;
  for (vtkMRMLTransformNode* t = const_cast<vtkMRMLTransformNode*>(this); t && depth < MaximumHierarchyDepth;
       t = t->GetParentTransformNode(), ++depth)
  {
    if (vtkAbstractTransform* toParent = t->GetTransformToParent())
    {
      transform->Concatenate(toParent);
    }
  }
}

void vtkMRMLTransformNode::GetTransformFromWorld(vtkGeneralTransform* transform) const
{
  vtkNew<vtkGeneralTransform> toWorld;
  this->GetTransformToWorld(toWorld);
  transform->Identity();
  transform->Concatenate(toWorld->GetInverse());
}

bool vtkMRMLTransformNode::GetMatrixTransformToWorld(vtkMatrix4x4* matrix) const
{
  if (!this->IsTransformToWorldLinear())
  {
    return false;
  }
  vtkNew<vtkMatrix4x4> result;
  int depth = 0;
  for (vtkMRMLTransformNode* t = const_cast<vtkMRMLTransformNode*>(this); t && depth < MaximumHierarchyDepth;
       t = t->GetParentTransformNode(), ++depth)
  {
    auto* linear = vtkLinearTransform::SafeDownCast(t->GetTransformToParent());
    if (!linear)
    {
      return false;
    }
    vtkMatrix4x4::Multiply4x4(linear->GetMatrix(), result, result);
  }
  matrix->DeepCopy(result);
  return true;
}

void vtkMRMLTransformNode::GetTransformBetweenNodes(
  vtkMRMLTransformNode* sourceNode, vtkMRMLTransformNode* targetNode, vtkGeneralTransform* transform)
{
  transform->Identity();
  transform->PostMultiply();
  if (sourceNode == targetNode)
  {
    return;
  }
  if (sourceNode)
  {
    sourceNode->GetTransformToWorld(transform);
  }
  if (targetNode)
  {
    vtkNew<vtkGeneralTransform> targetToWorld;
    targetNode->GetTransformToWorld(targetToWorld);
    transform->Concatenate(targetToWorld->GetInverse());
  }
}

bool vtkMRMLTransformNode::GetMatrixTransformBetweenNodes(
  vtkMRMLTransformNode* sourceNode, vtkMRMLTransformNode* targetNode, vtkMatrix4x4* matrix)
{
  vtkNew<vtkMatrix4x4> sourceToWorld;
  vtkNew<vtkMatrix4x4> targetToWorld;
  if ((sourceNode && !sourceNode->GetMatrixTransformToWorld(sourceToWorld)) ||
    (targetNode && !targetNode->GetMatrixTransformToWorld(targetToWorld)))
  {
    return false;
  }
  vtkNew<vtkMatrix4x4> worldToTarget;
  vtkMatrix4x4::Invert(targetToWorld, worldToTarget);
  vtkMatrix4x4::Multiply4x4(worldToTarget, sourceToWorld, matrix);
  return true;
}

bool vtkMRMLTransformNode::IsTransformNodeMyChildOrSelf(vtkMRMLTransformNode* node) const
{
  int depth = 0;
  for (vtkMRMLTransformNode* t = node; t && depth < MaximumHierarchyDepth; t = t->GetParentTransformNode(), ++depth)
  {
    if (t == this)
    {
      return true;
    }
  }
  return false;
}

void vtkMRMLTransformNode::PrintSelf(ostream& os, vtkIndent indent)
{
  this->Superclass::PrintSelf(os, indent);
  os << indent << "Linear: " << this->IsLinear() << "\n";
}
