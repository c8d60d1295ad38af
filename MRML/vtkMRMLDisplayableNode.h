// vtkMRMLDisplayableNode: a transformable node drawn through one or more
// display nodes referenced under the role "display" (as in Slicer).
#ifndef vtkMRMLDisplayableNode_h
#define vtkMRMLDisplayableNode_h

#include "vtkMRMLTransformableNode.h"

class vtkMRMLDisplayNode;

class vtkMRMLDisplayableNode : public vtkMRMLTransformableNode
{
public:
  vtkTypeMacro(vtkMRMLDisplayableNode, vtkMRMLTransformableNode);

  enum
  {
    DisplayModifiedEvent = 17000
  };
  static const char* DisplayReferenceRole() { return "display"; }

  vtkMRMLDisplayNode* GetDisplayNode() const;
  int GetNumberOfDisplayNodes() const { return this->GetNumberOfNodeReferences(DisplayReferenceRole()); }
  vtkMRMLDisplayNode* GetNthDisplayNode(int n) const;
  void SetAndObserveDisplayNodeID(const std::string& id);
  void AddAndObserveDisplayNodeID(const std::string& id);

  /// The display node class created by CreateDefaultDisplayNodes.
  virtual std::string GetDefaultDisplayNodeClassName() const { return ""; }
  /// Adds a display node of the default class to the scene if there is none.
  virtual void CreateDefaultDisplayNodes();

protected:
  vtkMRMLDisplayableNode();
  ~vtkMRMLDisplayableNode() override = default;
};

#endif
