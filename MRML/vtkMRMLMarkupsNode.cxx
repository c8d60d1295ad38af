#include "vtkMRMLMarkupsNode.h"

#include "vtkMRMLDisplayNode.h"
#include "vtkMRMLXMLHelpers.h"

#include <vtkAbstractTransform.h>
#include <vtkGeneralTransform.h>
#include <vtkMath.h>
#include <vtkNew.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstring>
#include <set>
#include <stdexcept>

namespace
{
bool AllFinite(const double* v, int n)
{
  for (int i = 0; i < n; ++i)
  {
    if (!std::isfinite(v[i]))
    {
      return false;
    }
  }
  return true;
}

bool IsValidPoint(const vtkMRMLMarkupsNode::ControlPoint& p)
{
  return AllFinite(p.Position, 3) && AllFinite(p.OrientationMatrix, 9) && p.PositionStatus >= 0 &&
    p.PositionStatus < vtkMRMLMarkupsNode::PositionStatus_Last;
}

// The point's axes after `transform` at its position: the transform's local
// derivative applied to each axis, then the nearest orthonormal frame, so that
// a warp or a scale leaves a rotation. The old frame is kept where the
// derivative is degenerate.
void TransformOrientation(vtkAbstractTransform* transform, const double position[3], double orientation[9])
{
  double axes[3][3];
  for (int c = 0; c < 3; ++c)
  {
    double axis[3] = { orientation[c], orientation[3 + c], orientation[6 + c] };
    double out[3];
    transform->TransformVectorAtPoint(position, axis, out);
    for (int r = 0; r < 3; ++r)
    {
      axes[r][c] = out[r];
    }
  }
  if (std::fabs(vtkMath::Determinant3x3(axes)) < 1e-12)
  {
    return;
  }
  double frame[3][3];
  vtkMath::Orthogonalize3x3(axes, frame);
  double flat[9];
  for (int r = 0; r < 3; ++r)
  {
    for (int c = 0; c < 3; ++c)
    {
      flat[3 * r + c] = frame[r][c];
    }
  }
  if (AllFinite(flat, 9))
  {
    std::memcpy(orientation, flat, sizeof(flat));
  }
}
} // namespace

const char* vtkMRMLMarkupsNode::GetPositionStatusAsString(int status)
{
  switch (status)
  {
    case PositionUndefined: return "undefined";
    case PositionPreview: return "preview";
    case PositionDefined: return "defined";
    case PositionMissing: return "missing";
    default: return "";
  }
}

int vtkMRMLMarkupsNode::GetPositionStatusFromString(const std::string& name)
{
  for (int s = 0; s < PositionStatus_Last; ++s)
  {
    if (name == GetPositionStatusAsString(s))
    {
      return s;
    }
  }
  return -1;
}

vtkMRMLMarkupsDisplayNode* vtkMRMLMarkupsNode::GetMarkupsDisplayNode() const
{
  return vtkMRMLMarkupsDisplayNode::SafeDownCast(this->GetDisplayNode());
}

// --- access ---

vtkMRMLMarkupsNode::ControlPoint* vtkMRMLMarkupsNode::GetPoint(int n, const char* caller)
{
  if (n < 0 || n >= this->GetNumberOfControlPoints())
  {
    vtkErrorMacro(<< caller << ": control point index " << n << " is out of range (" << this->GetNumberOfControlPoints()
                  << " points)");
    return nullptr;
  }
  return &this->ControlPoints[static_cast<size_t>(n)];
}

const vtkMRMLMarkupsNode::ControlPoint* vtkMRMLMarkupsNode::GetPoint(int n, const char* caller) const
{
  return const_cast<vtkMRMLMarkupsNode*>(this)->GetPoint(n, caller);
}

const vtkMRMLMarkupsNode::ControlPoint* vtkMRMLMarkupsNode::GetNthControlPoint(int n) const
{
  if (n < 0 || n >= this->GetNumberOfControlPoints())
  {
    return nullptr;
  }
  return &this->ControlPoints[static_cast<size_t>(n)];
}

int vtkMRMLMarkupsNode::GetNumberOfDefinedControlPoints() const
{
  int count = 0;
  for (const auto& p : this->ControlPoints)
  {
    count += p.PositionStatus == PositionDefined ? 1 : 0;
  }
  return count;
}

