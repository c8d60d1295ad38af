// vtkMRMLLinearTransformNode: a 4x4 homogeneous transform to parent, written
// to the scene as Slicer's `matrixTransformToParent` (row major, RAS).
#ifndef vtkMRMLLinearTransformNode_h
#define vtkMRMLLinearTransformNode_h

#include "vtkMRMLTransformNode.h"

#include <vtkNew.h>

class vtkMatrix4x4;
class vtkTransform;

class vtkMRMLLinearTransformNode : public vtkMRMLTransformNode
{
public:
  static vtkMRMLLinearTransformNode* New();
  vtkTypeMacro(vtkMRMLLinearTransformNode, vtkMRMLTransformNode);
  void PrintSelf(ostream& os, vtkIndent indent) override;

  vtkMRMLNode* CreateNodeInstance() override;
  const char* GetNodeTagName() override { return "LinearTransform"; }
  void ReadXMLAttributes(const char** atts) override;
  void WriteXML(ostream& of, int indent) override;
  void Copy(vtkMRMLNode* node) override;

  bool IsLinear() const override { return true; }
  vtkAbstractTransform* GetTransformToParent() override;

  /// Copies the matrix in; fires ModifiedEvent only when it changed.
  void SetMatrixTransformToParent(vtkMatrix4x4* matrix);
  void GetMatrixTransformToParent(vtkMatrix4x4* matrix) const;
  void SetMatrixTransformFromParent(vtkMatrix4x4* matrix);
  void GetMatrixTransformFromParent(vtkMatrix4x4* matrix) const;
  /// Read-only view of the matrix; use SetMatrixTransformToParent to change it.
  vtkMatrix4x4* GetMatrixTransformToParent() const { return this->Matrix; }

  /// Hardening a linear transform below this one pre-multiplies it.
  bool CanApplyNonLinearTransforms() const override { return false; }
  bool ApplyTransform(vtkAbstractTransform* transform) override;

  std::string GetDefaultStorageNodeClassName() const override { return "vtkMRMLTransformStorageNode"; }
  /// "rotation 21.3 deg, translation 32.0 mm".
  std::string GetContentSummary() override;

protected:
  vtkMRMLLinearTransformNode();
  ~vtkMRMLLinearTransformNode() override = default;

  vtkNew<vtkMatrix4x4> Matrix;
  vtkNew<vtkTransform> Transform;
};

#endif
