// vtkMRMLSegmentationStorageNode: reads and writes segmentations as 3D
// Slicer's .seg.nrrd ("Segmentation labelmap file format", Slicer developer
// guide, modules/segmentations; Libs/MRML/Core/vtkMRMLSegmentationStorageNode.cxx):
// a NRRD label map (LPS) with Segmentation_* and SegmentN_* key/value fields.
// One layer only: Slicer files with overlapping segments (a list axis of
// layers) are refused. Plain label map volumes (.nrrd, .nii, .nii.gz) are
// read too, with one segment per label. See Documentation/FileFormats/Volumes.md.
#ifndef vtkMRMLSegmentationStorageNode_h
#define vtkMRMLSegmentationStorageNode_h

#include "vtkMRMLStorageNode.h"

class vtkMRMLSegmentationStorageNode : public vtkMRMLStorageNode
{
public:
  static vtkMRMLSegmentationStorageNode* New();
  vtkTypeMacro(vtkMRMLSegmentationStorageNode, vtkMRMLStorageNode);
  void PrintSelf(ostream& os, vtkIndent indent) override;

  vtkMRMLNode* CreateNodeInstance() override;
  const char* GetNodeTagName() override { return "SegmentationStorage"; }
  void ReadXMLAttributes(const char** atts) override;
  void WriteXML(ostream& of, int indent) override;
  void Copy(vtkMRMLNode* node) override;

  bool CanReadInReferenceNode(vtkMRMLNode* node) override;
  std::vector<std::string> GetSupportedReadFileExtensions() const override;
  /// ".seg.nrrd" first.
  std::vector<std::string> GetSupportedWriteFileExtensions() const override;

  /// Slicer's `useCompression` (gzip encoding).
  vtkSetMacro(UseCompression, bool);
  vtkGetMacro(UseCompression, bool);
  /// Slicer's `CropToMinimumExtent`: kept for scene compatibility; LapNav
  /// always writes the full label map grid.
  vtkSetMacro(CropToMinimumExtent, bool);
  vtkGetMacro(CropToMinimumExtent, bool);

protected:
  vtkMRMLSegmentationStorageNode() = default;
  ~vtkMRMLSegmentationStorageNode() override = default;

  bool ReadDataInternal(vtkMRMLNode* node, const std::string& path) override;
  bool WriteDataInternal(vtkMRMLNode* node, const std::string& path) override;

  bool UseCompression = true;
  bool CropToMinimumExtent = false;
};

#endif