// --- adding and removing ---

std::string vtkMRMLMarkupsNode::GenerateUniqueControlPointID()
{
  std::string id;
  do
  {
    id = std::to_string(++this->LastUsedControlPointNumber);
  } while (this->GetNthControlPointIndexByID(id) >= 0);
  return id;
}

std::string vtkMRMLMarkupsNode::GenerateControlPointLabel(int number) const
{
  // Only %N, %% and %d with an optional zero flag and width are expanded: the
  // format comes from files, so it is never handed to printf.
  const std::string& f = this->ControlPointLabelFormat;
  std::string out;
  for (size_t i = 0; i < f.size(); ++i)
  {
    if (f[i] != '%' || i + 1 >= f.size())
    {
      out += f[i];
      continue;
    }
    size_t j = i + 1;
    if (f[j] == 'N')
    {
      out += this->Name ? this->Name : "";
      i = j;
      continue;
    }
    if (f[j] == '%')
    {
      out += '%';
      i = j;
      continue;
    }
    bool zero = f[j] == '0';
    if (zero)
    {
      ++j;
    }
    int width = 0;
    while (j < f.size() && std::isdigit(static_cast<unsigned char>(f[j])) && width < 100)
    {
      width = width * 10 + (f[j] - '0');
      ++j;
    }
    if (j < f.size() && f[j] == 'd')
    {
      std::string digits = std::to_string(number < 0 ? -static_cast<long long>(number) : number);
      std::string sign = number < 0 ? "-" : "";
      width = std::min(width, 32);
      while (static_cast<int>(sign.size() + digits.size()) < width)
      {
        digits.insert(digits.begin(), zero ? '0' : ' ');
      }
      out += sign + digits;
      i = j;
      continue;
    }
    out += f[i];
  }
  return out;
}

int vtkMRMLMarkupsNode::AddControlPoint(const double position[3], const std::string& label)
{
  ControlPoint p;
  p.Position[0] = position[0];
  p.Position[1] = position[1];
  p.Position[2] = position[2];
  p.Label = label;
  return this->AddControlPoint(p, true);
}

int vtkMRMLMarkupsNode::AddControlPoint(const ControlPoint& point, bool autoLabel)
{
  if (!IsValidPoint(point))
  {
    vtkErrorMacro("AddControlPoint: the position or orientation is not finite, or the status is unknown");
    return -1;
  }
  if (this->MaximumNumberOfControlPoints > 0 && this->GetNumberOfControlPoints() >= this->MaximumNumberOfControlPoints)
  {
    vtkErrorMacro("AddControlPoint: the list is full (" << this->MaximumNumberOfControlPoints << " points)");
    return -1;
  }
  ControlPoint p = point;
  if (p.ID.empty() || this->GetNthControlPointIndexByID(p.ID) >= 0)
  {
    p.ID = this->GenerateUniqueControlPointID();
  }
  else
  {
    ++this->LastUsedControlPointNumber;
  }
  if (p.Label.empty() && autoLabel)
  {
    p.Label = this->GenerateControlPointLabel(this->LastUsedControlPointNumber);
  }
  this->ControlPoints.push_back(p);
  int index = this->GetNumberOfControlPoints() - 1;
  this->InvokeEvent(PointAddedEvent, &index);
  if (p.PositionStatus == PositionDefined)
  {
    this->InvokeEvent(PointPositionDefinedEvent, &index);
  }
  this->Modified();
  return index;
}

bool vtkMRMLMarkupsNode::SetControlPoints(const std::vector<ControlPoint>& points)
{
  if (this->MaximumNumberOfControlPoints > 0 &&
    points.size() > static_cast<size_t>(this->MaximumNumberOfControlPoints))
  {
    return false;
  }
  std::set<std::string> ids;
  for (const auto& p : points)
  {
    if (!IsValidPoint(p) || (!p.ID.empty() && !ids.insert(p.ID).second))
    {
      return false;
    }
  }
  std::vector<ControlPoint> copy = points;
  for (auto& p : copy)
  {
    if (p.ID.empty())
    {
      do
      {
        p.ID = std::to_string(++this->LastUsedControlPointNumber);
      } while (ids.count(p.ID));
      ids.insert(p.ID);
    }
  }
  bool hadPoints = !this->ControlPoints.empty();
  if (hadPoints)
  {
    this->InvokeEvent(PointAboutToBeRemovedEvent, nullptr);
  }
  this->ControlPoints.swap(copy);
  if (hadPoints)
  {
    this->InvokeEvent(PointRemovedEvent, nullptr);
  }
  if (!this->ControlPoints.empty())
  {
    this->InvokeEvent(PointAddedEvent, nullptr);
  }
  this->Modified();
  return true;
}

