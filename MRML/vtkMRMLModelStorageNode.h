// vtkMRMLModelStorageNode: reads and writes a model's poly data as legacy
// VTK (.vtk), VTK XML (.vtp), STL, PLY or Wavefront OBJ, after 3D Slicer's
// class of the same name and tag "ModelStorage" (Slicer 4.11+ behaviour,
// Libs/MRML/Core/vtkMRMLModelStorageNode.cxx).
//
// Coordinates are RAS in memory and LPS on disk unless `coordinateSystem`
// says RAS. Files carry Slicer's marker (`SPACE=LPS` in the header, a PLY or
// OBJ comment, or the `.vtp` field array `SPACE`); a marked file is read in
// its own system, an unmarked one in this node's coordinateSystem. As in
// Slicer, after reading a marked file the node takes the file's system, so
// that saving it again keeps the file as it was; and a scene element
// without a coordinateSystem attribute is a pre-4.11 scene, whose files
// were written in RAS. Format details: Documentation/FileFormats/Models.md.
#ifndef vtkMRMLModelStorageNode_h
#define vtkMRMLModelStorageNode_h

#include "vtkMRMLStorageNode.h"

#include <vtkSmartPointer.h>

class vtkPolyData;

class vtkMRMLModelStorageNode : public vtkMRMLStorageNode
{
public:
  static vtkMRMLModelStorageNode* New();
  vtkTypeMacro(vtkMRMLModelStorageNode, vtkMRMLStorageNode);
  void PrintSelf(ostream& os, vtkIndent indent) override;

  /// Values of Slicer's vtkMRMLStorageNode::CoordinateSystemType.
  enum
  {
    CoordinateSystemRAS = 0,
    CoordinateSystemLPS = 1,
  };

  vtkMRMLNode* CreateNodeInstance() override;
  const char* GetNodeTagName() override { return "ModelStorage"; }
  /// `coordinateSystem` ("RAS" or "LPS") and `useCompression` ("1"/"0").
  void ReadXMLAttributes(const char** atts) override;
  void WriteXML(ostream& of, int indent) override;
  void Copy(vtkMRMLNode* node) override;

  /// The system of the files written, and of files read that carry no marker.
  vtkGetMacro(CoordinateSystem, int);
  void SetCoordinateSystem(int system);
  void SetCoordinateSystemToRAS() { this->SetCoordinateSystem(CoordinateSystemRAS); }
  void SetCoordinateSystemToLPS() { this->SetCoordinateSystem(CoordinateSystemLPS); }
  /// "RAS" / "LPS"; nullptr / -1 for anything else.
  static const char* GetCoordinateSystemAsString(int system);
  static int GetCoordinateSystemFromString(const char* name);

  /// Binary (.vtk, .stl, .ply) and zlib-compressed (.vtp) files when true (the
  /// default, as in Slicer); text files when false. OBJ is always text.
  vtkGetMacro(UseCompression, bool);
  vtkSetMacro(UseCompression, bool);
  vtkBooleanMacro(UseCompression, bool);

  bool CanReadInReferenceNode(vtkMRMLNode* node) override;
  std::vector<std::string> GetSupportedReadFileExtensions() const override;
  /// ".vtk" first: the extension of files the scene names on save.
  std::vector<std::string> GetSupportedWriteFileExtensions() const override;

protected:
  vtkMRMLModelStorageNode() = default;
  ~vtkMRMLModelStorageNode() override = default;

  bool ReadDataInternal(vtkMRMLNode* node, const std::string& path) override;
  bool WriteDataInternal(vtkMRMLNode* node, const std::string& path) override;

  /// Reads `path` and returns the data in file coordinates with the file's
  /// marked system (-1 when unmarked). Throws std::runtime_error on bad input.
  virtual vtkSmartPointer<vtkPolyData> ReadFileData(const std::string& path, int& markedSystem);
  /// Writes data that are already in this node's coordinate system.
  virtual void WriteFileData(vtkPolyData* fileData, const std::string& path);
  /// The system assumed when a scene element has no coordinateSystem attribute.
  virtual int GetCoordinateSystemOfLegacyScenes() const { return CoordinateSystemRAS; }

  int CoordinateSystem = CoordinateSystemLPS;
  bool UseCompression = true;
};

#endif
