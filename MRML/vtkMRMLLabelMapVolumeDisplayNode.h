// vtkMRMLLabelMapVolumeDisplayNode: how a label map volume is drawn, with 3D
// Slicer's tag "LabelMapVolumeDisplay" (Libs/MRML/Core/vtkMRMLLabelMapVolumeDisplayNode.h)
// so that Slicer scenes holding label maps load. Label colours come from
// Slicer's colour table node, which LapNav skips; the node keeps the common
// display properties (visibility, opacity, 2D outline).
#ifndef vtkMRMLLabelMapVolumeDisplayNode_h
#define vtkMRMLLabelMapVolumeDisplayNode_h

#include "vtkMRMLDisplayNode.h"

class vtkMRMLLabelMapVolumeDisplayNode : public vtkMRMLDisplayNode
{
public:
  static vtkMRMLLabelMapVolumeDisplayNode* New();
  vtkTypeMacro(vtkMRMLLabelMapVolumeDisplayNode, vtkMRMLDisplayNode);
  vtkMRMLNode* CreateNodeInstance() override;
  const char* GetNodeTagName() override { return "LabelMapVolumeDisplay"; }

protected:
  vtkMRMLLabelMapVolumeDisplayNode() = default;
  ~vtkMRMLLabelMapVolumeDisplayNode() override = default;
};

#endif
