#include "vtkMRMLMarkupsJsonStorageNode.h"

#include "vtkMRMLDelimitedTextHelpers.h"
#include "vtkMRMLDisplayNode.h"
#include "vtkMRMLMarkupsNode.h"

#include <vtkObjectFactory.h>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <optional>
#include <set>
#include <stdexcept>

vtkStandardNewMacro(vtkMRMLMarkupsJsonStorageNode);

namespace
{
using Json = nlohmann::ordered_json;

// Slicer keeps the "master" URL for compatibility with Slicer < 5.1.
const char* const MarkupsSchemaURL =
  "https://raw.githubusercontent.com/slicer/slicer/master/Modules/Loadable/Markups/Resources/Schema/"
  "markups-schema-v1.0.3.json#";
// A DOM of a JSON file takes several times the file's size in memory.
const std::uintmax_t MaxFileBytes = std::uintmax_t(256) << 20;
// Markups files nest four levels deep; anything far deeper is hostile.
const int MaxNestingDepth = 64;

[[noreturn]] void Fail(const std::string& what)
{
  throw std::runtime_error(what);
}

// Slicer accepts every v1.x.y markups schema: ".*markups-schema-v1\.[0-9]+\.[0-9]+\.json#*$".
bool IsMarkupsSchema(std::string s)
{
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return std::tolower(c); });
  const std::string key = "markups-schema-v1.";
  size_t p = s.rfind(key);
  if (p == std::string::npos)
  {
    return false;
  }
  p += key.size();
  auto digits = [&](size_t& i) {
    size_t start = i;
    while (i < s.size() && std::isdigit(static_cast<unsigned char>(s[i])))
    {
      ++i;
    }
    return i > start;
  };
  if (!digits(p) || p >= s.size() || s[p] != '.')
  {
    return false;
  }
  ++p;
  if (!digits(p) || s.compare(p, 5, ".json") != 0)
  {
    return false;
  }
  p += 5;
  return s.find_first_not_of('#', p) == std::string::npos;
}

// Counts brackets outside strings: refusing a hostile depth before parsing is
// cheaper than watching every value the parser produces.
void CheckNestingDepth(const std::string& text)
{
  int depth = 0;
  bool inString = false;
  for (size_t i = 0; i < text.size(); ++i)
  {
    char c = text[i];
    if (inString)
    {
      if (c == '\\')
      {
        ++i;
      }
      else if (c == '"')
      {
        inString = false;
      }
    }
    else if (c == '"')
    {
      inString = true;
    }
    else if (c == '[' || c == '{')
    {
      if (++depth > MaxNestingDepth)
      {
        Fail("JSON nested deeper than " + std::to_string(MaxNestingDepth) + " levels");
      }
    }
    else if (c == ']' || c == '}')
    {
      --depth;
    }
  }
}

bool ReadNumbers(const Json& value, size_t count, double* out)
{
  if (!value.is_array() || value.size() != count)
  {
    return false;
  }
  for (size_t i = 0; i < count; ++i)
  {
    if (!value[i].is_number())
    {
      return false;
    }
    out[i] = value[i].get<double>();
    if (!std::isfinite(out[i]))
    {
      return false;
    }
  }
  return true;
}

std::optional<bool> OptionalBool(const Json& object, const char* key, const std::string& where)
{
  auto it = object.find(key);
  if (it == object.end())
  {
    return std::nullopt;
  }
  if (!it->is_boolean())
  {
    Fail(where + "\"" + key + "\" must be true or false");
  }
  return it->get<bool>();
}

std::optional<std::string> OptionalString(const Json& object, const char* key, const std::string& where)
{
  auto it = object.find(key);
  if (it == object.end())
  {
    return std::nullopt;
  }
  if (!it->is_string())
  {
    Fail(where + "\"" + key + "\" must be a string");
  }
  return it->get<std::string>();
}

std::optional<double> OptionalNumber(
  const Json& object, const char* key, double minimum, double maximum, const std::string& where)
{
  auto it = object.find(key);
  if (it == object.end())
  {
    return std::nullopt;
  }
  double v = it->is_number() ? it->get<double>() : std::nan("");
  if (!std::isfinite(v) || v < minimum || v > maximum)
  {
    Fail(where + "\"" + key + "\" must be a number in [" + std::to_string(minimum) + ", " + std::to_string(maximum) + "]");
  }
  return v;
}

struct DisplayProperties
{
  std::optional<bool> Visibility;
  std::optional<double> Opacity;
  std::optional<double> GlyphScale;
  std::optional<double> TextScale;
  bool HasColor = false;
  double Color[3] = { 0, 0, 0 };
  bool HasSelectedColor = false;
  double SelectedColor[3] = { 0, 0, 0 };
};