void vtkMRMLMarkupsNode::RemoveNthControlPoint(int n)
{
  if (!this->GetPoint(n, "RemoveNthControlPoint"))
  {
    return;
  }
  int index = n;
  this->InvokeEvent(PointAboutToBeRemovedEvent, &index);
  bool wasDefined = this->ControlPoints[static_cast<size_t>(n)].PositionStatus == PositionDefined;
  this->ControlPoints.erase(this->ControlPoints.begin() + n);
  this->InvokeEvent(PointRemovedEvent, &index);
  if (wasDefined)
  {
    this->InvokeEvent(PointPositionUndefinedEvent, &index);
  }
  this->Modified();
}

void vtkMRMLMarkupsNode::RemoveAllControlPoints()
{
  if (this->ControlPoints.empty())
  {
    return;
  }
  this->InvokeEvent(PointAboutToBeRemovedEvent, nullptr);
  this->ControlPoints.clear();
  this->InvokeEvent(PointRemovedEvent, nullptr);
  this->Modified();
}

void vtkMRMLMarkupsNode::PointModified(int n)
{
  int index = n;
  this->InvokeEvent(PointModifiedEvent, &index);
  this->Modified();
}

void vtkMRMLMarkupsNode::StatusChanged(int n, int oldStatus, int newStatus)
{
  if (oldStatus == newStatus)
  {
    return;
  }
  int index = n;
  if (newStatus == PositionDefined)
  {
    this->InvokeEvent(PointPositionDefinedEvent, &index);
  }
  else if (oldStatus == PositionDefined)
  {
    this->InvokeEvent(PointPositionUndefinedEvent, &index);
  }
  if (newStatus == PositionMissing)
  {
    this->InvokeEvent(PointPositionMissingEvent, &index);
  }
  else if (oldStatus == PositionMissing)
  {
    this->InvokeEvent(PointPositionNonMissingEvent, &index);
  }
}

// --- positions ---

bool vtkMRMLMarkupsNode::GetNthControlPointPosition(int n, double position[3]) const
{
  const ControlPoint* p = this->GetNthControlPoint(n);
  for (int i = 0; i < 3; ++i)
  {
    position[i] = p ? p->Position[i] : 0.0;
  }
  return p != nullptr;
}

bool vtkMRMLMarkupsNode::GetNthControlPointPositionWorld(int n, double worldPosition[3]) const
{
  double local[3];
  if (!this->GetNthControlPointPosition(n, local))
  {
    worldPosition[0] = worldPosition[1] = worldPosition[2] = 0.0;
    return false;
  }
  vtkNew<vtkGeneralTransform> toWorld;
  this->GetParentTransformToWorld(toWorld);
  toWorld->TransformPoint(local, worldPosition);
  return true;
}

void vtkMRMLMarkupsNode::SetNthControlPointPosition(int n, const double position[3], int positionStatus)
{
  ControlPoint* p = this->GetPoint(n, "SetNthControlPointPosition");
  if (!p)
  {
    return;
  }
  if (!AllFinite(position, 3) || positionStatus < 0 || positionStatus >= PositionStatus_Last)
  {
    vtkErrorMacro("SetNthControlPointPosition: the position is not finite or the status is unknown");
    return;
  }
  if (p->Position[0] == position[0] && p->Position[1] == position[1] && p->Position[2] == position[2] &&
    p->PositionStatus == positionStatus)
  {
    return;
  }
  int oldStatus = p->PositionStatus;
  p->Position[0] = position[0];
  p->Position[1] = position[1];
  p->Position[2] = position[2];
  p->PositionStatus = positionStatus;
  this->StatusChanged(n, oldStatus, positionStatus);
  this->PointModified(n);
}

