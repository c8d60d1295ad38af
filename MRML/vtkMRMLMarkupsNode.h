// vtkMRMLMarkupsNode: the base of markups nodes, a list of control points,
// after 3D Slicer's class of the same name
// (Modules/Loadable/Markups/MRML/vtkMRMLMarkupsNode.h): each point has an ID
// unique in the node, a label, a description, a position (RAS mm, in the
// node's own coordinates: the parent transform maps it to world), a 3x3
// orientation, the ID of the node it was placed on, selected/locked/visible
// flags and Slicer's position status (undefined, preview, defined, missing).
// Event numbers and call data (int* index, nullptr for "several points") are
// Slicer's; ModifiedEvent is fired as well whenever the points change.
#ifndef vtkMRMLMarkupsNode_h
#define vtkMRMLMarkupsNode_h

#include "vtkMRMLDisplayableNode.h"

#include <string>
#include <vector>

class vtkAbstractTransform;
class vtkMRMLMarkupsDisplayNode;

class vtkMRMLMarkupsNode : public vtkMRMLDisplayableNode
{
public:
  vtkTypeMacro(vtkMRMLMarkupsNode, vtkMRMLDisplayableNode);
  void PrintSelf(ostream& os, vtkIndent indent) override;

  enum
  {
    LockModifiedEvent = 19000,
    LabelFormatModifiedEvent,
    PointAddedEvent,
    PointRemovedEvent,
    PointPositionDefinedEvent,
    PointPositionUndefinedEvent,
    PointPositionMissingEvent,
    PointPositionNonMissingEvent,
    PointModifiedEvent,
    PointStartInteractionEvent,
    PointEndInteractionEvent,
    CenterOfRotationModifiedEvent,
    FixedNumberOfControlPointsModifiedEvent,
    PointAboutToBeRemovedEvent,
  };

  /// Placement status of a control point (Slicer's values and names).
  enum
  {
    PositionUndefined = 0,
    PositionPreview,
    PositionDefined,
    PositionMissing,
    PositionStatus_Last
  };
  /// "undefined", "preview", "defined", "missing"; "" for an unknown value.
  static const char* GetPositionStatusAsString(int status);
  /// -1 for an unknown name.
  static int GetPositionStatusFromString(const std::string& name);

  struct ControlPoint
  {
    std::string ID;
    std::string Label;
    std::string Description;
    std::string AssociatedNodeID;
    double Position[3] = { 0.0, 0.0, 0.0 };
    /// Row major; the columns are the point's x, y and z axes (Slicer's layout).
    double OrientationMatrix[9] = { 1, 0, 0, 0, 1, 0, 0, 0, 1 };
    bool Selected = true;
    bool Locked = false;
    bool Visibility = true;
    int PositionStatus = PositionDefined;
  };

  /// Slicer's markups type name as written in `.mrk.json` ("Fiducial", "Line", ...).
  virtual const char* GetMarkupType() const = 0;
  /// The name prefix Slicer gives new nodes of this type ("F" for fiducials).
  virtual const char* GetDefaultNodeNamePrefix() const = 0;

  void ReadXMLAttributes(const char** atts) override;
  void WriteXML(ostream& of, int indent) override;
  /// Deep copies the control points and the list properties.
  void Copy(vtkMRMLNode* node) override;
  /// "4 control points (3 defined)".
  std::string GetContentSummary() override;

  bool CanApplyNonLinearTransforms() const override { return true; }
  /// Moves every position; orientations follow the transform's local rotation.
  bool ApplyTransform(vtkAbstractTransform* transform) override;
  std::string GetDefaultStorageNodeClassName() const override { return "vtkMRMLMarkupsJsonStorageNode"; }
  std::string GetDefaultDisplayNodeClassName() const override { return "vtkMRMLMarkupsDisplayNode"; }
  /// A markups file is written even for an empty list, as Slicer does.
  bool HasDataToStore() const override { return true; }
  /// The first display node when it is a markups display node, else nullptr.
  vtkMRMLMarkupsDisplayNode* GetMarkupsDisplayNode() const;

  // --- control points ---
  int GetNumberOfControlPoints() const { return static_cast<int>(this->ControlPoints.size()); }
  int GetNumberOfDefinedControlPoints() const;
  /// Read-only access; nullptr when `n` is out of range.
  const ControlPoint* GetNthControlPoint(int n) const;
  const std::vector<ControlPoint>& GetControlPoints() const { return this->ControlPoints; }