void ReadColor(const Json& display, const char* key, bool& has, double color[3])
{
  auto it = display.find(key);
  if (it == display.end())
  {
    return;
  }
  if (!ReadNumbers(*it, 3, color) || *std::min_element(color, color + 3) < 0 || *std::max_element(color, color + 3) > 1)
  {
    Fail(std::string("display: \"") + key + "\" must be 3 numbers in [0, 1]");
  }
  has = true;
}

DisplayProperties ReadDisplay(const Json& display)
{
  if (!display.is_object())
  {
    Fail("\"display\" must be an object");
  }
  DisplayProperties d;
  d.Visibility = OptionalBool(display, "visibility", "display: ");
  d.Opacity = OptionalNumber(display, "opacity", 0.0, 1.0, "display: ");
  // The display node keeps glyph scales within [0, 1000].
  d.GlyphScale = OptionalNumber(display, "glyphScale", 0.0, 1000.0, "display: ");
  d.TextScale = OptionalNumber(display, "textScale", 0.0, 1000.0, "display: ");
  ReadColor(display, "color", d.HasColor, d.Color);
  ReadColor(display, "selectedColor", d.HasSelectedColor, d.SelectedColor);
  return d;
}

// "mm", or a coded entry ["mm", "UCUM", "millimeter"]: only millimetres are
// accepted, since points would otherwise silently be off by a factor.
void CheckUnits(const Json& units)
{
  std::string code;
  if (units.is_string())
  {
    code = units.get<std::string>();
  }
  else if (units.is_array() && units.size() == 3 && units[0].is_string() && units[1].is_string())
  {
    if (units[1].get<std::string>() != "UCUM")
    {
      Fail("coordinateUnits: only UCUM codes are supported, not '" + units[1].get<std::string>() + "'");
    }
    code = units[0].get<std::string>();
  }
  else
  {
    Fail("coordinateUnits must be a string or a [code, \"UCUM\", meaning] array");
  }
  if (code != "mm")
  {
    Fail("coordinateUnits '" + code + "' is not supported (LapNav works in mm)");
  }
}
} // namespace

const char* vtkMRMLMarkupsJsonStorageNode::GetSchemaURL()
{
  return MarkupsSchemaURL;
}

vtkMRMLNode* vtkMRMLMarkupsJsonStorageNode::CreateNodeInstance()
{
  return vtkMRMLMarkupsJsonStorageNode::New();
}

std::vector<std::string> vtkMRMLMarkupsJsonStorageNode::GetSupportedReadFileExtensions() const
{
  return { ".mrk.json", ".json" };
}

std::vector<std::string> vtkMRMLMarkupsJsonStorageNode::GetSupportedWriteFileExtensions() const
{
  return { ".mrk.json", ".json" };
}

