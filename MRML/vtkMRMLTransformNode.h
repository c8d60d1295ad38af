// vtkMRMLTransformNode: the base of transform nodes (linear, B-spline). Like
// Slicer, a transform node maps points of the nodes under it to its parent's
// coordinates ("to parent"); chains compose to "to world" (RAS). Transforms
// are named From-To as PLUS does (StylusToTracker, ModelToTracker).
#ifndef vtkMRMLTransformNode_h
#define vtkMRMLTransformNode_h

#include "vtkMRMLTransformableNode.h"

class vtkAbstractTransform;
class vtkGeneralTransform;
class vtkMatrix4x4;

class vtkMRMLTransformNode : public vtkMRMLTransformableNode
{
public:
  vtkTypeMacro(vtkMRMLTransformNode, vtkMRMLTransformableNode);
  void PrintSelf(ostream& os, vtkIndent indent) override;

  /// Whether this node's own transform is linear.
  virtual bool IsLinear() const = 0;
  /// Whether this node and all its parents are linear.
  bool IsTransformToWorldLinear() const;

  /// This node's own transform, parent <- node. Owned by the node.
  virtual vtkAbstractTransform* GetTransformToParent() = 0;
  /// The inverse (exact for linear, iterative for warps). Owned by the node.
  virtual vtkAbstractTransform* GetTransformFromParent();

  /// world <- this node's children (own transform, then every parent's).
  void GetTransformToWorld(vtkGeneralTransform* transform) const;
  void GetTransformFromWorld(vtkGeneralTransform* transform) const;
  /// False (matrix unchanged) when the chain is not linear.
  bool GetMatrixTransformToWorld(vtkMatrix4x4* matrix) const;

  /// target <- source; a null node stands for world.
  static void GetTransformBetweenNodes(
    vtkMRMLTransformNode* sourceNode, vtkMRMLTransformNode* targetNode, vtkGeneralTransform* transform);
  static bool GetMatrixTransformBetweenNodes(
    vtkMRMLTransformNode* sourceNode, vtkMRMLTransformNode* targetNode, vtkMatrix4x4* matrix);

  /// True when `node` is this transform or lies below it in the hierarchy.
  bool IsTransformNodeMyChildOrSelf(vtkMRMLTransformNode* node) const;

protected:
  vtkMRMLTransformNode();
  ~vtkMRMLTransformNode() override = default;

  /// Subclasses call this when their transform changes: nodes below hear it
  /// as TransformModifiedEvent.
  void TransformChanged();
};

#endif
