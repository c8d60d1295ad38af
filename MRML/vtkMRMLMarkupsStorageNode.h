// vtkMRMLMarkupsStorageNode: what the markups storage nodes share, after
// Slicer's vtkMRMLMarkupsStorageNode: the coordinate system of the file.
// Points are RAS in memory; files are written in LPS by default, as Slicer
// 4.11 and later do (LPS: x and y change sign). Reading a file sets the
// coordinate system to the file's, so that saving again keeps its convention.
#ifndef vtkMRMLMarkupsStorageNode_h
#define vtkMRMLMarkupsStorageNode_h

#include "vtkMRMLStorageNode.h"

#include <string>

class vtkMRMLMarkupsStorageNode : public vtkMRMLStorageNode
{
public:
  vtkTypeMacro(vtkMRMLMarkupsStorageNode, vtkMRMLStorageNode);
  void PrintSelf(ostream& os, vtkIndent indent) override;

  /// Slicer's vtkMRMLStorageNode::CoordinateSystemType values.
  enum
  {
    CoordinateSystemRAS = 0,
    CoordinateSystemLPS = 1
  };
  static const char* GetCoordinateSystemAsString(int system);
  /// "RAS"/"LPS" or Slicer's older numeric spelling "0"/"1"; -1 otherwise.
  static int GetCoordinateSystemFromString(const std::string& name);

  int GetCoordinateSystem() const { return this->CoordinateSystem; }
  /// Values other than RAS and LPS are refused (with an error).
  void SetCoordinateSystem(int system);
  void UseLPSOn() { this->SetCoordinateSystem(CoordinateSystemLPS); }
  void UseRASOn() { this->SetCoordinateSystem(CoordinateSystemRAS); }

  bool CanReadInReferenceNode(vtkMRMLNode* node) override;
  void ReadXMLAttributes(const char** atts) override;
  void WriteXML(ostream& of, int indent) override;
  void Copy(vtkMRMLNode* node) override;

protected:
  vtkMRMLMarkupsStorageNode() = default;
  ~vtkMRMLMarkupsStorageNode() override = default;
  vtkMRMLMarkupsStorageNode(const vtkMRMLMarkupsStorageNode&) = delete;
  void operator=(const vtkMRMLMarkupsStorageNode&) = delete;

  int CoordinateSystem = CoordinateSystemLPS;
};

#endif
