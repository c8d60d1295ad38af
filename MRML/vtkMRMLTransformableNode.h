// vtkMRMLTransformableNode: a node placed in the transform hierarchy through
// its "transform" reference (Slicer's transformNodeRef). Its data are in the
// parent transform's coordinates; GetParentTransformToWorld maps them to RAS.
#ifndef vtkMRMLTransformableNode_h
#define vtkMRMLTransformableNode_h

#include "vtkMRMLStorableNode.h"

class vtkAbstractTransform;
class vtkGeneralTransform;
class vtkMRMLTransformNode;

class vtkMRMLTransformableNode : public vtkMRMLStorableNode
{
public:
  vtkTypeMacro(vtkMRMLTransformableNode, vtkMRMLStorableNode);
  void PrintSelf(ostream& os, vtkIndent indent) override;

  /// Fired when the parent transform (or any transform above it) changes.
  enum
  {
    TransformModifiedEvent = 15000
  };
  static const char* TransformReferenceRole() { return "transform"; }

  vtkMRMLTransformNode* GetParentTransformNode() const;
  /// Refuses (returns false) a parent that would make a cycle.
  bool SetAndObserveTransformNodeID(const std::string& transformNodeID);

  /// Whether ApplyTransform accepts non-linear transforms.
  virtual bool CanApplyNonLinearTransforms() const { return false; }
  /// Transforms the node's own data (points, geometry) in place. False, with
  /// the data unchanged and a VTK error saying why, when it cannot.
  virtual bool ApplyTransform(vtkAbstractTransform* transform);
  /// Applies the transform to world to the data and takes the node out of the
  /// hierarchy, as Slicer's "Harden transform". ApplyTransform receives a
  /// vtkLinearTransform when the chain is linear. False (data unchanged) when
  /// the chain is non-linear and this node cannot take that.
  virtual bool HardenTransform();

  /// Maps this node's data coordinates to world (RAS) through all parents
  /// (for a transform node: the chain above it, without its own transform).
  void GetParentTransformToWorld(vtkGeneralTransform* transform) const;

  void UpdateScene(vtkMRMLScene* scene) override;

protected:
  vtkMRMLTransformableNode();
  ~vtkMRMLTransformableNode() override = default;
};

#endif