bool vtkMRMLMarkupsJsonStorageNode::ReadDataInternal(vtkMRMLNode* refNode, const std::string& path)
{
  auto* node = vtkMRMLMarkupsNode::SafeDownCast(refNode);
  std::string text = mrmltext::ReadTextFile(path, MaxFileBytes);

  CheckNestingDepth(text);
  Json doc;
  try
  {
    doc = Json::parse(text);
  }
  catch (const Json::parse_error& e)
  {
    // nlohmann's message already says "parse error at line L, column C: ...".
    std::string what = e.what();
    size_t bracket = what.find("] ");
    Fail("invalid JSON: " + (bracket == std::string::npos ? what : what.substr(bracket + 2)));
  }
  catch (const Json::exception& e)
  {
    // For example a number too large for a double.
    std::string what = e.what();
    size_t bracket = what.find("] ");
    Fail("invalid JSON: " + (bracket == std::string::npos ? what : what.substr(bracket + 2)));
  }
  text.clear();
  text.shrink_to_fit();

  if (!doc.is_object())
  {
    Fail("not a Slicer markups file: the top level is not a JSON object");
  }
  auto schema = doc.find("@schema");
  if (schema == doc.end() || !schema->is_string())
  {
    Fail("not a Slicer markups file: no \"@schema\"");
  }
  if (!IsMarkupsSchema(schema->get<std::string>()))
  {
    Fail("not a Slicer markups file: \"@schema\" is '" + schema->get<std::string>() +
      "', expected markups-schema-v1.x.y.json");
  }
  auto markups = doc.find("markups");
  if (markups == doc.end() || !markups->is_array() || markups->empty())
  {
    Fail("no \"markups\" array with at least one markup");
  }
  const Json& m = (*markups)[0];
  if (!m.is_object())
  {
    Fail("markup 1 is not an object");
  }
  std::optional<std::string> type = OptionalString(m, "type", "markup: ");
  if (!type)
  {
    Fail("markup 1 has no \"type\"");
  }
  if (*type != node->GetMarkupType())
  {
    Fail("markups type '" + *type + "' cannot be read into a " + node->GetMarkupType() + " node (" +
      node->GetClassName() + ")");
  }

  int system = CoordinateSystemLPS; // Slicer's default when the key is absent
  if (std::optional<std::string> cs = OptionalString(m, "coordinateSystem", ""))
  {
    system = *cs == "RAS" ? CoordinateSystemRAS : (*cs == "LPS" ? CoordinateSystemLPS : -1);
    if (system < 0)
    {
      Fail("coordinateSystem '" + *cs + "' is not supported (expected LPS or RAS)");
    }
  }
  if (m.contains("coordinateUnits"))
  {
    CheckUnits(m["coordinateUnits"]);
  }
  std::optional<bool> locked = OptionalBool(m, "locked", "");
  std::optional<std::string> labelFormat = OptionalString(m, "labelFormat", "");
  std::optional<std::string> name = OptionalString(m, "name", "");
  int lastUsed = -1;
  if (m.contains("lastUsedControlPointNumber"))
  {
    const Json& v = m["lastUsedControlPointNumber"];
    if (!v.is_number_integer() || v.get<long long>() < 0 || v.get<long long>() > 2147483647LL)
    {
      Fail("\"lastUsedControlPointNumber\" must be a non-negative integer");
    }
    lastUsed = v.get<int>();
  }

  auto cpIt = m.find("controlPoints");
  if (cpIt == m.end() || !cpIt->is_array())
  {
    Fail("\"controlPoints\" is missing or not an array");
  }
  const Json& cps = *cpIt;
  int maximum = node->GetMaximumNumberOfControlPoints();
  if (maximum > 0 && cps.size() > static_cast<size_t>(maximum))
  {
    Fail("the file has " + std::to_string(cps.size()) + " control points, but the node allows at most " +
      std::to_string(maximum));
  }
  std::vector<vtkMRMLMarkupsNode::ControlPoint> points;
  points.reserve(cps.size());
  std::set<std::string> ids;
  for (size_t i = 0; i < cps.size(); ++i)
  {
    const Json& c = cps[i];
    std::string where = "control point " + std::to_string(i + 1) + ": ";
    if (!c.is_object())
    {
      Fail(where + "not an object");
    }
    vtkMRMLMarkupsNode::ControlPoint p;
    p.ID = OptionalString(c, "id", where).value_or("");
    p.Label = OptionalString(c, "label", where).value_or("");
    p.Description = OptionalString(c, "description", where).value_or("");
    p.AssociatedNodeID = OptionalString(c, "associatedNodeID", where).value_or("");
    if (!p.ID.empty() && !ids.insert(p.ID).second)
    {
      Fail(where + "id '" + p.ID + "' is used twice");
    }
    p.PositionStatus = vtkMRMLMarkupsNode::PositionDefined;
    if (std::optional<std::string> status = OptionalString(c, "positionStatus", where))
    {
      p.PositionStatus = vtkMRMLMarkupsNode::GetPositionStatusFromString(*status);
      if (p.PositionStatus < 0)
      {
        Fail(where + "unknown positionStatus '" + *status + "' (expected undefined, preview, defined or missing)");
      }
    }
    auto pos = c.find("position");
    // Slicer writes "position": "" for points that are not placed.
    bool noPosition = pos == c.end() || (pos->is_string() && pos->get<std::string>().empty());
    if (noPosition)
    {
      if (p.PositionStatus == vtkMRMLMarkupsNode::PositionDefined)
      {
        Fail(where + "the position is missing but positionStatus is \"defined\"");
      }
    }
    else
    {
      if (!ReadNumbers(*pos, 3, p.Position))
      {
        Fail(where + "position must be 3 finite numbers");
      }
      if (system == CoordinateSystemLPS)
      {
        p.Position[0] = -p.Position[0];
        p.Position[1] = -p.Position[1];
      }
    }
    if (c.contains("orientation"))
    {
      if (!ReadNumbers(c["orientation"], 9, p.OrientationMatrix))
      {
        Fail(where + "orientation must be 9 finite numbers");
      }
      if (system == CoordinateSystemLPS)
      {
        // As Slicer: the first two rows change sign (the axes' x and y components).
        for (int k = 0; k < 6; ++k)
        {
          p.OrientationMatrix[k] = -p.OrientationMatrix[k];
        }
      }
    }
    p.Selected = OptionalBool(c, "selected", where).value_or(true);
    p.Locked = OptionalBool(c, "locked", where).value_or(false);
    p.Visibility = OptionalBool(c, "visibility", where).value_or(true);
    points.push_back(std::move(p));
  }

  vtkMRMLMarkupsDisplayNode* displayNode = node->GetMarkupsDisplayNode();
  std::optional<DisplayProperties> display;
  auto displayIt = m.find("display");
  if (displayIt != m.end())
  {
    DisplayProperties d = ReadDisplay(*displayIt); // validated even without a display node
    if (displayNode)
    {
      display = d;
    }
  }

  // Everything is valid: change the node.
  int wasModifying = node->StartModify();
  if (!node->SetControlPoints(points))
  {
    node->EndModify(wasModifying);
    Fail("internal error: the control points were refused");
  }
  if (locked)
  {
    node->SetLocked(*locked);
  }
  if (labelFormat)
  {
    node->SetControlPointLabelFormat(*labelFormat);
  }
  if (name && !name->empty())
  {
    node->SetName(name->c_str());
  }
  if (lastUsed > node->GetLastUsedControlPointNumber())
  {
    node->SetLastUsedControlPointNumber(lastUsed);
  }
  node->EndModify(wasModifying);

  if (display)
  {
    int wasModifyingDisplay = displayNode->StartModify();
    if (display->Visibility)
    {
      displayNode->SetVisibility(*display->Visibility);
    }
    if (display->Opacity)
    {
      displayNode->SetOpacity(*display->Opacity);
    }
    if (display->HasColor)
    {
      displayNode->SetColor(display->Color);
    }
    if (display->HasSelectedColor)
    {
      displayNode->SetSelectedColor(display->SelectedColor);
    }
    if (display->GlyphScale)
    {
      displayNode->SetGlyphScale(*display->GlyphScale);
    }
    if (display->TextScale)
    {
      displayNode->SetTextScale(*display->TextScale);
    }
    displayNode->EndModify(wasModifyingDisplay);
  }
  this->SetCoordinateSystem(system);
  return true;
}

