// vtkMRMLStorageNode: reads and writes one storable node's data to a file, as
// Slicer's storage nodes do. Writing is atomic: data go to a temporary file in
// the target folder, which replaces the old file by rename only once complete,
// so a failed or interrupted write never damages what was on disk.
#ifndef vtkMRMLStorageNode_h
#define vtkMRMLStorageNode_h

#include "vtkMRMLNode.h"

#include <string>
#include <vector>

class vtkMRMLStorableNode;

class vtkMRMLStorageNode : public vtkMRMLNode
{
public:
  vtkTypeMacro(vtkMRMLStorageNode, vtkMRMLNode);
  void PrintSelf(ostream& os, vtkIndent indent) override;

  void ReadXMLAttributes(const char** atts) override;
  void WriteXML(ostream& of, int indent) override;
  void Copy(vtkMRMLNode* node) override;

  /// The file name as set: absolute, or relative to the scene's root directory.
  const std::string& GetFileName() const { return this->FileName; }
  void SetFileName(const std::string& fileName);
  /// The file name resolved against the scene's root directory.
  std::string GetAbsoluteFilePath() const;

  /// Reads the file into `node`. Returns false with GetErrorMessage() naming
  /// the file and what was wrong; `node` keeps its previous data then.
  bool ReadData(vtkMRMLNode* node);
  /// Writes `node` atomically to the file name.
  bool WriteData(vtkMRMLNode* node);
  /// Writes `node` to exactly `path` (no temporary file); used by the scene,
  /// which stages all files of a save before renaming any of them.
  bool WriteDataToPath(vtkMRMLNode* node, const std::string& path);
  /// Reads from `path`, keeping this node's file name untouched.
  bool ReadDataFromPath(vtkMRMLNode* node, const std::string& path);

  virtual bool CanReadInReferenceNode(vtkMRMLNode* node) = 0;
  /// Lower-case extensions with the leading dot (".vtk", ".nii.gz", ".mrk.json").
  virtual std::vector<std::string> GetSupportedReadFileExtensions() const = 0;
  virtual std::vector<std::string> GetSupportedWriteFileExtensions() const = 0;
  virtual std::string GetDefaultWriteFileExtension() const;
  /// True when `path` ends with one of the supported read (or write) extensions.
  bool SupportsReadingFile(const std::string& path) const;
  bool SupportsWritingFile(const std::string& path) const;

  const std::string& GetErrorMessage() const { return this->ErrorMessage; }

  /// The longest extension of `path` found in `candidates` (lower case), or "".
  static std::string MatchExtension(const std::string& path, const std::vector<std::string>& candidates);
  /// The file's extension as Slicer sees it: ".nii.gz", ".mrk.json", ".seg.nrrd", else the last one.
  static std::string GetLowercaseExtension(const std::string& path);

protected:
  vtkMRMLStorageNode() = default;
  ~vtkMRMLStorageNode() override = default;

  /// Subclasses read `path` into `node`; they throw std::runtime_error (or
  /// return false after SetErrorMessage) on a problem. `node` must be left
  /// unchanged on failure: read into new objects, then swap.
  virtual bool ReadDataInternal(vtkMRMLNode* node, const std::string& path) = 0;
  virtual bool WriteDataInternal(vtkMRMLNode* node, const std::string& path) = 0;

  void SetErrorMessage(const std::string& message) { this->ErrorMessage = message; }

  std::string FileName;
  std::string ErrorMessage;
};

#endif
