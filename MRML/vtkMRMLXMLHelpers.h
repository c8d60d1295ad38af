// Parsing and writing of the attribute values found in `.mrml` scene files.
// Every parser throws std::runtime_error naming the attribute and the bad
// value, so that a corrupt scene is reported with what was wrong, never
// silently read as zeros.
#ifndef vtkMRMLXMLHelpers_h
#define vtkMRMLXMLHelpers_h

#include <iosfwd>
#include <string>
#include <vector>

class vtkMatrix4x4;

namespace mrmlxml
{
/// Escapes &, <, >, " and control characters for an XML attribute value.
std::string Escape(const std::string& value);
/// Writes ` name="escaped value"` on a new line with the given indent.
void WriteAttribute(std::ostream& of, int indent, const char* name, const std::string& value);

bool ParseBool(const char* name, const char* value);
int ParseInt(const char* name, const char* value);
/// A finite double; NaN and infinity are refused.
double ParseDouble(const char* name, const char* value);
/// A whitespace separated list of finite doubles; `expectedCount` < 0 accepts any count.
std::vector<double> ParseDoubles(const char* name, const char* value, int expectedCount = -1);
std::vector<int> ParseInts(const char* name, const char* value, int expectedCount = -1);
/// 16 numbers, row major, as Slicer writes `matrixTransformToParent`.
void ParseMatrix(const char* name, const char* value, vtkMatrix4x4* matrix);
std::string FormatMatrix(vtkMatrix4x4* matrix);
/// Shortest representation that reads back to the same double.
std::string FormatDouble(double v);
std::string FormatDoubles(const double* v, int n);
std::string FormatBool(bool b);
/// `key:value;key:value;` as Slicer writes node attributes; ':' ';' '%' are %-escaped.
std::string EscapeListItem(const std::string& s);
std::string UnescapeListItem(const std::string& s);
} // namespace mrmlxml

#endif