void vtkMRMLMarkupsNode::SetNthControlPointPosition(int n, double x, double y, double z, int positionStatus)
{
  double p[3] = { x, y, z };
  this->SetNthControlPointPosition(n, p, positionStatus);
}

void vtkMRMLMarkupsNode::SetNthControlPointPositionWorld(int n, const double worldPosition[3], int positionStatus)
{
  vtkNew<vtkGeneralTransform> fromWorld;
  this->GetParentTransformToWorld(fromWorld);
  fromWorld->Inverse();
  double local[3];
  fromWorld->TransformPoint(worldPosition, local);
  this->SetNthControlPointPosition(n, local, positionStatus);
}

int vtkMRMLMarkupsNode::GetNthControlPointPositionStatus(int n) const
{
  const ControlPoint* p = this->GetPoint(n, "GetNthControlPointPositionStatus");
  return p ? p->PositionStatus : static_cast<int>(PositionUndefined);
}

void vtkMRMLMarkupsNode::UnsetNthControlPointPosition(int n)
{
  // Slicer keeps no coordinates for a point that is not placed.
  const double zero[3] = { 0, 0, 0 };
  this->SetNthControlPointPosition(n, zero, PositionUndefined);
}

void vtkMRMLMarkupsNode::SetNthControlPointPositionMissing(int n)
{
  const double zero[3] = { 0, 0, 0 };
  this->SetNthControlPointPosition(n, zero, PositionMissing);
}

bool vtkMRMLMarkupsNode::GetNthControlPointOrientationMatrix(int n, double orientation[9]) const
{
  const ControlPoint* p = this->GetNthControlPoint(n);
  static const double identity[9] = { 1, 0, 0, 0, 1, 0, 0, 0, 1 };
  std::memcpy(orientation, p ? p->OrientationMatrix : identity, sizeof(double) * 9);
  return p != nullptr;
}

void vtkMRMLMarkupsNode::SetNthControlPointOrientationMatrix(int n, const double orientation[9])
{
  ControlPoint* p = this->GetPoint(n, "SetNthControlPointOrientationMatrix");
  if (!p)
  {
    return;
  }
  if (!AllFinite(orientation, 9))
  {
    vtkErrorMacro("SetNthControlPointOrientationMatrix: the matrix is not finite");
    return;
  }
  if (std::memcmp(p->OrientationMatrix, orientation, sizeof(double) * 9) == 0)
  {
    return;
  }
  std::memcpy(p->OrientationMatrix, orientation, sizeof(double) * 9);
  this->PointModified(n);
}

bool vtkMRMLMarkupsNode::ApplyTransform(vtkAbstractTransform* transform)
{
  if (!transform)
  {
    return false;
  }
  if (this->ControlPoints.empty())
  {
    return true;
  }
  std::vector<ControlPoint> moved = this->ControlPoints;
  for (auto& p : moved)
  {
    double out[3];
    transform->TransformPoint(p.Position, out);
    if (!AllFinite(out, 3))
    {
      vtkErrorMacro("ApplyTransform: the transform maps control point '" << p.Label << "' to a non-finite position");
      return false;
    }
    TransformOrientation(transform, p.Position, p.OrientationMatrix);
    std::memcpy(p.Position, out, sizeof(out));
  }
  this->ControlPoints.swap(moved);
  this->InvokeEvent(PointModifiedEvent, nullptr);
  this->Modified();
  return true;
}

// --- per-point properties ---

std::string vtkMRMLMarkupsNode::GetNthControlPointID(int n) const
{
  const ControlPoint* p = this->GetNthControlPoint(n);
  return p ? p->ID : std::string();
}

int vtkMRMLMarkupsNode::GetNthControlPointIndexByID(const std::string& id) const
{
  for (size_t i = 0; i < this->ControlPoints.size(); ++i)
  {
    if (this->ControlPoints[i].ID == id)
    {
      return static_cast<int>(i);
    }
  }
  return -1;
}

int vtkMRMLMarkupsNode::GetControlPointIndexByLabel(const std::string& label) const
{
  for (size_t i = 0; i < this->ControlPoints.size(); ++i)
  {
    if (this->ControlPoints[i].Label == label)
    {
      return static_cast<int>(i);
    }
  }
  return -1;
}

