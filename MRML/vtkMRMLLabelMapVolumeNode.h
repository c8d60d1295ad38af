// vtkMRMLLabelMapVolumeNode: a volume whose voxels are integer labels (0 is
// background), as 3D Slicer's vtkMRMLLabelMapVolumeNode
// (Libs/MRML/Core/vtkMRMLLabelMapVolumeNode.h). Hardening a non-linear
// transform resamples with nearest neighbour, so no label is invented.
#ifndef vtkMRMLLabelMapVolumeNode_h
#define vtkMRMLLabelMapVolumeNode_h

#include "vtkMRMLScalarVolumeNode.h"

class vtkMRMLLabelMapVolumeNode : public vtkMRMLScalarVolumeNode
{
public:
  static vtkMRMLLabelMapVolumeNode* New();
  vtkTypeMacro(vtkMRMLLabelMapVolumeNode, vtkMRMLScalarVolumeNode);
  void PrintSelf(ostream& os, vtkIndent indent) override;

  vtkMRMLNode* CreateNodeInstance() override;
  const char* GetNodeTagName() override { return "LabelMapVolume"; }

  bool IsLabelMap() const override { return true; }
  std::string GetDefaultDisplayNodeClassName() const override { return "vtkMRMLLabelMapVolumeDisplayNode"; }

  /// Number of voxels holding `label`.
  vtkIdType GetNumberOfVoxelsWithLabel(int label) const;

protected:
  vtkMRMLLabelMapVolumeNode() = default;
  ~vtkMRMLLabelMapVolumeNode() override = default;
};

#endif
