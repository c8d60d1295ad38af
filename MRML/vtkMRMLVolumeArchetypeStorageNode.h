// vtkMRMLVolumeArchetypeStorageNode: reads and writes scalar and label map
// volumes through ITK, as 3D Slicer's storage node of the same name
// (Libs/MRML/Core/vtkMRMLVolumeArchetypeStorageNode.h): NRRD (.nrrd, .nhdr
// read), NIfTI-1 (.nii, .nii.gz), MetaImage (.mha, .mhd) and DICOM series in
// (FileName is the series' folder or one of its files). Files hold LPS
// geometry (NRRD "space: left-posterior-superior", ITK's convention for NIfTI
// and MetaImage); the node holds RAS. See Documentation/FileFormats/Volumes.md.
#ifndef vtkMRMLVolumeArchetypeStorageNode_h
#define vtkMRMLVolumeArchetypeStorageNode_h

#include "vtkMRMLStorageNode.h"

class vtkMRMLVolumeArchetypeStorageNode : public vtkMRMLStorageNode
{
public:
  static vtkMRMLVolumeArchetypeStorageNode* New();
  vtkTypeMacro(vtkMRMLVolumeArchetypeStorageNode, vtkMRMLStorageNode);
  void PrintSelf(ostream& os, vtkIndent indent) override;

  vtkMRMLNode* CreateNodeInstance() override;
  const char* GetNodeTagName() override { return "VolumeArchetypeStorage"; }
  void ReadXMLAttributes(const char** atts) override;
  void WriteXML(ostream& of, int indent) override;
  void Copy(vtkMRMLNode* node) override;

  bool CanReadInReferenceNode(vtkMRMLNode* node) override;
  std::vector<std::string> GetSupportedReadFileExtensions() const override;
  /// ".nrrd" first: Slicer's default volume format.
  std::vector<std::string> GetSupportedWriteFileExtensions() const override;

  /// Slicer's `centerImage`: place the volume's centre at the RAS origin on read.
  vtkSetMacro(CenterImage, bool);
  vtkGetMacro(CenterImage, bool);
  /// Slicer's `UseOrientationFromFile`: when off, axis directions read as LPS identity.
  vtkSetMacro(UseOrientationFromFile, bool);
  vtkGetMacro(UseOrientationFromFile, bool);
  /// Slicer's `useCompression` (gzip in NRRD and MetaImage; .nii.gz is always compressed).
  vtkSetMacro(UseCompression, bool);
  vtkGetMacro(UseCompression, bool);

protected:
  vtkMRMLVolumeArchetypeStorageNode() = default;
  ~vtkMRMLVolumeArchetypeStorageNode() override = default;

  bool ReadDataInternal(vtkMRMLNode* node, const std::string& path) override;
  bool WriteDataInternal(vtkMRMLNode* node, const std::string& path) override;

  bool CenterImage = false;
  bool UseOrientationFromFile = true;
  bool UseCompression = true;
};

#endif
