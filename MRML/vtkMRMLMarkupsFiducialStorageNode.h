// vtkMRMLMarkupsFiducialStorageNode: Slicer's markups fiducial CSV file
// (`.fcsv`), as written by Slicer 4.4 to 5.x
// (Modules/Loadable/Markups/MRML/vtkMRMLMarkupsFiducialStorageNode.cxx):
//   # Markups fiducial file version = 4.11
//   # CoordinateSystem = LPS            (or 0 = RAS, 1 = LPS in older files)
//   # columns = id,x,y,z,ow,ox,oy,oz,vis,sel,lock,label,desc,associatedNodeID
//   1,-1,-2,3,0,0,0,1,1,1,0,F-1,,
// The orientation is angle (degrees) and axis, not converted between RAS and
// LPS (as in Slicer). Extra trailing columns are ignored; fields that hold a
// comma or a quote are quoted, inner quotes doubled. Position status is not
// stored: every point read is defined. See Documentation/FileFormats/Markups.md.
#ifndef vtkMRMLMarkupsFiducialStorageNode_h
#define vtkMRMLMarkupsFiducialStorageNode_h

#include "vtkMRMLMarkupsStorageNode.h"

class vtkMRMLMarkupsFiducialStorageNode : public vtkMRMLMarkupsStorageNode
{
public:
  static vtkMRMLMarkupsFiducialStorageNode* New();
  vtkTypeMacro(vtkMRMLMarkupsFiducialStorageNode, vtkMRMLMarkupsStorageNode);
  void PrintSelf(ostream& os, vtkIndent indent) override;

  vtkMRMLNode* CreateNodeInstance() override;
  const char* GetNodeTagName() override { return "MarkupsFiducialStorage"; }

  /// Point lists only (the format has no place for a markups type).
  bool CanReadInReferenceNode(vtkMRMLNode* node) override;
  /// ".fcsv".
  std::vector<std::string> GetSupportedReadFileExtensions() const override;
  std::vector<std::string> GetSupportedWriteFileExtensions() const override;

  /// Angle (degrees) and axis, as the fcsv ow,ox,oy,oz columns, from a row-major
  /// rotation matrix; the identity gives (0, 0, 0, 1) as Slicer writes it.
  static void OrientationMatrixToWXYZ(const double matrix[9], double wxyz[4]);
  static void WXYZToOrientationMatrix(const double wxyz[4], double matrix[9]);

protected:
  vtkMRMLMarkupsFiducialStorageNode() = default;
  ~vtkMRMLMarkupsFiducialStorageNode() override = default;
  vtkMRMLMarkupsFiducialStorageNode(const vtkMRMLMarkupsFiducialStorageNode&) = delete;
  void operator=(const vtkMRMLMarkupsFiducialStorageNode&) = delete;

  bool ReadDataInternal(vtkMRMLNode* node, const std::string& path) override;
  bool WriteDataInternal(vtkMRMLNode* node, const std::string& path) override;
};

#endif