bool vtkMRMLMarkupsJsonStorageNode::WriteDataInternal(vtkMRMLNode* refNode, const std::string& path)
{
  auto* node = vtkMRMLMarkupsNode::SafeDownCast(refNode);
  const bool lps = this->CoordinateSystem == CoordinateSystemLPS;

  Json m;
  m["type"] = node->GetMarkupType();
  m["coordinateSystem"] = GetCoordinateSystemAsString(this->CoordinateSystem);
  m["coordinateUnits"] = "mm";
  m["locked"] = node->GetLocked();
  m["labelFormat"] = node->GetControlPointLabelFormat();
  m["lastUsedControlPointNumber"] = node->GetLastUsedControlPointNumber();
  Json points = Json::array();
  for (const auto& p : node->GetControlPoints())
  {
    Json c;
    c["id"] = p.ID;
    c["label"] = p.Label;
    c["description"] = p.Description;
    c["associatedNodeID"] = p.AssociatedNodeID;
    if (p.PositionStatus == vtkMRMLMarkupsNode::PositionDefined)
    {
      double s = lps ? -1.0 : 1.0;
      c["position"] = { s * p.Position[0], s * p.Position[1], p.Position[2] };
    }
    else
    {
      c["position"] = "";
    }
    Json orientation = Json::array();
    for (int k = 0; k < 9; ++k)
    {
      orientation.push_back(lps && k < 6 ? -p.OrientationMatrix[k] : p.OrientationMatrix[k]);
    }
    c["orientation"] = orientation;
    c["selected"] = p.Selected;
    c["locked"] = p.Locked;
    c["visibility"] = p.Visibility;
    c["positionStatus"] = vtkMRMLMarkupsNode::GetPositionStatusAsString(p.PositionStatus);
    points.push_back(std::move(c));
  }
  m["controlPoints"] = std::move(points);
  m["measurements"] = Json::array();
  if (vtkMRMLMarkupsDisplayNode* display = node->GetMarkupsDisplayNode())
  {
    const double* color = display->GetColor();
    const double* selected = display->GetSelectedColor();
    Json d;
    d["visibility"] = display->GetVisibility();
    d["opacity"] = display->GetOpacity();
    d["color"] = { color[0], color[1], color[2] };
    d["selectedColor"] = { selected[0], selected[1], selected[2] };
    d["textScale"] = display->GetTextScale();
    d["glyphScale"] = display->GetGlyphScale();
    m["display"] = std::move(d);
  }

  Json doc;
  doc["@schema"] = MarkupsSchemaURL;
  doc["markups"] = Json::array({ std::move(m) });
  mrmltext::WriteTextFile(path, doc.dump(4) + "\n");
  return true;
}

void vtkMRMLMarkupsJsonStorageNode::PrintSelf(ostream& os, vtkIndent indent)
{
  this->Superclass::PrintSelf(os, indent);
}
