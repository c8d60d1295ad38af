// vtkMRMLMarkupsFiducialDisplayNode: the display node Slicer 5 gives point
// lists (XML tag MarkupsFiducialDisplay, Slicer's
// Modules/Loadable/Markups/MRML/vtkMRMLMarkupsFiducialDisplayNode.h). LapNav
// creates vtkMRMLMarkupsDisplayNode for its own lists; this class exists so
// that scenes saved by Slicer 5 load, with the same properties.
#ifndef vtkMRMLMarkupsFiducialDisplayNode_h
#define vtkMRMLMarkupsFiducialDisplayNode_h

#include "vtkMRMLDisplayNode.h"

class vtkMRMLMarkupsFiducialDisplayNode : public vtkMRMLMarkupsDisplayNode
{
public:
  static vtkMRMLMarkupsFiducialDisplayNode* New();
  vtkTypeMacro(vtkMRMLMarkupsFiducialDisplayNode, vtkMRMLMarkupsDisplayNode);
  void PrintSelf(ostream& os, vtkIndent indent) override;

  vtkMRMLNode* CreateNodeInstance() override;
  const char* GetNodeTagName() override { return "MarkupsFiducialDisplay"; }

protected:
  vtkMRMLMarkupsFiducialDisplayNode() = default;
  ~vtkMRMLMarkupsFiducialDisplayNode() override = default;
  vtkMRMLMarkupsFiducialDisplayNode(const vtkMRMLMarkupsFiducialDisplayNode&) = delete;
  void operator=(const vtkMRMLMarkupsFiducialDisplayNode&) = delete;
};

#endif