#define LAPNAV_MARKUPS_POINT_PROPERTY(Name, Member, Type, Default)                                              \
  Type vtkMRMLMarkupsNode::GetNthControlPoint##Name(int n) const                                               \
  {                                                                                                            \
    const ControlPoint* p = this->GetNthControlPoint(n);                                                       \
    return p ? p->Member : Default;                                                                            \
  }

LAPNAV_MARKUPS_POINT_PROPERTY(Label, Label, std::string, std::string())
LAPNAV_MARKUPS_POINT_PROPERTY(Description, Description, std::string, std::string())
LAPNAV_MARKUPS_POINT_PROPERTY(AssociatedNodeID, AssociatedNodeID, std::string, std::string())
LAPNAV_MARKUPS_POINT_PROPERTY(Selected, Selected, bool, false)
LAPNAV_MARKUPS_POINT_PROPERTY(Locked, Locked, bool, false)
LAPNAV_MARKUPS_POINT_PROPERTY(Visibility, Visibility, bool, false)
#undef LAPNAV_MARKUPS_POINT_PROPERTY

void vtkMRMLMarkupsNode::SetNthControlPointLabel(int n, const std::string& label)
{
  ControlPoint* p = this->GetPoint(n, "SetNthControlPointLabel");
  if (p && p->Label != label)
  {
    p->Label = label;
    this->PointModified(n);
  }
}

void vtkMRMLMarkupsNode::SetNthControlPointDescription(int n, const std::string& description)
{
  ControlPoint* p = this->GetPoint(n, "SetNthControlPointDescription");
  if (p && p->Description != description)
  {
    p->Description = description;
    this->PointModified(n);
  }
}

void vtkMRMLMarkupsNode::SetNthControlPointAssociatedNodeID(int n, const std::string& id)
{
  ControlPoint* p = this->GetPoint(n, "SetNthControlPointAssociatedNodeID");
  if (p && p->AssociatedNodeID != id)
  {
    p->AssociatedNodeID = id;
    this->PointModified(n);
  }
}

void vtkMRMLMarkupsNode::SetNthControlPointSelected(int n, bool selected)
{
  ControlPoint* p = this->GetPoint(n, "SetNthControlPointSelected");
  if (p && p->Selected != selected)
  {
    p->Selected = selected;
    this->PointModified(n);
  }
}

void vtkMRMLMarkupsNode::SetNthControlPointLocked(int n, bool locked)
{
  ControlPoint* p = this->GetPoint(n, "SetNthControlPointLocked");
  if (p && p->Locked != locked)
  {
    p->Locked = locked;
    this->PointModified(n);
  }
}

void vtkMRMLMarkupsNode::SetNthControlPointVisibility(int n, bool visible)
{
  ControlPoint* p = this->GetPoint(n, "SetNthControlPointVisibility");
  if (p && p->Visibility != visible)
  {
    p->Visibility = visible;
    this->PointModified(n);
  }
}

// --- list properties ---

void vtkMRMLMarkupsNode::SetLocked(bool locked)
{
  if (this->Locked == locked)
  {
    return;
  }
  this->Locked = locked;
  this->InvokeEvent(LockModifiedEvent);
  this->Modified();
}

void vtkMRMLMarkupsNode::SetControlPointLabelFormat(const std::string& format)
{
  if (this->ControlPointLabelFormat == format)
  {
    return;
  }
  this->ControlPointLabelFormat = format;
  this->InvokeEvent(LabelFormatModifiedEvent);
  this->Modified();
}

void vtkMRMLMarkupsNode::SetLastUsedControlPointNumber(int number)
{
  if (this->LastUsedControlPointNumber == number || number < 0)
  {
    return;
  }
  this->LastUsedControlPointNumber = number;
  this->Modified();
}

void vtkMRMLMarkupsNode::SetMaximumNumberOfControlPoints(int maximum)
{
  maximum = std::max(0, maximum);
  if (this->MaximumNumberOfControlPoints == maximum)
  {
    return;
  }
  this->MaximumNumberOfControlPoints = maximum;
  this->Modified();
}