  /// Adds a defined point; an empty label is generated from the label format.
  /// Returns its index, or -1 (node unchanged) when the position is not
  /// finite or the list is full.
  int AddControlPoint(const double position[3], const std::string& label = std::string());
  /// Adds a copy of `point`. An empty or taken ID is replaced by a new one;
  /// an empty label is generated when `autoLabel` is set.
  int AddControlPoint(const ControlPoint& point, bool autoLabel = true);
  /// Replaces all points at once (one PointRemovedEvent/PointAddedEvent pair).
  /// Empty IDs are generated. Returns false, changing nothing, when two points
  /// share an ID, a value is not finite, a status is unknown, or the list would
  /// be longer than the maximum.
  bool SetControlPoints(const std::vector<ControlPoint>& points);
  void RemoveNthControlPoint(int n);
  void RemoveAllControlPoints();

  /// Position in the node's coordinates. False (zeros) when `n` is out of range.
  bool GetNthControlPointPosition(int n, double position[3]) const;
  /// Position in world (RAS) coordinates, through the transform hierarchy.
  bool GetNthControlPointPositionWorld(int n, double worldPosition[3]) const;
  /// Sets the position and status (defined unless told otherwise).
  void SetNthControlPointPosition(int n, const double position[3], int positionStatus = PositionDefined);
  void SetNthControlPointPosition(int n, double x, double y, double z, int positionStatus = PositionDefined);
  void SetNthControlPointPositionWorld(int n, const double worldPosition[3], int positionStatus = PositionDefined);
  /// PositionUndefined (with an error) when `n` is out of range.
  int GetNthControlPointPositionStatus(int n) const;
  void UnsetNthControlPointPosition(int n);
  void SetNthControlPointPositionMissing(int n);

  bool GetNthControlPointOrientationMatrix(int n, double orientation[9]) const;
  void SetNthControlPointOrientationMatrix(int n, const double orientation[9]);

  std::string GetNthControlPointID(int n) const;
  /// -1 when no point has that ID.
  int GetNthControlPointIndexByID(const std::string& id) const;
  /// The first point with that label, or -1.
  int GetControlPointIndexByLabel(const std::string& label) const;

  std::string GetNthControlPointLabel(int n) const;
  void SetNthControlPointLabel(int n, const std::string& label);
  std::string GetNthControlPointDescription(int n) const;
  void SetNthControlPointDescription(int n, const std::string& description);
  std::string GetNthControlPointAssociatedNodeID(int n) const;
  void SetNthControlPointAssociatedNodeID(int n, const std::string& id);
  bool GetNthControlPointSelected(int n) const;
  void SetNthControlPointSelected(int n, bool selected);
  bool GetNthControlPointLocked(int n) const;
  void SetNthControlPointLocked(int n, bool locked);
  bool GetNthControlPointVisibility(int n) const;
  void SetNthControlPointVisibility(int n, bool visible);

  // --- list properties ---
  /// Locked lists should not be edited in views (a user-interface hint, as in Slicer).
  bool GetLocked() const { return this->Locked; }
  void SetLocked(bool locked);
  /// printf-like: %N is the node name, %d (or %03d...) the point number.
  const std::string& GetControlPointLabelFormat() const { return this->ControlPointLabelFormat; }
  void SetControlPointLabelFormat(const std::string& format);
  /// The label a new point numbered `number` gets.
  std::string GenerateControlPointLabel(int number) const;
  /// Numbers new point IDs and labels; never decreases, so IDs stay unique.
  int GetLastUsedControlPointNumber() const { return this->LastUsedControlPointNumber; }
  void SetLastUsedControlPointNumber(int number);
  /// 0 means unlimited. Adding beyond it fails; existing points are kept.
  int GetMaximumNumberOfControlPoints() const { return this->MaximumNumberOfControlPoints; }
  void SetMaximumNumberOfControlPoints(int maximum);

protected:
  vtkMRMLMarkupsNode() = default;
  ~vtkMRMLMarkupsNode() override = default;
  vtkMRMLMarkupsNode(const vtkMRMLMarkupsNode&) = delete;
  void operator=(const vtkMRMLMarkupsNode&) = delete;

  ControlPoint* GetPoint(int n, const char* caller);
  const ControlPoint* GetPoint(int n, const char* caller) const;
  std::string GenerateUniqueControlPointID();
  void PointModified(int n);
  /// Fires the defined/undefined and missing/non-missing events of a status change.
  void StatusChanged(int n, int oldStatus, int newStatus);

  std::vector<ControlPoint> ControlPoints;
  bool Locked = false;
  std::string ControlPointLabelFormat = "%N-%d";
  int LastUsedControlPointNumber = 0;
  int MaximumNumberOfControlPoints = 0;
};

#endif
