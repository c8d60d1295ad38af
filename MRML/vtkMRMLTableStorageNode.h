// vtkMRMLTableStorageNode: tables as tab- or comma-separated text, after 3D
// Slicer's Libs/MRML/Core/vtkMRMLTableStorageNode: `.tsv`/`.txt` (tab) and
// `.csv` (comma, RFC 4180 quoting), the first line naming the columns. Column
// types come from Slicer's optional schema file beside the table
// (`name.schema.tsv` for `name.tsv`, columns "columnName" and "type");
// without one, a column whose cells are all numbers (or empty) is numeric.
// LapNav writes no schema file: in `.csv` text cells are quoted (as Slicer
// writes them), which keeps their type; in `.tsv` a text column holding only
// numbers reads back as numeric. See Documentation/FileFormats/Markups.md.
#ifndef vtkMRMLTableStorageNode_h
#define vtkMRMLTableStorageNode_h

#include "vtkMRMLStorageNode.h"

class vtkMRMLTableStorageNode : public vtkMRMLStorageNode
{
public:
  static vtkMRMLTableStorageNode* New();
  vtkTypeMacro(vtkMRMLTableStorageNode, vtkMRMLStorageNode);
  void PrintSelf(ostream& os, vtkIndent indent) override;

  vtkMRMLNode* CreateNodeInstance() override;
  const char* GetNodeTagName() override { return "TableStorage"; }

  bool CanReadInReferenceNode(vtkMRMLNode* node) override;
  /// ".tsv", ".csv", ".txt".
  std::vector<std::string> GetSupportedReadFileExtensions() const override;
  std::vector<std::string> GetSupportedWriteFileExtensions() const override;

  /// Slicer's schema file name for a table file: "a/b.tsv" -> "a/b.schema.tsv".
  static std::string GetSchemaFileName(const std::string& tablePath);

protected:
  vtkMRMLTableStorageNode() = default;
  ~vtkMRMLTableStorageNode() override = default;
  vtkMRMLTableStorageNode(const vtkMRMLTableStorageNode&) = delete;
  void operator=(const vtkMRMLTableStorageNode&) = delete;

  bool ReadDataInternal(vtkMRMLNode* node, const std::string& path) override;
  bool WriteDataInternal(vtkMRMLNode* node, const std::string& path) override;
};

#endif