// --- scene file ---

void vtkMRMLMarkupsNode::ReadXMLAttributes(const char** atts)
{
  int wasModifying = this->StartModify();
  // The points live in the storage node's file, as in Slicer.
  this->RemoveAllControlPoints();
  this->Superclass::ReadXMLAttributes(atts);
  for (const char** a = atts; a && a[0] && a[1]; a += 2)
  {
    if (!std::strcmp(a[0], "locked"))
    {
      this->SetLocked(mrmlxml::ParseBool(a[0], a[1]));
    }
    else if (!std::strcmp(a[0], "controlPointLabelFormat") || !std::strcmp(a[0], "markupLabelFormat"))
    {
      this->SetControlPointLabelFormat(a[1]);
    }
    else if (!std::strcmp(a[0], "maximumNumberOfControlPoints"))
    {
      int maximum = mrmlxml::ParseInt(a[0], a[1]);
      if (maximum < 0)
      {
        throw std::runtime_error("attribute 'maximumNumberOfControlPoints': must be 0 (unlimited) or more");
      }
      this->SetMaximumNumberOfControlPoints(maximum);
    }
  }
  this->EndModify(wasModifying);
}

void vtkMRMLMarkupsNode::WriteXML(ostream& of, int indent)
{
  this->Superclass::WriteXML(of, indent);
  mrmlxml::WriteAttribute(of, indent, "locked", mrmlxml::FormatBool(this->Locked));
  mrmlxml::WriteAttribute(of, indent, "controlPointLabelFormat", this->ControlPointLabelFormat);
  if (this->MaximumNumberOfControlPoints > 0)
  {
    // A LapNav addition; Slicer ignores it.
    mrmlxml::WriteAttribute(
      of, indent, "maximumNumberOfControlPoints", std::to_string(this->MaximumNumberOfControlPoints));
  }
}

void vtkMRMLMarkupsNode::Copy(vtkMRMLNode* node)
{
  int wasModifying = this->StartModify();
  this->Superclass::Copy(node);
  if (auto* other = vtkMRMLMarkupsNode::SafeDownCast(node))
  {
    this->SetLocked(other->Locked);
    this->SetControlPointLabelFormat(other->ControlPointLabelFormat);
    this->MaximumNumberOfControlPoints = 0; // so that the copy never fails on a smaller maximum
    if (!this->SetControlPoints(other->ControlPoints))
    {
      vtkErrorMacro("Copy: the control points of the source are invalid");
    }
    this->MaximumNumberOfControlPoints = other->MaximumNumberOfControlPoints;
    this->LastUsedControlPointNumber = other->LastUsedControlPointNumber;
  }
  this->EndModify(wasModifying);
}

std::string vtkMRMLMarkupsNode::GetContentSummary()
{
  int n = this->GetNumberOfControlPoints();
  int defined = this->GetNumberOfDefinedControlPoints();
  std::string s = std::to_string(n) + (n == 1 ? " control point" : " control points");
  if (defined != n)
  {
    s += " (" + std::to_string(defined) + " defined)";
  }
  return s;
}

void vtkMRMLMarkupsNode::PrintSelf(ostream& os, vtkIndent indent)
{
  this->Superclass::PrintSelf(os, indent);
  os << indent << "MarkupType: " << this->GetMarkupType() << "\n";
  os << indent << "Locked: " << this->Locked << "\n";
  os << indent << "ControlPointLabelFormat: " << this->ControlPointLabelFormat << "\n";
  os << indent << "LastUsedControlPointNumber: " << this->LastUsedControlPointNumber << "\n";
  os << indent << "MaximumNumberOfControlPoints: " << this->MaximumNumberOfControlPoints << "\n";
  os << indent << "NumberOfControlPoints: " << this->ControlPoints.size() << "\n";
  for (const auto& p : this->ControlPoints)
  {
    os << indent.GetNextIndent() << p.ID << " '" << p.Label << "' (" << mrmlxml::FormatDoubles(p.Position, 3) << ") "
       << GetPositionStatusAsString(p.PositionStatus) << (p.Selected ? " selected" : "")
       << (p.Locked ? " locked" : "") << (p.Visibility ? "" : " hidden") << "\n";
  }
}
