#include "vtkMRMLMarkupsFiducialStorageNode.h"

#include "vtkMRMLDelimitedTextHelpers.h"
#include "vtkMRMLMarkupsNode.h"
#include "vtkMRMLXMLHelpers.h"

#include <vtkMath.h>
#include <vtkObjectFactory.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdlib>
#include <set>
#include <sstream>
#include <stdexcept>

vtkStandardNewMacro(vtkMRMLMarkupsFiducialStorageNode);

namespace
{
const std::uintmax_t MaxFileBytes = std::uintmax_t(512) << 20;

// Slicer's fixed column order.
enum Field
{
  FieldID = 0,
  FieldX,
  FieldY,
  FieldZ,
  FieldOW,
  FieldOX,
  FieldOY,
  FieldOZ,
  FieldVisibility,
  FieldSelected,
  FieldLocked,
  FieldLabel,
  FieldDescription,
  FieldAssociatedNodeID,
  NumberOfFields
};
const char* const FieldNames[NumberOfFields] = { "id", "x", "y", "z", "ow", "ox", "oy", "oz", "vis", "sel", "lock",
  "label", "desc", "associatedNodeID" };

[[noreturn]] void FailAt(long line, const std::string& what)
{
  throw std::runtime_error("line " + std::to_string(line) + ": " + what);
}

std::string Shorten(const std::string& s)
{
  return s.size() > 40 ? s.substr(0, 40) + "..." : s;
}

double ParseNumberField(const mrmltext::Record& r, int field, double defaultValue, bool required)
{
  if (field >= static_cast<int>(r.Fields.size()) || mrmltext::Trim(r.Fields[static_cast<size_t>(field)]).empty())
  {
    if (required)
    {
      FailAt(r.Line, std::string(FieldNames[field]) + " is empty");
    }
    return defaultValue;
  }
  const std::string& text = r.Fields[static_cast<size_t>(field)];
  double v = 0;
  switch (mrmltext::ParseDouble(text, v))
  {
    case mrmltext::NumberStatus::Ok: return v;
    case mrmltext::NumberStatus::NotFinite:
      FailAt(r.Line, std::string(FieldNames[field]) + " is not finite ('" + Shorten(text) + "')");
    default: FailAt(r.Line, std::string(FieldNames[field]) + " is not a number ('" + Shorten(text) + "')");
  }
}

bool ParseFlagField(const mrmltext::Record& r, int field, bool defaultValue)
{
  if (field >= static_cast<int>(r.Fields.size()) || mrmltext::Trim(r.Fields[static_cast<size_t>(field)]).empty())
  {
    return defaultValue;
  }
  long long v = 0;
  if (!mrmltext::ParseInteger(r.Fields[static_cast<size_t>(field)], v))
  {
    FailAt(r.Line, std::string(FieldNames[field]) + " must be an integer ('" +
        Shorten(r.Fields[static_cast<size_t>(field)]) + "')");
  }
  return v != 0;
}

std::string StringField(const mrmltext::Record& r, int field)
{
  return field < static_cast<int>(r.Fields.size()) ? r.Fields[static_cast<size_t>(field)] : std::string();
}

// Slicer reads fields line by line: a line break inside a label would split
// the record, so it is written as a space.
std::string StorageString(std::string s)
{
  std::replace(s.begin(), s.end(), '\n', ' ');
  std::replace(s.begin(), s.end(), '\r', ' ');
  return mrmltext::QuoteField(s, ',', false);
}

// "4.4" -> 404, "4.10.2" -> 410, "5.6" -> 506.
int VersionNumber(const std::string& version)
{
  char* end = nullptr;
  long major = std::strtol(version.c_str(), &end, 10);
  long minor = 0;
  if (end && *end == '.')
  {
    minor = std::strtol(end + 1, nullptr, 10);
  }
  return static_cast<int>(std::min(major, 1000L) * 100 + std::min(minor, 99L));
}
} // namespace

vtkMRMLNode* vtkMRMLMarkupsFiducialStorageNode::CreateNodeInstance()
{
  return vtkMRMLMarkupsFiducialStorageNode::New();
}

bool vtkMRMLMarkupsFiducialStorageNode::CanReadInReferenceNode(vtkMRMLNode* node)
{
  return node && node->IsA("vtkMRMLMarkupsFiducialNode");
}

std::vector<std::string> vtkMRMLMarkupsFiducialStorageNode::GetSupportedReadFileExtensions() const
{
  return { ".fcsv" };
}

