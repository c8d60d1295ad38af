// vtkMRMLModelNode: a surface model (vtkPolyData, RAS millimetres), after 3D
// Slicer's class of the same name and tag "Model" (Libs/MRML/Core/
// vtkMRMLModelNode.h). Drawn through vtkMRMLModelDisplayNode, stored through
// vtkMRMLModelStorageNode. Point clouds (vtkMRMLPointCloudNode) derive from
// it, so GetNodesByClass("vtkMRMLModelNode") finds them too.
#ifndef vtkMRMLModelNode_h
#define vtkMRMLModelNode_h

#include "vtkMRMLDisplayableNode.h"

#include <vtkSmartPointer.h>

class vtkCallbackCommand;
class vtkMRMLModelDisplayNode;
class vtkPolyData;

class vtkMRMLModelNode : public vtkMRMLDisplayableNode
{
public:
  static vtkMRMLModelNode* New();
  vtkTypeMacro(vtkMRMLModelNode, vtkMRMLDisplayableNode);
  void PrintSelf(ostream& os, vtkIndent indent) override;

  /// Fired (with ModifiedEvent) when the poly data is replaced or modified;
  /// the value of Slicer's MeshModifiedEvent.
  enum
  {
    MeshModifiedEvent = 17001,
  };

  vtkMRMLNode* CreateNodeInstance() override;
  const char* GetNodeTagName() override { return "Model"; }
  /// Deep copies the poly data.
  void Copy(vtkMRMLNode* node) override;

  /// Holds (does not copy) `polyData` and follows its ModifiedEvent.
  virtual void SetAndObservePolyData(vtkPolyData* polyData);
  vtkPolyData* GetPolyData() const;
  vtkIdType GetNumberOfPoints() const;
  vtkIdType GetNumberOfCells() const;
  /// Bounds of the data in their own coordinates; false when there are no points.
  bool GetBounds(double bounds[6]) const;
  /// Bounds in world (RAS) coordinates, through the parent transforms.
  bool GetRASBounds(double bounds[6]) const;

  vtkMRMLModelDisplayNode* GetModelDisplayNode() const;

  /// Points and normals move with linear and non-linear transforms; a
  /// mirroring linear transform also reverses the polygons' winding, so that
  /// their orientation still agrees with the normals.
  bool CanApplyNonLinearTransforms() const override { return true; }
  bool ApplyTransform(vtkAbstractTransform* transform) override;

  std::string GetDefaultStorageNodeClassName() const override { return "vtkMRMLModelStorageNode"; }
  std::string GetDefaultDisplayNodeClassName() const override { return "vtkMRMLModelDisplayNode"; }
  bool HasDataToStore() const override { return this->GetNumberOfPoints() > 0; }
  /// "8905 points, 17806 triangles".
  std::string GetContentSummary() override;

protected:
  vtkMRMLModelNode();
  ~vtkMRMLModelNode() override;

  /// Called when the held poly data fires ModifiedEvent.
  virtual void OnPolyDataModified();
  static void PolyDataCallback(vtkObject* caller, unsigned long event, void* clientData, void* callData);

  vtkSmartPointer<vtkPolyData> PolyData;
  vtkCallbackCommand* PolyDataCallbackCommand = nullptr;
  unsigned long PolyDataObserverTag = 0;
};

#endif
