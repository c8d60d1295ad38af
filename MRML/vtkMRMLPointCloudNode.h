// vtkMRMLPointCloudNode: measured points (RAS millimetres) with optional
// normals, per-point RGB colours and per-point timestamps in seconds, such as
// a pointer trace or a dense stereo reconstruction. Held, as Slicer holds
// point sets in model nodes, as a vtkPolyData with one vertex cell per point:
// the point data arrays "Normals", "RGB" (unsigned char, 3 components, the
// active scalars) and "Timestamp" (double).
//
// It derives from vtkMRMLModelNode so that it is drawn, transformed,
// hardened and copied as a model is, and so that its .vtp/.ply files open in
// Slicer as models. Consequence: GetNodesByClass("vtkMRMLModelNode") returns
// point clouds too; ask for "vtkMRMLPointCloudNode" or test IsA() to tell
// them apart. Tag "PointCloud" (Slicer has no such node; it skips the element).
#ifndef vtkMRMLPointCloudNode_h
#define vtkMRMLPointCloudNode_h

#include "vtkMRMLModelNode.h"

class vtkDataArray;
class vtkDoubleArray;
class vtkPoints;
class vtkUnsignedCharArray;

class vtkMRMLPointCloudNode : public vtkMRMLModelNode
{
public:
  static vtkMRMLPointCloudNode* New();
  vtkTypeMacro(vtkMRMLPointCloudNode, vtkMRMLModelNode);
  void PrintSelf(ostream& os, vtkIndent indent) override;

  vtkMRMLNode* CreateNodeInstance() override;
  const char* GetNodeTagName() override { return "PointCloud"; }
  std::string GetDefaultStorageNodeClassName() const override { return "vtkMRMLPointCloudStorageNode"; }

  static const char* GetTimestampArrayName() { return "Timestamp"; }
  static const char* GetColorArrayName() { return "RGB"; }

  /// Replaces all points by a copy of `points`, one vertex cell each; normals,
  /// colours and timestamps are dropped (their lengths would no longer match).
  void SetPoints(vtkPoints* points);
  /// The points, or nullptr when the cloud is empty.
  vtkPoints* GetPoints() const;
  /// Appends a point acquired at `timestamp` seconds. The other per-point
  /// arrays stay in step: the new point's normal and colour are zero, and a
  /// cloud that had no timestamps gets them, 0 for the earlier points.
  vtkIdType AddPoint(double x, double y, double z, double timestamp);
  bool GetPoint(vtkIdType index, double point[3]) const;
  void RemoveAllPoints();

  /// Per-point arrays, nullptr when absent. The setters copy the array and
  /// refuse (return false) one whose length or component count does not fit.
  vtkDataArray* GetNormals() const;
  bool SetNormals(vtkDataArray* normals);
  vtkUnsignedCharArray* GetColors() const;
  bool SetColors(vtkUnsignedCharArray* colors);
  vtkDoubleArray* GetTimestamps() const;
  bool SetTimestamps(vtkDoubleArray* timestamps);
  /// NaN when the cloud has no timestamps or `index` is out of range.
  double GetTimestamp(vtkIdType index) const;

protected:
  vtkMRMLPointCloudNode() = default;
  ~vtkMRMLPointCloudNode() override = default;

  /// The poly data, created (empty, double precision) if there is none.
  vtkPolyData* GetOrCreatePolyData();
};

#endif