std::vector<std::string> vtkMRMLMarkupsFiducialStorageNode::GetSupportedWriteFileExtensions() const
{
  return { ".fcsv" };
}

void vtkMRMLMarkupsFiducialStorageNode::OrientationMatrixToWXYZ(const double matrix[9], double wxyz[4])
{
  double m[3][3];
  for (int r = 0; r < 3; ++r)
  {
    for (int c = 0; c < 3; ++c)
    {
      m[r][c] = matrix[3 * r + c];
    }
  }
  double q[4];
  vtkMath::Matrix3x3ToQuaternion(m, q);
  double norm = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
  if (norm > 0)
  {
    for (double& v : q)
    {
      v /= norm;
    }
  }
  if (q[0] < 0)
  {
    for (double& v : q)
    {
      v = -v;
    }
  }
  double s = std::sqrt(q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
  if (s < 1e-15)
  {
    wxyz[0] = 0;
    wxyz[1] = 0;
    wxyz[2] = 0;
    wxyz[3] = 1;
    return;
  }
  wxyz[0] = vtkMath::DegreesFromRadians(2.0 * std::atan2(s, q[0]));
  wxyz[1] = q[1] / s;
  wxyz[2] = q[2] / s;
  wxyz[3] = q[3] / s;
}

void vtkMRMLMarkupsFiducialStorageNode::WXYZToOrientationMatrix(const double wxyz[4], double matrix[9])
{
  double norm = std::sqrt(wxyz[1] * wxyz[1] + wxyz[2] * wxyz[2] + wxyz[3] * wxyz[3]);
  static const double identity[9] = { 1, 0, 0, 0, 1, 0, 0, 0, 1 };
  if (norm < 1e-15 || wxyz[0] == 0)
  {
    std::copy(identity, identity + 9, matrix);
    return;
  }
  double half = vtkMath::RadiansFromDegrees(wxyz[0]) / 2.0;
  double q[4] = { std::cos(half), std::sin(half) * wxyz[1] / norm, std::sin(half) * wxyz[2] / norm,
    std::sin(half) * wxyz[3] / norm };
  double m[3][3];
  vtkMath::QuaternionToMatrix3x3(q, m);
  for (int r = 0; r < 3; ++r)
  {
    for (int c = 0; c < 3; ++c)
    {
      matrix[3 * r + c] = m[r][c];
    }
  }
}

bool vtkMRMLMarkupsFiducialStorageNode::ReadDataInternal(vtkMRMLNode* refNode, const std::string& path)
{
  auto* node = vtkMRMLMarkupsNode::SafeDownCast(refNode);
  std::string text = mrmltext::ReadTextFile(path, MaxFileBytes);

  std::string version;
  int system = -1;
  std::vector<vtkMRMLMarkupsNode::ControlPoint> points;
  std::set<std::string> ids;
  int maximum = node->GetMaximumNumberOfControlPoints();
  long lineNumber = 0;
  size_t start = 0;
  while (start < text.size())
  {
    size_t end = text.find('\n', start);
    if (end == std::string::npos)
    {
      end = text.size();
    }
    std::string line = text.substr(start, end - start);
    start = end + 1;
    ++lineNumber;
    if (!line.empty() && line.back() == '\r')
    {
      line.pop_back();
    }
    if (!line.empty() && line[0] == '#')
    {
      // "# key = value" header lines; other comments are skipped, as Slicer does.
      size_t eq = line.find('=');
      if (eq == std::string::npos)
      {
        continue;
      }
      std::string key = mrmltext::Trim(line.substr(1, eq - 1));
      std::string value = mrmltext::Trim(line.substr(eq + 1));
      if (key == "Markups fiducial file version")
      {
        if (value.empty() || !std::isdigit(static_cast<unsigned char>(value[0])))
        {
          FailAt(lineNumber, "unreadable file version '" + Shorten(value) + "'");
        }
        version = value;
      }
      else if (key == "CoordinateSystem")
      {
        if (value == "2" || value == "IJK")
        {
          FailAt(lineNumber, "CoordinateSystem IJK (voxel indices) is not supported; save the points as RAS or LPS");
        }
        system = GetCoordinateSystemFromString(value);
        if (system < 0)
        {
          FailAt(lineNumber, "unknown CoordinateSystem '" + Shorten(value) + "' (expected RAS, LPS, 0 or 1)");
        }
      }
      continue;
    }
    if (mrmltext::Trim(line).empty())
    {
      continue;
    }
    if (version.empty())
    {
      FailAt(lineNumber, "a control point before the '# Markups fiducial file version' line "
                         "(unversioned Slicer 3 .fcsv files are not supported)");
    }
    mrmltext::Record r = mrmltext::SplitLine(line, ',', lineNumber);
    if (r.Fields.size() < 4)
    {
      FailAt(lineNumber, "expected at least 4 fields (id,x,y,z), found " + std::to_string(r.Fields.size()));
    }
    if (maximum > 0 && points.size() >= static_cast<size_t>(maximum))
    {
      FailAt(lineNumber, "more control points than the node allows (" + std::to_string(maximum) + ")");
    }
    vtkMRMLMarkupsNode::ControlPoint p;
    p.ID = StringField(r, FieldID);
    if (!p.ID.empty() && !ids.insert(p.ID).second)
    {
      FailAt(lineNumber, "id '" + Shorten(p.ID) + "' is used twice");
    }
    for (int k = 0; k < 3; ++k)
    {
      p.Position[k] = ParseNumberField(r, FieldX + k, 0.0, true);
    }
    double wxyz[4] = { ParseNumberField(r, FieldOW, 0.0, false), ParseNumberField(r, FieldOX, 0.0, false),
      ParseNumberField(r, FieldOY, 0.0, false), ParseNumberField(r, FieldOZ, 1.0, false) };
    WXYZToOrientationMatrix(wxyz, p.OrientationMatrix);
    p.Visibility = ParseFlagField(r, FieldVisibility, true);
    p.Selected = ParseFlagField(r, FieldSelected, true);
    p.Locked = ParseFlagField(r, FieldLocked, false);
    p.Label = StringField(r, FieldLabel);
    p.Description = StringField(r, FieldDescription);
    p.AssociatedNodeID = StringField(r, FieldAssociatedNodeID);
    p.PositionStatus = vtkMRMLMarkupsNode::PositionDefined;
    points.push_back(std::move(p));
  }
  if (version.empty())
  {
    throw std::runtime_error("not a Slicer markups fiducial file: no '# Markups fiducial file version' line");
  }
  if (system < 0)
  {
    // Without the line, Slicer before 4.11 assumed RAS and later versions LPS.
    system = VersionNumber(version) < 411 ? CoordinateSystemRAS : CoordinateSystemLPS;
  }
  if (system == CoordinateSystemLPS)
  {
    for (auto& p : points)
    {
      p.Position[0] = -p.Position[0];
      p.Position[1] = -p.Position[1];
    }
  }

  if (!node->SetControlPoints(points))
  {
    throw std::runtime_error("internal error: the control points were refused");
  }
  this->SetCoordinateSystem(system);
  return true;
}

bool vtkMRMLMarkupsFiducialStorageNode::WriteDataInternal(vtkMRMLNode* refNode, const std::string& path)
{
  auto* node = vtkMRMLMarkupsNode::SafeDownCast(refNode);
  const bool lps = this->CoordinateSystem == CoordinateSystemLPS;
  std::ostringstream out;
  out << "# Markups fiducial file version = 4.11\n";
  out << "# CoordinateSystem = " << GetCoordinateSystemAsString(this->CoordinateSystem) << "\n";
  out << "# columns = ";
  for (int f = 0; f < NumberOfFields; ++f)
  {
    out << (f ? "," : "") << FieldNames[f];
  }
  out << "\n";
  for (const auto& p : node->GetControlPoints())
  {
    double s = lps ? -1.0 : 1.0;
    double wxyz[4];
    OrientationMatrixToWXYZ(p.OrientationMatrix, wxyz);
    out << StorageString(p.ID) << "," << mrmlxml::FormatDouble(s * p.Position[0]) << ","
        << mrmlxml::FormatDouble(s * p.Position[1]) << "," << mrmlxml::FormatDouble(p.Position[2]);
    for (double v : wxyz)
    {
      out << "," << mrmlxml::FormatDouble(v);
    }
    out << "," << (p.Visibility ? 1 : 0) << "," << (p.Selected ? 1 : 0) << "," << (p.Locked ? 1 : 0);
    out << "," << StorageString(p.Label) << "," << StorageString(p.Description) << ","
        << StorageString(p.AssociatedNodeID) << "\n";
  }
  mrmltext::WriteTextFile(path, out.str());
  return true;
}

void vtkMRMLMarkupsFiducialStorageNode::PrintSelf(ostream& os, vtkIndent indent)
{
  this->Superclass::PrintSelf(os, indent);
}
