// vtkMRMLMarkupsJsonStorageNode: Slicer's markups JSON file (`.mrk.json`),
// following the Slicer markups schema markups-schema-v1.0.3.json (files of any
// v1.x.y schema are read, as Slicer does) and what Slicer 5 writes: "@schema",
// then "markups": [{ "type", "coordinateSystem", "coordinateUnits", "locked",
// "labelFormat", "lastUsedControlPointNumber", "controlPoints": [...],
// "measurements": [], "display": {...} }]. The first markup of the file is
// read. Display properties go to and come from the node's markups display
// node when it has one. See Documentation/FileFormats/Markups.md.
#ifndef vtkMRMLMarkupsJsonStorageNode_h
#define vtkMRMLMarkupsJsonStorageNode_h

#include "vtkMRMLMarkupsStorageNode.h"

class vtkMRMLMarkupsJsonStorageNode : public vtkMRMLMarkupsStorageNode
{
public:
  static vtkMRMLMarkupsJsonStorageNode* New();
  vtkTypeMacro(vtkMRMLMarkupsJsonStorageNode, vtkMRMLMarkupsStorageNode);
  void PrintSelf(ostream& os, vtkIndent indent) override;

  vtkMRMLNode* CreateNodeInstance() override;
  const char* GetNodeTagName() override { return "MarkupsJsonStorage"; }

  /// ".mrk.json" and ".json".
  std::vector<std::string> GetSupportedReadFileExtensions() const override;
  std::vector<std::string> GetSupportedWriteFileExtensions() const override;

  /// The "@schema" value Slicer 5 writes.
  static const char* GetSchemaURL();

protected:
  vtkMRMLMarkupsJsonStorageNode() = default;
  ~vtkMRMLMarkupsJsonStorageNode() override = default;
  vtkMRMLMarkupsJsonStorageNode(const vtkMRMLMarkupsJsonStorageNode&) = delete;
  void operator=(const vtkMRMLMarkupsJsonStorageNode&) = delete;

  bool ReadDataInternal(vtkMRMLNode* node, const std::string& path) override;
  bool WriteDataInternal(vtkMRMLNode* node, const std::string& path) override;
};

#endif
