#include "vtkMRMLModelFileFormats.h"

#include <vtkCallbackCommand.h>
#include <vtkCellArray.h>
#include <vtkCellArrayIterator.h>
#include <vtkCellData.h>
#include <vtkCommand.h>
#include <vtkDataArray.h>
#include <vtkDataCompressor.h>
#include <vtkLZ4DataCompressor.h>
#include <vtkLZMADataCompressor.h>
#include <vtkDoubleArray.h>
#include <vtkExecutive.h>
#include <vtkFieldData.h>
#include <vtkFloatArray.h>
#include <vtkIdTypeArray.h>
#include <vtkNew.h>
#include <vtkPointData.h>
#include <vtkPoints.h>
#include <vtkPolyData.h>
#include <vtkPolyDataReader.h>
#include <vtkPolyDataWriter.h>
#include <vtkSmartPointer.h>
#include <vtkStringArray.h>
#include <vtkTransform.h>
#include <vtkTransformPolyDataFilter.h>
#include <vtkTriangleFilter.h>
#include <vtkObjectFactory.h>
#include <vtkUnsignedCharArray.h>
#include <vtkXMLDataElement.h>
#include <vtkXMLDataParser.h>
#include <vtkXMLPolyDataReader.h>
#include <vtkXMLPolyDataWriter.h>
#include <vtkZLibDataCompressor.h>

#include <expat.h>

#include <algorithm>
#include <array>
#include <cctype>
#include <charconv>
#include <climits>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <limits>
#include <map>
#include <stdexcept>
#include <unordered_map>

namespace mrmlmodelio
{
namespace
{
[[noreturn]] void Fail(const std::string& what)
{
  throw std::runtime_error(what);
}

std::string Lower(std::string s)
{
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return std::tolower(c); });
  return s;
}

bool IsSpace(char c)
{
  return c == ' ' || c == '\t' || c == '\n' || c == '\r' || c == '\f' || c == '\v';
}

std::string Trim(const std::string& s)
{
  size_t b = 0;
  size_t e = s.size();
  while (b < e && IsSpace(s[b]))
  {
    ++b;
  }
  while (e > b && IsSpace(s[e - 1]))
  {
    --e;
  }
  return s.substr(b, e - b);
}

std::vector<std::string> SplitWhitespace(const std::string& s)
{
  std::vector<std::string> out;
  size_t i = 0;
  while (i < s.size())
  {
    while (i < s.size() && IsSpace(s[i]))
    {
      ++i;
    }
    size_t start = i;
    while (i < s.size() && !IsSpace(s[i]))
    {
      ++i;
    }
    if (i > start)
    {
      out.push_back(s.substr(start, i - start));
    }
  }
  return out;
}

// Locale-independent number parsing (strtod would follow LC_NUMERIC, which a
// GUI may set to a comma-decimal locale). NaN and infinity parse; callers
// that need finite values check.
bool ParseNumber(const char* begin, const char* end, double& value)
{
  if (begin < end && *begin == '+')
  {
    ++begin;
  }
  if (begin == end)
  {
    return false;
  }
  auto r = std::from_chars(begin, end, value);
  return r.ec == std::errc() && r.ptr == end;
}

bool ParseNumber(const std::string& token, double& value)
{
  return ParseNumber(token.data(), token.data() + token.size(), value);
}

bool ParseInteger(const std::string& token, long long& value)
{
  const char* begin = token.data();
  const char* end = begin + token.size();
  if (begin < end && *begin == '+')
  {
    ++begin;
  }
  if (begin == end)
  {
    return false;
  }
  auto r = std::from_chars(begin, end, value);
  return r.ec == std::errc() && r.ptr == end;
}

std::string Quote(const std::string& token)
{
  std::string t = token.size() > 40 ? token.substr(0, 40) + "..." : token;
  for (char& c : t)
  {
    if (static_cast<unsigned char>(c) < 0x20 || static_cast<unsigned char>(c) >= 0x7f)
    {
      c = '?';
    }
  }
  return "'" + t + "'";
}

// Shortest text that reads back to the same value (float stays float).
std::string FormatNumber(double v)
{
  char buf[64];
  auto r = std::to_chars(buf, buf + sizeof(buf), v);
  return std::string(buf, r.ptr);
}

std::string FormatNumber(float v)
{
  char buf[64];
  auto r = std::to_chars(buf, buf + sizeof(buf), v);
  return std::string(buf, r.ptr);
}

std::string ReadWholeFile(const std::string& path)
{
  std::ifstream in(path, std::ios::binary);
  if (!in)
  {
    Fail("cannot open the file");
  }
  in.seekg(0, std::ios::end);
  std::streamoff size = in.tellg();
  if (size < 0)
  {
    Fail("cannot determine the file size");
  }
  if (size == 0)
  {
    Fail("the file is empty");
  }
  // The legacy VTK reader takes its input length as an int.
  if (size > static_cast<std::streamoff>(INT_MAX))
  {
    Fail("the file is larger than 2 GiB, which LapNav does not read");
  }
  std::string data(static_cast<size_t>(size), '\0');
  in.seekg(0, std::ios::beg);
  in.read(&data[0], size);
  if (in.gcount() != size)
  {
    Fail("cannot read the whole file");
  }
  return data;
}

void WriteWholeFile(const std::string& path, const std::string& content)
{
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out)
  {
    Fail("cannot create the file");
  }
  out.write(content.data(), static_cast<std::streamsize>(content.size()));
  out.close();
  if (!out)
  {
    Fail("cannot write the file (disk full?)");
  }
}

std::string MarkerText(int system)
{
  return std::string("SPACE=") + GetCoordinateSystemAsString(system);
}

std::string SlicerHeader(int system)
{
  // Slicer's own header text, so that Slicer finds the marker where it looks.
  return "3D Slicer output. " + MarkerText(system);
}

// --- VTK error capture: VTK reports through vtkErrorMacro, which would print.
class VTKMessageCapture
{
public:
  VTKMessageCapture()
  {
    this->Command->SetClientData(this);
    this->Command->SetCallback(&VTKMessageCapture::Callback);
  }
  void Observe(vtkObject* object)
  {
    if (!object)
    {
      return;
    }
    object->AddObserver(vtkCommand::ErrorEvent, this->Command);
    object->AddObserver(vtkCommand::WarningEvent, this->Command);
  }
  void ObserveAlgorithm(vtkAlgorithm* algorithm)
  {
    this->Observe(algorithm);
    this->Observe(algorithm->GetExecutive());
  }
  bool HasError() const { return !this->FirstError.empty(); }
  const std::string& GetError() const { return this->FirstError; }

private:
  static void Callback(vtkObject*, unsigned long event, void* clientData, void* callData)
  {
    auto* self = static_cast<VTKMessageCapture*>(clientData);
    if (event != vtkCommand::ErrorEvent || !self->FirstError.empty())
    {
      return;
    }
    std::string message = callData ? static_cast<const char*>(callData) : "unknown VTK error";
    // "ERROR: In file, line N\nvtkClass (0x...): text": keep the text.
    size_t p = message.rfind("): ");
    if (p != std::string::npos)
    {
      message = message.substr(p + 3);
    }
    self->FirstError = Trim(message);
    if (self->FirstError.empty())
    {
      self->FirstError = "unknown VTK error";
    }
  }
  vtkNew<vtkCallbackCommand> Command;
  std::string FirstError;
};

// vtkXMLPolyDataReader reports some errors through helper objects (its XML
// parser, its decompressor) that an observer on the reader does not hear.
class ObservedXMLPolyDataReader : public vtkXMLPolyDataReader
{
public:
  static ObservedXMLPolyDataReader* New();
  vtkTypeMacro(ObservedXMLPolyDataReader, vtkXMLPolyDataReader);
  VTKMessageCapture* Capture = nullptr;
  /// An upper bound of the connectivity values the file can hold.
  vtkIdType MaximumConnectivity = 0;

protected:
  ObservedXMLPolyDataReader() = default;
  ~ObservedXMLPolyDataReader() override = default;

  void CreateXMLParser() override
  {
    this->Superclass::CreateXMLParser();
    if (this->Capture)
    {
      this->Capture->Observe(this->XMLParser);
    }
  }

  int ReadArrayValues(vtkXMLDataElement* da, vtkIdType arrayIndex, vtkAbstractArray* array, vtkIdType startIndex,
    vtkIdType numValues, FieldType type) override
  {
    vtkDataCompressor* compressor = this->XMLParser ? this->XMLParser->GetCompressor() : nullptr;
    if (this->Capture && compressor && compressor != this->ObservedCompressor)
    {
      this->Capture->Observe(compressor);
      this->ObservedCompressor = compressor;
    }
    int ok = this->Superclass::ReadArrayValues(da, arrayIndex, array, startIndex, numValues, type);
    // VTK sizes a cell array's connectivity by the last offset it just read.
    if (ok && this->IsCellOffsets(da) && !this->OffsetsArePlausible(array, arrayIndex, numValues))
    {
      vtkErrorMacro("cell offsets are out of order or larger than the file can hold");
      return 0;
    }
    return ok;
  }

private:
  static bool IsCellOffsets(vtkXMLDataElement* da)
  {
    const char* name = da ? da->GetAttribute("Name") : nullptr;
    vtkXMLDataElement* parent = da ? da->GetParent() : nullptr;
    const char* cells = parent ? parent->GetName() : nullptr;
    return name && cells && !std::strcmp(name, "offsets") &&
      (!std::strcmp(cells, "Verts") || !std::strcmp(cells, "Lines") || !std::strcmp(cells, "Strips") ||
        !std::strcmp(cells, "Polys"));
  }

  bool OffsetsArePlausible(vtkAbstractArray* array, vtkIdType arrayIndex, vtkIdType numValues) const
  {
    auto* offsets = vtkDataArray::SafeDownCast(array);
    if (!offsets)
    {
      return false;
    }
    double previous = 0;
    for (vtkIdType i = arrayIndex; i < arrayIndex + numValues && i < offsets->GetNumberOfValues(); ++i)
    {
      int components = offsets->GetNumberOfComponents();
      double v = offsets->GetComponent(i / components, static_cast<int>(i % components));
      if ((i == 0 && v != 0) || v < previous || v > static_cast<double>(this->MaximumConnectivity))
      {
        return false;
      }
      previous = v;
    }
    return true;
  }

  vtkDataCompressor* ObservedCompressor = nullptr;
};
vtkStandardNewMacro(ObservedXMLPolyDataReader);

// --- little- and big-endian scalars, independent of the host's order.
uint64_t LoadUnsigned(const unsigned char* p, int size, bool bigEndian)
{
  uint64_t v = 0;
  for (int i = 0; i < size; ++i)
  {
    int shift = bigEndian ? 8 * (size - 1 - i) : 8 * i;
    v |= static_cast<uint64_t>(p[i]) << shift;
  }
  return v;
}

int64_t LoadSigned(const unsigned char* p, int size, bool bigEndian)
{
  uint64_t u = LoadUnsigned(p, size, bigEndian);
  if (size < 8 && (u >> (8 * size - 1)) & 1u)
  {
    u |= ~uint64_t(0) << (8 * size);
  }
  return static_cast<int64_t>(u);
}

float LoadFloat(const unsigned char* p, bool bigEndian)
{
  uint32_t u = static_cast<uint32_t>(LoadUnsigned(p, 4, bigEndian));
  float f;
  std::memcpy(&f, &u, 4);
  return f;
}

double LoadDouble(const unsigned char* p, bool bigEndian)
{
  uint64_t u = LoadUnsigned(p, 8, bigEndian);
  double d;
  std::memcpy(&d, &u, 8);
  return d;
}

void StoreLittle(std::string& out, uint64_t v, int size)
{
  for (int i = 0; i < size; ++i)
  {
    out.push_back(static_cast<char>((v >> (8 * i)) & 0xffu));
  }
}

void StoreFloatLittle(std::string& out, float f)
{
  uint32_t u;
  std::memcpy(&u, &f, 4);
  StoreLittle(out, u, 4);
}

void StoreDoubleLittle(std::string& out, double d)
{
  uint64_t u;
  std::memcpy(&u, &d, 8);
  StoreLittle(out, u, 8);
}

// Builds the polygons of `polyData` as triangles: polygons and strips are
// triangulated, vertices and lines dropped.
vtkSmartPointer<vtkPolyData> Triangulate(vtkPolyData* polyData)
{
  vtkNew<vtkPolyData> surface;
  surface->SetPoints(polyData->GetPoints());
  surface->SetPolys(polyData->GetPolys());
  surface->SetStrips(polyData->GetStrips());
  VTKMessageCapture capture;
  vtkNew<vtkTriangleFilter> triangulator;
  capture.ObserveAlgorithm(triangulator);
  triangulator->PassVertsOff();
  triangulator->PassLinesOff();
  triangulator->SetInputData(surface);
  triangulator->Update();
  if (capture.HasError())
  {
    Fail("triangulation failed: " + capture.GetError());
  }
  vtkSmartPointer<vtkPolyData> out = vtkSmartPointer<vtkPolyData>::New();
  out->ShallowCopy(triangulator->GetOutput());
  return out;
}

// The polygons of `polyData` (polygons first, then triangulated strips) as
// lists of point ids, for writers that keep polygons as they are.
std::vector<std::vector<vtkIdType>> CollectFaces(vtkPolyData* polyData)
{
  std::vector<std::vector<vtkIdType>> faces;
  auto collect = [&faces](vtkCellArray* cells) {
    if (!cells)
    {
      return;
    }
    auto it = vtk::TakeSmartPointer(cells->NewIterator());
    for (it->GoToFirstCell(); !it->IsDoneWithTraversal(); it->GoToNextCell())
    {
      vtkIdType n;
      const vtkIdType* ids;
      it->GetCurrentCell(n, ids);
      faces.emplace_back(ids, ids + n);
    }
  };
  collect(polyData->GetPolys());
  if (polyData->GetStrips() && polyData->GetStrips()->GetNumberOfCells() > 0)
  {
    vtkNew<vtkPolyData> strips;
    strips->SetPoints(polyData->GetPoints());
    strips->SetStrips(polyData->GetStrips());
    vtkSmartPointer<vtkPolyData> triangles = Triangulate(strips);
    collect(triangles->GetPolys());
  }
  return faces;
}

vtkDataArray* FindTimestamps(vtkPolyData* polyData)
{
  vtkDataArray* t = polyData->GetPointData()->GetArray(TimestampArrayName());
  return (t && t->GetNumberOfComponents() == 1) ? t : nullptr;
}

vtkSmartPointer<vtkCellArray> MakeVertexCells(vtkIdType n)
{
  vtkNew<vtkIdTypeArray> offsets;
  vtkNew<vtkIdTypeArray> connectivity;
  offsets->SetNumberOfValues(n + 1);
  connectivity->SetNumberOfValues(n);
  for (vtkIdType i = 0; i < n; ++i)
  {
    offsets->SetValue(i, i);
    connectivity->SetValue(i, i);
  }
  offsets->SetValue(n, n);
  vtkSmartPointer<vtkCellArray> verts = vtkSmartPointer<vtkCellArray>::New();
  verts->SetData(offsets, connectivity);
  return verts;
}

// ===========================================================================
// Legacy VTK: a structural pre-scan that checks every declared count against
// the bytes that follow and every cell index against the point count, before
// vtkPolyDataReader (which trusts the header) allocates anything.
class LegacyVTKScanner
{
public:
  explicit LegacyVTKScanner(const std::string& data)
    : Data(data)
  {
  }

  void Scan()
  {
    std::string first = this->Line();
    if (Lower(first).rfind("# vtk datafile version", 0) != 0)
    {
      Fail("not a legacy VTK file: the first line is not '# vtk DataFile Version x.y'");
    }
    std::string version = Trim(first.substr(std::strlen("# vtk DataFile Version")));
    double v = 0;
    size_t dot = version.find_first_of(" \t");
    if (!ParseNumber(version.substr(0, dot), v) || v < 1 || v > 99)
    {
      Fail("not a legacy VTK file: unreadable version " + Quote(version));
    }
    this->Major = static_cast<int>(v);
    if (this->Pos >= this->Data.size())
    {
      Fail("the file ends after its first line");
    }
    this->Title = this->Line();
    std::string mode = Lower(this->Token("the file type (ASCII or BINARY)"));
    if (mode == "binary")
    {
      this->Binary = true;
    }
    else if (mode != "ascii")
    {
      Fail("the third line must say ASCII or BINARY, not " + Quote(mode));
    }
    if (Lower(this->Token("the DATASET line")) != "dataset")
    {
      Fail("expected 'DATASET POLYDATA' after the file type");
    }
    std::string type = this->Token("the data set type");
    if (Lower(type) != "polydata")
    {
      Fail("the file holds " + type + " data, not polygonal data (DATASET POLYDATA)");
    }
    while (this->SkipWhitespace())
    {
      std::string keyword = this->Token("a keyword");
      std::string k = Lower(keyword);
      if (k == "points")
      {
        this->ReadPoints();
      }
      else if (k == "vertices" || k == "lines" || k == "polygons" || k == "triangle_strips")
      {
        this->ReadCells(keyword);
      }
      else if (k == "point_data" || k == "cell_data")
      {
        this->ReadAttributeCount(keyword, k == "point_data");
      }
      else if (k == "field")
      {
        this->ReadField(keyword);
      }
      else if (k == "metadata")
      {
        this->SkipMetadata();
      }
      else if (k == "scalars" || k == "color_scalars" || k == "lookup_table" || k == "vectors" || k == "normals" ||
        k == "texture_coordinates" || k == "tensors" || k == "tensors6" || k == "global_ids" ||
        k == "pedigree_ids" || k == "edge_flags")
      {
        this->ReadAttribute(keyword);
      }
      else
      {
        Fail(this->Where() + "unknown keyword " + Quote(keyword));
      }
    }
    if (this->NumberOfPoints < 0)
    {
      Fail("the file holds no POINTS section");
    }
  }

  std::string Title;
  vtkIdType NumberOfPoints = -1;

private:
  bool SkipWhitespace()
  {
    while (this->Pos < this->Data.size() && IsSpace(this->Data[this->Pos]))
    {
      ++this->Pos;
    }
    return this->Pos < this->Data.size();
  }

  size_t Remaining() const { return this->Data.size() - std::min(this->Pos, this->Data.size()); }

  std::string Where() const
  {
    if (this->Binary)
    {
      return "";
    }
    long line = 1 + static_cast<long>(std::count(this->Data.begin(), this->Data.begin() +
        static_cast<std::ptrdiff_t>(std::min(this->Pos, this->Data.size())), '\n'));
    return "line " + std::to_string(line) + ": ";
  }

  std::string Line()
  {
    size_t end = this->Data.find('\n', this->Pos);
    if (end == std::string::npos)
    {
      end = this->Data.size();
    }
    std::string line = this->Data.substr(this->Pos, end - this->Pos);
    this->Pos = std::min(end + 1, this->Data.size());
    if (!line.empty() && line.back() == '\r')
    {
      line.pop_back();
    }
    return line;
  }

  // Binary blocks start right after the line that announces them: whitespace
  // must not be skipped, as the data may begin with such bytes.
  void SkipRestOfLine()
  {
    size_t end = this->Data.find('\n', this->Pos);
    this->Pos = end == std::string::npos ? this->Data.size() : end + 1;
  }

  std::string Token(const std::string& what)
  {
    if (!this->SkipWhitespace())
    {
      Fail("the file ends early: " + what + " is missing (the file is truncated)");
    }
    size_t start = this->Pos;
    this->LastTokenStart = start;
    while (this->Pos < this->Data.size() && !IsSpace(this->Data[this->Pos]))
    {
      ++this->Pos;
    }
    return this->Data.substr(start, this->Pos - start);
  }

  bool PeekKeyword(const char* keyword)
  {
    size_t saved = this->Pos;
    if (!this->SkipWhitespace())
    {
      return false;
    }
    size_t start = this->Pos;
    while (this->Pos < this->Data.size() && !IsSpace(this->Data[this->Pos]))
    {
      ++this->Pos;
    }
    bool match = Lower(this->Data.substr(start, this->Pos - start)) == keyword;
    if (!match)
    {
      this->Pos = saved;
    }
    return match;
  }

  vtkIdType Count(const std::string& what)
  {
    std::string t = this->Token(what);
    long long v;
    if (!ParseInteger(t, v) || v < 0)
    {
      Fail(this->Where() + "expected a non-negative count for " + what + ", found " + Quote(t));
    }
    return static_cast<vtkIdType>(v);
  }

  // Bytes one value of `type` takes in a binary file: 0 for bits, -1 for strings.
  static int BinarySize(const std::string& type)
  {
    static const std::map<std::string, int> sizes = { { "bit", 0 }, { "unsigned_char", 1 }, { "char", 1 },
      { "signed_char", 1 }, { "unsigned_short", 2 }, { "short", 2 }, { "unsigned_int", 4 }, { "int", 4 },
      { "vtkidtype", 4 }, { "unsigned_long", 8 }, { "long", 8 }, { "vtktypeint64", 8 }, { "vtktypeuint64", 8 },
      { "float", 4 }, { "double", 8 }, { "string", -1 }, { "utf8_string", -1 } };
    auto it = sizes.find(Lower(type));
    if (it == sizes.end())
    {
      Fail("unknown data type " + Quote(type));
    }
    return it->second;
  }

  static bool IsIntegerType(const std::string& type)
  {
    std::string t = Lower(type);
    return t != "float" && t != "double" && t != "string" && t != "utf8_string";
  }

  static bool IsUnsignedType(const std::string& type)
  {
    std::string t = Lower(type);
    return t.rfind("unsigned", 0) == 0 || t == "vtktypeuint64";
  }

  // Refuses counts the rest of the file cannot hold, before anything is read.
  void CheckDeclared(const std::string& what, vtkIdType items, const char* unit, vtkIdType values, int size)
  {
    size_t remaining = this->Remaining();
    bool tooMany;
    if (this->Binary)
    {
      tooMany = size > 0 ? static_cast<uint64_t>(values) > remaining / static_cast<size_t>(size)
                         : static_cast<uint64_t>(values) / 8 > remaining;
    }
    else
    {
      // Each ASCII value takes at least one character and one separator.
      tooMany = values > 0 && static_cast<uint64_t>(values - 1) > remaining / 2;
    }
    if (tooMany)
    {
      Fail(this->Where() + what + " declares " + std::to_string(items) + " " + unit + ", but only " +
        std::to_string(remaining) + " bytes follow (the file is truncated or its header is corrupt)");
    }
  }

  int64_t ReadInteger(const std::string& type, const std::string& what)
  {
    if (this->Binary)
    {
      int size = BinarySize(type);
      if (size <= 0 || this->Remaining() < static_cast<size_t>(size))
      {
        Fail("the file ends early inside " + what + " (the file is truncated)");
      }
      const auto* p = reinterpret_cast<const unsigned char*>(this->Data.data() + this->Pos);
      this->Pos += static_cast<size_t>(size);
      return IsUnsignedType(type) ? static_cast<int64_t>(LoadUnsigned(p, size, true)) : LoadSigned(p, size, true);
    }
    std::string t = this->Token(what);
    long long v;
    if (!ParseInteger(t, v))
    {
      Fail(this->Where() + what + ": " + Quote(t) + " is not an integer");
    }
    return v;
  }

  void SkipValues(vtkIdType n, const std::string& type, const std::string& what, bool coordinates)
  {
    int size = BinarySize(type);
    if (size < 0)
    {
      this->SkipRestOfLine();
      if (this->Binary)
      {
        // Each string: its length in 1, 2, 4 or 8 big-endian bytes (the top two
        // bits of the first say which: 11, 10, 01, 00), then its bytes.
        for (vtkIdType i = 0; i < n; ++i)
        {
          if (this->Remaining() < 1)
          {
            Fail("the file ends early inside " + what + " (the file is truncated)");
          }
          const auto* p = reinterpret_cast<const unsigned char*>(this->Data.data() + this->Pos);
          int width = (p[0] >> 6) == 3 ? 1 : (p[0] >> 6) == 2 ? 2 : (p[0] >> 6) == 1 ? 4 : 8;
          if (this->Remaining() < static_cast<size_t>(width))
          {
            Fail("the file ends early inside " + what + " (the file is truncated)");
          }
          uint64_t length = LoadUnsigned(p, width, true) & (~uint64_t(0) >> (64 - (8 * width - 2)));
          this->Pos += static_cast<size_t>(width);
          if (length > this->Remaining())
          {
            Fail(what + ": string " + std::to_string(i) + " runs past the end of the file");
          }
          this->Pos += static_cast<size_t>(length);
        }
        return;
      }
      for (vtkIdType i = 0; i < n; ++i)
      {
        if (this->Pos >= this->Data.size())
        {
          Fail("the file ends early inside " + what + " (the file is truncated)");
        }
        this->Line();
      }
      return;
    }
    if (this->Binary)
    {
      this->SkipRestOfLine();
      size_t bytes = size == 0 ? static_cast<size_t>((n + 7) / 8) : static_cast<size_t>(n) * static_cast<size_t>(size);
      if (bytes > this->Remaining())
      {
        Fail("the file ends early inside " + what + " (" + std::to_string(bytes) + " bytes declared, " +
          std::to_string(this->Remaining()) + " present: the file is truncated)");
      }
      this->Pos += bytes;
      return;
    }
    // VTK reads ASCII values with operator>> into the declared type, which
    // fails on NaN, infinity and values outside the type: refuse them here.
    bool integer = IsIntegerType(type);
    long long low = 0;
    long long high = 0;
    IntegerRange(type, low, high);
    bool isFloat = Lower(type) == "float";
    for (vtkIdType i = 0; i < n; ++i)
    {
      std::string t = this->Token(what);
      if (integer)
      {
        long long v;
        if (!ParseInteger(t, v))
        {
          Fail(this->Where() + what + ": " + Quote(t) + " is not an integer");
        }
        if (v < low || v > high)
        {
          Fail(this->Where() + what + ": " + Quote(t) + " is out of range for " + type);
        }
        continue;
      }
      double v;
      if (!ParseNumber(t, v))
      {
        Fail(this->Where() + what + ": " + Quote(t) + " is not a number");
      }
      if (coordinates && !std::isfinite(v))
      {
        Fail(this->Where() + "point " + std::to_string(i / 3) + " has a non-finite coordinate (" + t + ")");
      }
      if (!std::isfinite(v) || (isFloat && std::fabs(v) > static_cast<double>(std::numeric_limits<float>::max())))
      {
        Fail(this->Where() + what + ": " + Quote(t) + " is not a finite " + type);
      }
    }
  }

  // The values operator>> accepts for an integer type (VTK reads chars as int).
  static void IntegerRange(const std::string& type, long long& low, long long& high)
  {
    std::string t = Lower(type);
    low = std::numeric_limits<long long>::min();
    high = std::numeric_limits<long long>::max();
    if (t == "short")
    {
      low = std::numeric_limits<short>::min();
      high = std::numeric_limits<short>::max();
    }
    else if (t == "unsigned_short")
    {
      low = 0;
      high = std::numeric_limits<unsigned short>::max();
    }
    else if (t == "int" || t == "char" || t == "signed_char" || t == "unsigned_char" || t == "bit")
    {
      low = std::numeric_limits<int>::min();
      high = std::numeric_limits<int>::max();
    }
    else if (t == "unsigned_int")
    {
      low = 0;
      high = std::numeric_limits<unsigned int>::max();
    }
    else if (IsUnsignedType(t))
    {
      low = 0;
    }
  }

  void ReadPoints()
  {
    vtkIdType n = this->Count("the number of points");
    std::string type = this->Token("the point data type");
    if (Lower(type) != "float" && Lower(type) != "double" && !IsIntegerType(type))
    {
      Fail("POINTS has unsupported data type " + Quote(type));
    }
    if (n > MaximumNumberOfPoints)
    {
      Fail("POINTS declares " + std::to_string(n) + " points, more than the " +
        std::to_string(MaximumNumberOfPoints) + " LapNav reads");
    }
    this->CheckDeclared("POINTS", n, "points", 3 * n, BinarySize(type));
    this->SkipValues(3 * n, type, "POINTS", true);
    this->NumberOfPoints = n;
  }

  void CheckPointIndex(int64_t id, const std::string& keyword, vtkIdType cell)
  {
    if (id < 0 || id >= this->NumberOfPoints)
    {
      Fail(this->Where() + keyword + ": cell " + std::to_string(cell) + " refers to point " + std::to_string(id) +
        ", but the file has only " + std::to_string(this->NumberOfPoints) + " points");
    }
  }

  void ReadCells(const std::string& keyword)
  {
    if (this->NumberOfPoints < 0)
    {
      Fail(keyword + " appears before POINTS");
    }
    vtkIdType first = this->Count("the number of " + keyword);
    vtkIdType second = this->Count("the size of " + keyword);
    if (this->Major < 5)
    {
      // "KEYWORD n size": n cells, `size` integers (each cell: count, then ids).
      vtkIdType n = first;
      vtkIdType size = second;
      if (n > MaximumNumberOfCells)
      {
        Fail(keyword + " declares " + std::to_string(n) + " cells, more than the " +
          std::to_string(MaximumNumberOfCells) + " LapNav reads");
      }
      this->CheckDeclared(keyword, n, "cells", size, 4);
      if (this->Binary)
      {
        this->SkipRestOfLine();
      }
      vtkIdType used = 0;
      for (vtkIdType c = 0; c < n; ++c)
      {
        if (used >= size)
        {
          Fail(this->Where() + keyword + " declares " + std::to_string(n) + " cells in " + std::to_string(size) +
            " values, but cell " + std::to_string(c) + " does not fit");
        }
        int64_t npts = this->ReadInteger("int", keyword);
        ++used;
        if (npts < 0 || npts > size - used)
        {
          Fail(this->Where() + keyword + ": cell " + std::to_string(c) + " declares " + std::to_string(npts) +
            " points, more than the declared size " + std::to_string(size) + " leaves");
        }
        for (int64_t k = 0; k < npts; ++k)
        {
          this->CheckPointIndex(this->ReadInteger("int", keyword), keyword, c);
        }
        used += static_cast<vtkIdType>(npts);
      }
      if (used != size)
      {
        Fail(this->Where() + keyword + " declares size " + std::to_string(size) + ", but its cells use " +
          std::to_string(used) + " values");
      }
      this->NumberOfCells += n;
      return;
    }
    // 5.x: "KEYWORD nOffsets nConnectivity", then OFFSETS and CONNECTIVITY arrays.
    vtkIdType nOffsets = first;
    vtkIdType nConnectivity = second;
    if (nOffsets > MaximumNumberOfCells + 1)
    {
      Fail(keyword + " declares " + std::to_string(nOffsets) + " offsets, more than LapNav reads");
    }
    if (Lower(this->Token("OFFSETS")) != "offsets")
    {
      Fail(this->Where() + keyword + ": expected OFFSETS");
    }
    std::string offsetType = this->Token("the OFFSETS data type");
    if (!IsIntegerType(offsetType) || BinarySize(offsetType) <= 0)
    {
      Fail(keyword + ": OFFSETS must be integers, not " + Quote(offsetType));
    }
    this->CheckDeclared(keyword + " OFFSETS", nOffsets, "offsets", nOffsets, BinarySize(offsetType));
    if (this->Binary)
    {
      this->SkipRestOfLine();
    }
    int64_t previous = 0;
    for (vtkIdType i = 0; i < nOffsets; ++i)
    {
      int64_t o = this->ReadInteger(offsetType, keyword + " OFFSETS");
      if ((i == 0 && o != 0) || o < previous || o > nConnectivity)
      {
        Fail(this->Where() + keyword + ": offset " + std::to_string(i) + " (" + std::to_string(o) +
          ") is out of order or beyond the connectivity size " + std::to_string(nConnectivity));
      }
      previous = o;
    }
    if (previous != (nOffsets > 0 ? nConnectivity : 0) || (nOffsets == 0 && nConnectivity != 0))
    {
      Fail(keyword + ": the last offset does not match the connectivity size " + std::to_string(nConnectivity));
    }
    if (Lower(this->Token("CONNECTIVITY")) != "connectivity")
    {
      Fail(this->Where() + keyword + ": expected CONNECTIVITY");
    }
    std::string connectivityType = this->Token("the CONNECTIVITY data type");
    if (!IsIntegerType(connectivityType) || BinarySize(connectivityType) <= 0)
    {
      Fail(keyword + ": CONNECTIVITY must be integers, not " + Quote(connectivityType));
    }
    this->CheckDeclared(
      keyword + " CONNECTIVITY", nConnectivity, "indices", nConnectivity, BinarySize(connectivityType));
    if (this->Binary)
    {
      this->SkipRestOfLine();
    }
    for (vtkIdType i = 0; i < nConnectivity; ++i)
    {
      this->CheckPointIndex(this->ReadInteger(connectivityType, keyword + " CONNECTIVITY"), keyword, -1);
    }
    this->NumberOfCells += nOffsets > 0 ? nOffsets - 1 : 0;
  }

  void ReadAttributeCount(const std::string& keyword, bool points)
  {
    vtkIdType n = this->Count(keyword);
    vtkIdType expected = points ? this->NumberOfPoints : this->NumberOfCells;
    if (points && this->NumberOfPoints < 0)
    {
      Fail("POINT_DATA appears before POINTS");
    }
    if (n != expected)
    {
      Fail(this->Where() + keyword + " declares " + std::to_string(n) + " values, but the file has " +
        std::to_string(expected) + (points ? " points" : " cells"));
    }
    this->AttributeCount = n;
  }

  void ReadField(const std::string& keyword)
  {
    this->Token("the field name");
    vtkIdType arrays = this->Count("the number of field arrays");
    if (static_cast<uint64_t>(arrays) > this->Remaining())
    {
      Fail(keyword + " declares " + std::to_string(arrays) + " arrays, more than the file can hold");
    }
    for (vtkIdType a = 0; a < arrays; ++a)
    {
      std::string name = this->Token("a field array name");
      if (Lower(name) == "metadata")
      {
        this->SkipMetadata();
        --a;
        continue;
      }
      if (Lower(name) == "null_array")
      {
        continue;
      }
      vtkIdType components = this->Count("the components of field array " + Quote(name));
      vtkIdType tuples = this->Count("the tuples of field array " + Quote(name));
      std::string type = this->Token("the type of field array " + Quote(name));
      if (components > 0 && tuples > std::numeric_limits<vtkIdType>::max() / 16 / components)
      {
        Fail("field array " + Quote(name) + " declares an absurd size");
      }
      int size = BinarySize(type);
      if (size >= 0)
      {
        this->CheckDeclared("field array " + Quote(name), tuples, "tuples", components * tuples, size);
      }
      this->SkipValues(components * tuples, type, "field array " + Quote(name), false);
    }
  }

  void ReadAttribute(const std::string& keyword)
  {
    std::string k = Lower(keyword);
    if (k == "lookup_table")
    {
      // A colour table of its own: "LOOKUP_TABLE name size", RGBA per entry.
      this->Token("the lookup table name");
      vtkIdType size = this->Count("the lookup table size");
      std::string type = this->Binary ? "unsigned_char" : "float";
      if (size > std::numeric_limits<vtkIdType>::max() / 8)
      {
        Fail("LOOKUP_TABLE declares an absurd size");
      }
      this->CheckDeclared("LOOKUP_TABLE", size, "entries", 4 * size, BinarySize(type));
      this->SkipValues(4 * size, type, "LOOKUP_TABLE", false);
      return;
    }
    if (this->AttributeCount < 0)
    {
      Fail(this->Where() + keyword + " appears before POINT_DATA or CELL_DATA");
    }
    if (k == "field")
    {
      this->ReadField(keyword);
      return;
    }
    std::string name = this->Token("the " + keyword + " name");
    vtkIdType components = 1;
    std::string type;
    if (k == "color_scalars")
    {
      components = this->Count("the COLOR_SCALARS components");
      type = this->Binary ? "unsigned_char" : "float";
    }
    else if (k == "texture_coordinates")
    {
      components = this->Count("the TEXTURE_COORDINATES dimension");
      type = this->Token("the TEXTURE_COORDINATES data type");
    }
    else
    {
      type = this->Token("the " + keyword + " data type");
    }
    if (k == "scalars")
    {
      // "SCALARS name type [components]" then "LOOKUP_TABLE name".
      if (!this->PeekKeyword("lookup_table"))
      {
        components = this->Count("the SCALARS components");
        if (!this->PeekKeyword("lookup_table"))
        {
          Fail(this->Where() + "SCALARS " + Quote(name) + " is not followed by LOOKUP_TABLE");
        }
      }
      this->Token("the lookup table name");
    }
    else if (k == "vectors" || k == "normals")
    {
      components = 3;
    }
    else if (k == "tensors")
    {
      components = 9;
    }
    else if (k == "tensors6")
    {
      components = 6;
    }
    if (components < 1 || components > 1024)
    {
      Fail(keyword + " " + Quote(name) + " declares " + std::to_string(components) + " components");
    }
    int size = BinarySize(type);
    vtkIdType values = components * this->AttributeCount;
    if (size >= 0)
    {
      this->CheckDeclared(keyword + " " + Quote(name), this->AttributeCount, "tuples", values, size);
    }
    this->SkipValues(values, type, keyword + " " + Quote(name), false);
  }

  // Information keys written by VTK 8+: text lines up to an empty line. The
  // block is cut out before VTK reads the file: LapNav does not use it, and
  // VTK reports its errors through objects no observer reaches.
  void SkipMetadata()
  {
    size_t keyword = this->LastTokenStart;
    this->SkipRestOfLine();
    while (this->Pos < this->Data.size())
    {
      if (Trim(this->Line()).empty())
      {
        break;
      }
    }
    this->Metadata.emplace_back(keyword, this->Pos);
  }

public:
  /// Byte ranges of METADATA blocks, in file order.
  std::vector<std::pair<size_t, size_t>> Metadata;

private:

  const std::string& Data;
  size_t Pos = 0;
  size_t LastTokenStart = 0;
  bool Binary = false;
  int Major = 0;
  vtkIdType NumberOfCells = 0;
  vtkIdType AttributeCount = -1;
};

// ===========================================================================
// VTK XML PolyData: the element structure and every attribute VTK's reader
// acts on are checked first (with expat), because vtkXMLPolyDataReader
// dereferences what a malformed file fails to provide.
struct XMLNode
{
  std::string Name;
  int Parent = -1;
  long Line = 0;
  std::map<std::string, std::string> Attributes;
  int Children = 0;
  size_t Begin = 0; // byte range of the whole element in the file
  size_t StartTagEnd = 0;
  size_t End = 0;
  std::string Text; // kept for string arrays only
};

struct XMLScan
{
  XML_Parser Parser = nullptr;
  std::vector<int> Stack;
  std::vector<XMLNode> Nodes;
  bool TooMany = false;
};

bool IsStringArray(const XMLNode& n)
{
  auto t = n.Attributes.find("type");
  return (n.Name == "DataArray" || n.Name == "Array") && t != n.Attributes.end() && t->second == "String";
}

void XMLCALL ScanStart(void* userData, const XML_Char* name, const XML_Char** atts)
{
  auto* scan = static_cast<XMLScan*>(userData);
  if (scan->Nodes.size() >= 100000)
  {
    scan->TooMany = true;
    XML_StopParser(scan->Parser, XML_FALSE);
    return;
  }
  XMLNode node;
  node.Name = name;
  node.Parent = scan->Stack.empty() ? -1 : scan->Stack.back();
  node.Line = static_cast<long>(XML_GetCurrentLineNumber(scan->Parser));
  for (const XML_Char** a = atts; a && a[0] && a[1]; a += 2)
  {
    node.Attributes[a[0]] = a[1];
  }
  if (node.Parent >= 0)
  {
    ++scan->Nodes[static_cast<size_t>(node.Parent)].Children;
  }
  node.Begin = static_cast<size_t>(XML_GetCurrentByteIndex(scan->Parser));
  node.StartTagEnd = node.Begin + static_cast<size_t>(XML_GetCurrentByteCount(scan->Parser));
  scan->Stack.push_back(static_cast<int>(scan->Nodes.size()));
  scan->Nodes.push_back(std::move(node));
}

void XMLCALL ScanEnd(void* userData, const XML_Char*)
{
  auto* scan = static_cast<XMLScan*>(userData);
  if (!scan->Stack.empty())
  {
    XMLNode& node = scan->Nodes[static_cast<size_t>(scan->Stack.back())];
    // An empty-element tag's end event has no bytes of its own.
    size_t end = static_cast<size_t>(XML_GetCurrentByteIndex(scan->Parser) + XML_GetCurrentByteCount(scan->Parser));
    node.End = std::max(end, node.StartTagEnd);
    scan->Stack.pop_back();
  }
}

void XMLCALL ScanText(void* userData, const XML_Char* text, int length)
{
  auto* scan = static_cast<XMLScan*>(userData);
  if (!scan->Stack.empty())
  {
    XMLNode& node = scan->Nodes[static_cast<size_t>(scan->Stack.back())];
    if (IsStringArray(node) && node.Text.size() < 4096)
    {
      node.Text.append(text, static_cast<size_t>(length));
    }
  }
}

struct VTPStructure
{
  uint64_t Points = 0;
  uint64_t Cells = 0;
  bool Compressed = false;
  /// Byte ranges of string arrays to take out before VTK reads the file.
  std::vector<std::pair<size_t, size_t>> Removed;
  int MarkedCoordinateSystem = CoordinateSystemUnknown;
};

// Decodes the one-value string array Slicer writes as `SPACE` field data,
// here rather than by VTK, whose string reading trusts sizes and offsets.
// Layout (VTK XML binary data): uncompressed [byte count][bytes]; compressed
// [blocks][block size][last block size][compressed sizes...][blocks]; base64
// encodes the compressed header and the blocks as separate chunks.
class VTPBinaryBlock
{
public:
  VTPBinaryBlock(const std::string& source, size_t begin, bool base64, int headerSize, const std::string& compressor)
    : Source(source)
    , Pos(begin)
    , Base64(base64)
    , HeaderSize(headerSize)
    , Compressor(compressor)
  {
    // Inline data may start after whitespace; within base64 data VTK accepts none.
    while (this->Pos < this->Source.size() && IsSpace(this->Source[this->Pos]))
    {
      ++this->Pos;
    }
  }

  // The decoded bytes; refuses anything larger than `limit`.
  std::string Decode(size_t limit)
  {
    if (this->Compressor.empty())
    {
      std::string first = this->Take(static_cast<size_t>(this->HeaderSize), true);
      uint64_t n = LoadUnsigned(reinterpret_cast<const unsigned char*>(first.data()), this->HeaderSize, false);
      if (n > limit)
      {
        Fail("the SPACE marker is too large");
      }
      // Uncompressed base64 encodes header and data as one chunk.
      std::string all = this->TakeChunk(static_cast<size_t>(this->HeaderSize) + n);
      return all.substr(static_cast<size_t>(this->HeaderSize), n);
    }
    std::string first = this->Take(3 * static_cast<size_t>(this->HeaderSize), true);
    auto word = [this](const std::string& bytes, size_t i) {
      const auto* p = reinterpret_cast<const unsigned char*>(bytes.data());
      return LoadUnsigned(p + i * static_cast<size_t>(this->HeaderSize), this->HeaderSize, false);
    };
    uint64_t blocks = word(first, 0);
    uint64_t blockSize = word(first, 1);
    // The last block's size, or 0 when it is a full block.
    uint64_t lastSize = word(first, 2) == 0 ? blockSize : word(first, 2);
    if (blocks != 1 || lastSize > limit || lastSize > blockSize)
    {
      Fail("the SPACE marker is not a short compressed string");
    }
    std::string header = this->TakeChunk(4 * static_cast<size_t>(this->HeaderSize));
    uint64_t compressedSize = word(header, 3);
    if (compressedSize > 16 * limit + 64)
    {
      Fail("the SPACE marker's compressed size is not plausible");
    }
    std::string compressed = this->TakeChunk(compressedSize);
    vtkSmartPointer<vtkDataCompressor> codec;
    if (this->Compressor == "vtkZLibDataCompressor")
    {
      codec = vtkSmartPointer<vtkZLibDataCompressor>::New();
    }
    else if (this->Compressor == "vtkLZ4DataCompressor")
    {
      codec = vtkSmartPointer<vtkLZ4DataCompressor>::New();
    }
    else
    {
      codec = vtkSmartPointer<vtkLZMADataCompressor>::New();
    }
    VTKMessageCapture capture;
    capture.Observe(codec);
    std::string out(static_cast<size_t>(lastSize), '\0');
    size_t got = lastSize == 0 ? 0
                               : codec->Uncompress(reinterpret_cast<const unsigned char*>(compressed.data()),
                                   compressed.size(), reinterpret_cast<unsigned char*>(&out[0]), out.size());
    if (capture.HasError() || got != lastSize)
    {
      Fail("the SPACE marker cannot be decompressed");
    }
    return out;
  }

  // VTK's parser allocates what a compressed array's header declares: the
  // block count, block size and compressed sizes must fit in the bytes left.
  void CheckHeader(const std::string& what)
  {
    if (this->Compressor.empty())
    {
      // Uncompressed: VTK sizes cell arrays by this byte count.
      std::string first = this->Take(static_cast<size_t>(this->HeaderSize), true);
      uint64_t n = LoadUnsigned(reinterpret_cast<const unsigned char*>(first.data()), this->HeaderSize, false);
      if (n > this->AvailableBytes())
      {
        Fail(what + ": declares " + std::to_string(n) + " bytes of data, more than the file holds");
      }
      return;
    }
    std::string first = this->Take(3 * static_cast<size_t>(this->HeaderSize), true);
    auto word = [this](const std::string& bytes, size_t i) {
      const auto* p = reinterpret_cast<const unsigned char*>(bytes.data());
      return LoadUnsigned(p + i * static_cast<size_t>(this->HeaderSize), this->HeaderSize, false);
    };
    uint64_t blocks = word(first, 0);
    uint64_t blockSize = word(first, 1);
    uint64_t lastSize = word(first, 2);
    uint64_t available = this->AvailableBytes();
    if (blocks > available / static_cast<uint64_t>(this->HeaderSize) || blockSize > (64u << 20) ||
      lastSize > blockSize || (blocks > 0 && blockSize == 0))
    {
      Fail(what + ": its compression header is corrupt (" + std::to_string(blocks) + " blocks of " +
        std::to_string(blockSize) + " bytes)");
    }
    std::string header = this->TakeChunk((3 + blocks) * static_cast<uint64_t>(this->HeaderSize));
    uint64_t total = 0;
    for (uint64_t b = 0; b < blocks; ++b)
    {
      total += word(header, static_cast<size_t>(3 + b));
      if (total > this->AvailableBytes())
      {
        Fail(what + ": its compressed blocks run past the end of the file");
      }
    }
    // VTK allocates the whole uncompressed size at once: no codec expands more
    // than a few thousand times, and no array LapNav reads needs 2 GiB.
    uint64_t uncompressed = blocks == 0 ? 0 : (blocks - 1) * blockSize + (lastSize == 0 ? blockSize : lastSize);
    if (uncompressed > 8192 * total + 1024 || uncompressed > (uint64_t(1) << 31))
    {
      Fail(what + ": declares " + std::to_string(uncompressed) + " bytes uncompressed from " + std::to_string(total) +
        ", which no codec produces");
    }
  }

private:
  // An upper bound of the decoded bytes left from the current position.
  uint64_t AvailableBytes() const
  {
    uint64_t left = this->Pos < this->Source.size() ? this->Source.size() - this->Pos : 0;
    return this->Base64 ? left / 4 * 3 + 3 : left;
  }

  // `bytes` decoded bytes from the current position; with `peek` the
  // position stays (base64 chunks are consumed whole by TakeChunk).
  std::string Take(size_t bytes, bool peek)
  {
    size_t saved = this->Pos;
    std::string out = this->Base64 ? this->DecodeBase64(bytes) : this->Raw(bytes);
    if (peek)
    {
      this->Pos = saved;
    }
    return out;
  }

  std::string TakeChunk(uint64_t bytes)
  {
    if (bytes > this->AvailableBytes())
    {
      Fail("binary data run past the end of the file");
    }
    if (!this->Base64)
    {
      return this->Raw(static_cast<size_t>(bytes));
    }
    // Whole groups of four characters are decoded, so a chunk's padding is consumed too.
    return this->DecodeBase64(static_cast<size_t>(bytes));
  }

  std::string Raw(size_t bytes)
  {
    if (this->Pos > this->Source.size() || this->Source.size() - this->Pos < bytes)
    {
      Fail("the SPACE marker lies beyond the end of the file");
    }
    std::string out = this->Source.substr(this->Pos, bytes);
    this->Pos += bytes;
    return out;
  }

  // The value of the next base64 character; -1 for '=' padding.
  int NextBase64Value()
  {
    if (this->Pos >= this->Source.size())
    {
      Fail("the SPACE marker lies beyond the end of the file");
    }
    char c = this->Source[this->Pos++];
    if (c >= 'A' && c <= 'Z')
    {
      return c - 'A';
    }
    if (c >= 'a' && c <= 'z')
    {
      return c - 'a' + 26;
    }
    if (c >= '0' && c <= '9')
    {
      return c - '0' + 52;
    }
    if (c == '+')
    {
      return 62;
    }
    if (c == '/')
    {
      return 63;
    }
    if (c == '=')
    {
      return -1;
    }
    Fail("binary data are not valid base64");
  }

  std::string DecodeBase64(size_t bytes)
  {
    std::string out;
    while (out.size() < bytes)
    {
      int v[4];
      int padding = 0;
      for (int& x : v)
      {
        x = this->NextBase64Value();
        if (x < 0)
        {
          ++padding;
          x = 0;
        }
        else if (padding > 0)
        {
          Fail("binary data are not valid base64");
        }
      }
      unsigned int group = (static_cast<unsigned int>(v[0]) << 18) | (static_cast<unsigned int>(v[1]) << 12) |
        (static_cast<unsigned int>(v[2]) << 6) | static_cast<unsigned int>(v[3]);
      int decoded = 3 - padding;
      if (padding > 2 || (decoded < 3 && out.size() + static_cast<size_t>(decoded) < bytes))
      {
        Fail("binary data are not valid base64 (padding inside the data)");
      }
      for (int k = 2; k >= 3 - decoded && out.size() < bytes; --k)
      {
        out.push_back(static_cast<char>((group >> (8 * k)) & 0xffu));
      }
    }
    return out;
  }

  const std::string& Source;
  size_t Pos;
  bool Base64;
  int HeaderSize;
  std::string Compressor;
};

int DecodeSpaceMarker(const std::string& data, const XMLNode& n, const std::map<std::string, std::string>& file,
  size_t appendedStart, bool appendedBase64)
{
  auto attribute = [&n](const char* name) {
    auto it = n.Attributes.find(name);
    return it == n.Attributes.end() ? std::string() : it->second;
  };
  std::string format = attribute("format");
  std::string value;
  if (format.empty() || format == "ascii")
  {
    for (const std::string& code : SplitWhitespace(n.Text))
    {
      long long c;
      if (!ParseInteger(code, c) || c < 0 || c > 255)
      {
        Fail("the SPACE marker holds " + Quote(code) + ", not a character code");
      }
      if (c == 0)
      {
        break;
      }
      value.push_back(static_cast<char>(c));
    }
  }
  else
  {
    auto headerType = file.find("header_type");
    int headerSize = headerType != file.end() && headerType->second == "UInt64" ? 8 : 4;
    auto compressor = file.find("compressor");
    std::string codec = compressor == file.end() ? std::string() : compressor->second;
    std::string bytes;
    if (format == "binary")
    {
      VTPBinaryBlock block(n.Text, 0, true, headerSize, codec);
      bytes = block.Decode(256);
    }
    else
    {
      long long offset;
      if (!ParseInteger(attribute("offset"), offset) || offset < 0 ||
        static_cast<uint64_t>(offset) > data.size() - std::min(data.size(), appendedStart))
      {
        Fail("the SPACE marker's offset lies outside the appended data");
      }
      VTPBinaryBlock block(data, appendedStart + static_cast<size_t>(offset), appendedBase64, headerSize, codec);
      bytes = block.Decode(256);
    }
    value = bytes.substr(0, bytes.find('\0'));
  }
  if (value.find("RAS") != std::string::npos)
  {
    return CoordinateSystemRAS;
  }
  return value.find("LPS") != std::string::npos ? CoordinateSystemLPS : CoordinateSystemUnknown;
}

VTPStructure CheckVTPStructure(const std::string& data)
{
  size_t appended = data.find("<AppendedData");
  XMLScan scan;
  scan.Parser = XML_ParserCreate(nullptr);
  XML_SetUserData(scan.Parser, &scan);
  XML_SetElementHandler(scan.Parser, ScanStart, ScanEnd);
  XML_SetCharacterDataHandler(scan.Parser, ScanText);
  // With appended data, only the XML before it is parsed: what follows is raw.
  size_t length = appended == std::string::npos ? data.size() : appended;
  bool final = appended == std::string::npos;
  XML_Status status = XML_Parse(scan.Parser, data.data(), static_cast<int>(length), final ? 1 : 0);
  std::string xmlError;
  if (status == XML_STATUS_ERROR && !scan.TooMany)
  {
    xmlError = "line " + std::to_string(XML_GetCurrentLineNumber(scan.Parser)) + ": " +
      XML_ErrorString(XML_GetErrorCode(scan.Parser));
  }
  XML_ParserFree(scan.Parser);
  if (scan.TooMany)
  {
    Fail("the XML holds more elements than a poly data file can");
  }
  if (scan.Nodes.empty() || scan.Nodes[0].Name != "VTKFile")
  {
    Fail("not a VTK XML file (no <VTKFile> element)");
  }
  const auto& fileAttributes = scan.Nodes[0].Attributes;
  auto type = fileAttributes.find("type");
  if (type == fileAttributes.end() || type->second != "PolyData")
  {
    Fail("not a VTK XML PolyData file (the <VTKFile> type is not \"PolyData\")");
  }
  if (!xmlError.empty())
  {
    Fail("not a valid XML file: " + xmlError);
  }
  auto require = [](const XMLNode& n, const char* attribute, std::initializer_list<const char*> allowed) {
    auto it = n.Attributes.find(attribute);
    if (it == n.Attributes.end())
    {
      return;
    }
    for (const char* a : allowed)
    {
      if (it->second == a)
      {
        return;
      }
    }
    Fail("line " + std::to_string(n.Line) + ": <" + n.Name + "> has an unknown " + attribute + " " + Quote(it->second));
  };
  auto count = [](const XMLNode& n, const char* attribute, long long low, long long high, bool required) {
    auto it = n.Attributes.find(attribute);
    if (it == n.Attributes.end())
    {
      if (required)
      {
        Fail("line " + std::to_string(n.Line) + ": <" + n.Name + "> has no " + attribute);
      }
      return -1LL;
    }
    long long v;
    if (!ParseInteger(it->second, v) || v < low || v > high)
    {
      Fail("line " + std::to_string(n.Line) + ": <" + n.Name + " " + attribute + "=" + Quote(it->second) +
        "> is not a valid count");
    }
    return v;
  };
  const XMLNode& file = scan.Nodes[0];
  require(file, "byte_order", { "LittleEndian", "BigEndian" });
  require(file, "header_type", { "UInt32", "UInt64" });
  require(file, "compressor", { "vtkZLibDataCompressor", "vtkLZ4DataCompressor", "vtkLZMADataCompressor" });
  auto version = fileAttributes.find("version");
  double v = 0;
  if (version != fileAttributes.end() && (!ParseNumber(version->second, v) || v < 0 || v >= 10))
  {
    Fail("line " + std::to_string(file.Line) + ": unreadable <VTKFile version=" + Quote(version->second) + ">");
  }

  static const std::map<std::string, std::vector<std::string>> parents = { { "PolyData", { "VTKFile" } },
    { "Piece", { "PolyData" } }, { "FieldData", { "PolyData", "Piece" } }, { "PointData", { "Piece" } },
    { "CellData", { "Piece" } }, { "Points", { "Piece" } }, { "Verts", { "Piece" } }, { "Lines", { "Piece" } },
    { "Strips", { "Piece" } }, { "Polys", { "Piece" } },
    { "DataArray", { "FieldData", "PointData", "CellData", "Points", "Verts", "Lines", "Strips", "Polys" } },
    { "Array", { "FieldData", "PointData", "CellData" } } };
  VTPStructure result;
  result.Compressed = fileAttributes.count("compressor") > 0;
  std::vector<size_t> spaceMarkers;
  std::vector<size_t> binaryArrays;
  for (size_t i = 1; i < scan.Nodes.size(); ++i)
  {
    const XMLNode& n = scan.Nodes[i];
    const std::string& parent = n.Parent >= 0 ? scan.Nodes[static_cast<size_t>(n.Parent)].Name : std::string();
    auto allowed = parents.find(n.Name);
    // Cached array ranges: not used, and VTK's information parsing is unobserved.
    if (n.Name == "InformationKey" && n.Parent >= 0 &&
      (parent == "DataArray" || parent == "Array"))
    {
      result.Removed.emplace_back(n.Begin, std::max(n.Begin, n.End));
      continue;
    }
    if (allowed == parents.end())
    {
      // Information keys and their values live inside arrays; nothing else may appear.
      bool insideArray = false;
      for (int p = n.Parent; p >= 0; p = scan.Nodes[static_cast<size_t>(p)].Parent)
      {
        insideArray = insideArray || scan.Nodes[static_cast<size_t>(p)].Name == "DataArray" ||
          scan.Nodes[static_cast<size_t>(p)].Name == "Array";
      }
      if (!insideArray)
      {
        Fail("line " + std::to_string(n.Line) + ": unexpected element <" + n.Name + ">");
      }
      continue;
    }
    if (std::find(allowed->second.begin(), allowed->second.end(), parent) == allowed->second.end())
    {
      Fail("line " + std::to_string(n.Line) + ": <" + n.Name + "> cannot appear inside <" + parent + ">");
    }
    if (n.Name == "Piece")
    {
      for (const char* attribute :
        { "NumberOfPoints", "NumberOfVerts", "NumberOfLines", "NumberOfStrips", "NumberOfPolys" })
      {
        long long c = count(n, attribute, 0, std::numeric_limits<long long>::max(), false);
        if (c < 0)
        {
          continue;
        }
        bool points = std::strcmp(attribute, "NumberOfPoints") == 0;
        if (static_cast<uint64_t>(c) > static_cast<uint64_t>(points ? MaximumNumberOfPoints : MaximumNumberOfCells))
        {
          Fail("<Piece " + std::string(attribute) + "=\"" + std::to_string(c) + "\"> declares more than the " +
            std::to_string(points ? MaximumNumberOfPoints : MaximumNumberOfCells) + " LapNav reads");
        }
        (points ? result.Points : result.Cells) += static_cast<uint64_t>(c);
      }
    }
    else if (n.Name == "DataArray" || n.Name == "Array")
    {
      // VTK finds inline data after the first '>' of the tag: none may hide in a value.
      if (std::count(data.begin() + static_cast<std::ptrdiff_t>(n.Begin),
            data.begin() + static_cast<std::ptrdiff_t>(std::min(n.StartTagEnd, data.size())), '>') != 1)
      {
        Fail("line " + std::to_string(n.Line) + ": <" + n.Name + "> has a '>' inside an attribute value");
      }
      auto t = n.Attributes.find("type");
      if (t == n.Attributes.end())
      {
        Fail("line " + std::to_string(n.Line) + ": <" + n.Name + "> has no type");
      }
      require(n, "type", { "Int8", "UInt8", "Int16", "UInt16", "Int32", "UInt32", "Int64", "UInt64", "Float32",
                           "Float64", "String", "Bit" });
      require(n, "format", { "ascii", "binary", "appended" });
      long long components = count(n, "NumberOfComponents", 1, 10000, false);
      long long tuples = count(n, "NumberOfTuples", 0, MaximumNumberOfCells, false);
      // What VTK will allocate: components x tuples, tuples from the piece.
      int piece = n.Parent;
      while (piece >= 0 && scan.Nodes[static_cast<size_t>(piece)].Name != "Piece")
      {
        piece = scan.Nodes[static_cast<size_t>(piece)].Parent;
      }
      if (piece >= 0 && (parent == "PointData" || parent == "Points" || parent == "CellData"))
      {
        const auto& pa = scan.Nodes[static_cast<size_t>(piece)].Attributes;
        auto number = [&pa](const char* key) {
          auto it = pa.find(key);
          long long v = 0;
          return it != pa.end() && ParseInteger(it->second, v) && v > 0 ? v : 0LL;
        };
        tuples = parent == "CellData"
          ? number("NumberOfVerts") + number("NumberOfLines") + number("NumberOfStrips") + number("NumberOfPolys")
          : number("NumberOfPoints");
      }
      uint64_t values = static_cast<uint64_t>(std::max(1LL, components)) * static_cast<uint64_t>(std::max(0LL, tuples));
      if (values > 4 * static_cast<uint64_t>(MaximumNumberOfCells) ||
        (!result.Compressed && values > 8 * static_cast<uint64_t>(data.size())))
      {
        Fail("line " + std::to_string(n.Line) + ": <" + n.Name + "> declares " + std::to_string(values) +
          " values, more than the file can hold");
      }
      auto format = n.Attributes.find("format");
      if (format != n.Attributes.end() && format->second == "appended")
      {
        if (appended == std::string::npos)
        {
          Fail("line " + std::to_string(n.Line) + ": <" + n.Name + "> refers to appended data, but there is none");
        }
        count(n, "offset", 0, static_cast<long long>(data.size()), true);
      }
      // Arrays named as the active normals, vectors, ... need their component count.
      if (parent == "PointData" || parent == "CellData")
      {
        const auto& roles = scan.Nodes[static_cast<size_t>(n.Parent)].Attributes;
        auto name = n.Attributes.find("Name");
        long long c = components < 0 ? 1 : components;
        for (const auto& role : roles)
        {
          if (name == n.Attributes.end() || role.second != name->second)
          {
            continue;
          }
          bool ok = (role.first != "Normals" && role.first != "Vectors") || c == 3;
          ok = ok && (role.first != "Tensors" || c == 9 || c == 6);
          ok = ok && (role.first != "TCoords" || (c >= 1 && c <= 3));
          if (!ok)
          {
            Fail("line " + std::to_string(n.Line) + ": the " + role.first + " array " + Quote(name->second) + " has " +
              std::to_string(c) + " components");
          }
        }
      }
      if (parent == "Points" && components != 3)
      {
        Fail("line " + std::to_string(n.Line) + ": the points array must have NumberOfComponents=\"3\"");
      }
      // VTK's string-array reading trusts NumberOfTuples, offsets and block
      // sizes, and runs past the data when they lie: string arrays never reach
      // it. Slicer's one-value SPACE marker is decoded here instead.
      if (IsStringArray(n))
      {
        result.Removed.emplace_back(n.Begin, std::max(n.Begin, n.End));
        auto name = n.Attributes.find("Name");
        if (parent == "FieldData" && name != n.Attributes.end() && name->second == "SPACE")
        {
          spaceMarkers.push_back(i);
        }
        continue;
      }
      if (format != n.Attributes.end() && format->second != "ascii")
      {
        binaryArrays.push_back(i);
      }
      bool cells = parent == "Verts" || parent == "Lines" || parent == "Strips" || parent == "Polys";
      if (cells && (t->second == "Float32" || t->second == "Float64" || t->second == "String" || t->second == "Bit"))
      {
        Fail("line " + std::to_string(n.Line) + ": cell arrays must be integers, not " + t->second);
      }
    }
    else if (n.Name == "Points" && n.Children != 1)
    {
      Fail("line " + std::to_string(n.Line) + ": <Points> must hold exactly one DataArray");
    }
  }
  if (result.Points > static_cast<uint64_t>(MaximumNumberOfPoints))
  {
    Fail("the file declares " + std::to_string(result.Points) + " points, more than the " +
      std::to_string(MaximumNumberOfPoints) + " LapNav reads");
  }
  if (result.Cells > static_cast<uint64_t>(MaximumNumberOfCells))
  {
    Fail("the file declares " + std::to_string(result.Cells) + " cells, more than LapNav reads");
  }
  if (appended != std::string::npos)
  {
    size_t close = data.find('>', appended);
    std::string tag = data.substr(appended, close == std::string::npos ? std::string::npos : close - appended);
    if (tag.find("encoding=\"raw\"") == std::string::npos && tag.find("encoding=\"base64\"") == std::string::npos)
    {
      Fail("<AppendedData> must have encoding=\"raw\" or \"base64\"");
    }
  }
  // Appended data start after the '_' that follows the <AppendedData> tag.
  size_t appendedStart = data.size();
  bool appendedBase64 = false;
  if (appended != std::string::npos)
  {
    // VTK's rule: after the tag, skip whitespace; the next character is the '_'
    // marker and the data follow it. Offsets count from there.
    size_t close = data.find('>', appended);
    size_t marker = close == std::string::npos ? data.size() : close + 1;
    while (marker < data.size() && IsSpace(data[marker]))
    {
      ++marker;
    }
    if (marker >= data.size() || data[marker] != '_')
    {
      Fail("<AppendedData> must be followed by the '_' that starts the data");
    }
    appendedStart = marker + 1;
    appendedBase64 = data.substr(appended, close - appended).find("encoding=\"base64\"") != std::string::npos;
  }
  auto headerType = fileAttributes.find("header_type");
  int headerSize = headerType != fileAttributes.end() && headerType->second == "UInt64" ? 8 : 4;
  std::string compressor = result.Compressed ? fileAttributes.find("compressor")->second : std::string();
  for (size_t index : binaryArrays)
  {
    const XMLNode& n = scan.Nodes[index];
    std::string what = "line " + std::to_string(n.Line) + ": <" + n.Name + ">";
    if (n.Attributes.at("format") == "binary")
    {
      VTPBinaryBlock(data, n.StartTagEnd, true, headerSize, compressor).CheckHeader(what);
      continue;
    }
    long long offset = std::stoll(n.Attributes.at("offset")); // checked above
    if (static_cast<uint64_t>(offset) >= data.size() - appendedStart)
    {
      Fail(what + ": its offset lies outside the appended data");
    }
    VTPBinaryBlock(data, appendedStart + static_cast<size_t>(offset), appendedBase64, headerSize, compressor)
      .CheckHeader(what);
  }
  if (!spaceMarkers.empty())
  {
    result.MarkedCoordinateSystem =
      DecodeSpaceMarker(data, scan.Nodes[spaceMarkers.front()], fileAttributes, appendedStart, appendedBase64);
  }
  return result;
}

// ===========================================================================
// STL: read here rather than with vtkSTLReader, whose binary/ASCII guess and
// triangle count come from the file unchecked.
struct FloatKey
{
  std::array<uint32_t, 3> Bits;
  bool operator==(const FloatKey& o) const { return this->Bits == o.Bits; }
};

struct FloatKeyHash
{
  size_t operator()(const FloatKey& k) const
  {
    uint64_t h = 1469598103934665603ull;
    for (uint32_t b : k.Bits)
    {
      h = (h ^ b) * 1099511628211ull;
    }
    return static_cast<size_t>(h);
  }
};

// Merges STL's per-triangle vertex copies into shared points (exact match).
class PointMerger
{
public:
  explicit PointMerger(vtkPoints* points)
    : Points(points)
  {
  }
  vtkIdType Insert(float x, float y, float z)
  {
    float c[3] = { x + 0.0f, y + 0.0f, z + 0.0f }; // -0 and +0 are the same point
    FloatKey key;
    std::memcpy(key.Bits.data(), c, sizeof(c));
    auto it = this->Index.find(key);
    if (it != this->Index.end())
    {
      return it->second;
    }
    vtkIdType id = this->Points->InsertNextPoint(c[0], c[1], c[2]);
    this->Index.emplace(key, id);
    return id;
  }

private:
  vtkPoints* Points;
  std::unordered_map<FloatKey, vtkIdType, FloatKeyHash> Index;
};

bool StartsWithSolid(const std::string& data)
{
  size_t i = 0;
  while (i < data.size() && IsSpace(data[i]))
  {
    ++i;
  }
  return Lower(data.substr(i, 5)) == "solid";
}

ReadResult ReadBinarySTL(const std::string& data, uint64_t triangles)
{
  if (triangles > static_cast<uint64_t>(MaximumNumberOfCells))
  {
    Fail("the STL header declares " + std::to_string(triangles) + " triangles, more than LapNav reads");
  }
  std::string header(data.data(), 80);
  header = header.substr(0, header.find('\0'));
  ReadResult result;
  result.MarkedCoordinateSystem = FindCoordinateSystemMarker(header);
  vtkNew<vtkPoints> points;
  points->SetDataTypeToFloat();
  vtkNew<vtkCellArray> polys;
  polys->AllocateExact(static_cast<vtkIdType>(triangles), 3 * static_cast<vtkIdType>(triangles));
  PointMerger merger(points);
  const auto* p = reinterpret_cast<const unsigned char*>(data.data()) + 84;
  for (uint64_t t = 0; t < triangles; ++t, p += 50)
  {
    vtkIdType ids[3];
    for (int v = 0; v < 3; ++v)
    {
      const unsigned char* q = p + 12 + 12 * v;
      float x = LoadFloat(q, false);
      float y = LoadFloat(q + 4, false);
      float z = LoadFloat(q + 8, false);
      if (!std::isfinite(x) || !std::isfinite(y) || !std::isfinite(z))
      {
        Fail("triangle " + std::to_string(t) + " has a non-finite coordinate (NaN or infinity)");
      }
      ids[v] = merger.Insert(x, y, z);
    }
    polys->InsertNextCell(3, ids);
  }
  result.PolyData = vtkSmartPointer<vtkPolyData>::New();
  result.PolyData->SetPoints(points);
  result.PolyData->SetPolys(polys);
  return result;
}

ReadResult ReadAsciiSTL(const std::string& data)
{
  ReadResult result;
  vtkNew<vtkPoints> points;
  points->SetDataTypeToFloat();
  vtkNew<vtkCellArray> polys;
  PointMerger merger(points);
  enum State
  {
    Outside,
    InSolid,
    InFacet,
    InLoop,
    AfterLoop
  } state = Outside;
  std::string headers;
  std::vector<vtkIdType> loop;
  size_t pos = 0;
  long lineNumber = 0;
  vtkIdType facets = 0;
  auto expect = [&lineNumber](const std::string& wanted, const std::string& found) {
    Fail("not a valid STL file: line " + std::to_string(lineNumber) + ": expected " + wanted + ", found " +
      (found.empty() ? std::string("the end of the line") : Quote(found)));
  };
  while (pos < data.size())
  {
    size_t end = data.find('\n', pos);
    if (end == std::string::npos)
    {
      end = data.size();
    }
    std::string line = data.substr(pos, end - pos);
    pos = end + 1;
    ++lineNumber;
    std::vector<std::string> tokens = SplitWhitespace(line);
    if (tokens.empty())
    {
      continue;
    }
    std::string key = Lower(tokens[0]);
    switch (state)
    {
      case Outside:
        if (key != "solid")
        {
          expect("'solid'", tokens[0]);
        }
        headers += Trim(Trim(line).substr(5)) + "\n";
        state = InSolid;
        break;
      case InSolid:
        if (key == "endsolid")
        {
          state = Outside;
        }
        else if (key == "facet")
        {
          if (tokens.size() != 5 || Lower(tokens[1]) != "normal")
          {
            expect("'facet normal nx ny nz'", line);
          }
          state = InFacet;
        }
        else
        {
          expect("'facet' or 'endsolid'", tokens[0]);
        }
        break;
      case InFacet:
        if (key != "outer" || tokens.size() < 2 || Lower(tokens[1]) != "loop")
        {
          expect("'outer loop'", tokens[0]);
        }
        loop.clear();
        state = InLoop;
        break;
      case InLoop:
        if (key == "vertex")
        {
          double c[3];
          if (tokens.size() != 4 || !ParseNumber(tokens[1], c[0]) || !ParseNumber(tokens[2], c[1]) ||
            !ParseNumber(tokens[3], c[2]))
          {
            expect("'vertex x y z' with three numbers", line);
          }
          if (!std::isfinite(c[0]) || !std::isfinite(c[1]) || !std::isfinite(c[2]))
          {
            Fail("line " + std::to_string(lineNumber) + ": non-finite coordinate (NaN or infinity)");
          }
          loop.push_back(merger.Insert(static_cast<float>(c[0]), static_cast<float>(c[1]), static_cast<float>(c[2])));
        }
        else if (key == "endloop")
        {
          if (loop.size() < 3)
          {
            Fail("not a valid STL file: line " + std::to_string(lineNumber) + ": a facet needs 3 vertices");
          }
          state = AfterLoop;
        }
        else
        {
          expect("'vertex' or 'endloop'", tokens[0]);
        }
        break;
      case AfterLoop:
        if (key != "endfacet")
        {
          expect("'endfacet'", tokens[0]);
        }
        if (++facets > MaximumNumberOfCells)
        {
          Fail("the STL file holds more facets than LapNav reads");
        }
        polys->InsertNextCell(static_cast<vtkIdType>(loop.size()), loop.data());
        state = InSolid;
        break;
    }
  }
  if (state == InFacet || state == InLoop || state == AfterLoop)
  {
    Fail("the file ends inside a facet (the file is truncated)");
  }
  result.MarkedCoordinateSystem = FindCoordinateSystemMarker(headers);
  result.PolyData = vtkSmartPointer<vtkPolyData>::New();
  result.PolyData->SetPoints(points);
  result.PolyData->SetPolys(polys);
  return result;
}

// ===========================================================================
// PLY (Greg Turk's format): read here, with every count checked against the
// bytes left, because VTK's PLY code trusts the header.
enum PlyType
{
  PlyInt8,
  PlyUInt8,
  PlyInt16,
  PlyUInt16,
  PlyInt32,
  PlyUInt32,
  PlyFloat32,
  PlyFloat64
};

int PlyTypeSize(PlyType t)
{
  switch (t)
  {
    case PlyInt8:
    case PlyUInt8: return 1;
    case PlyInt16:
    case PlyUInt16: return 2;
    case PlyInt32:
    case PlyUInt32:
    case PlyFloat32: return 4;
    case PlyFloat64: return 8;
  }
  return 1;
}

bool ParsePlyType(const std::string& name, PlyType& type)
{
  static const std::map<std::string, PlyType> types = { { "char", PlyInt8 }, { "int8", PlyInt8 },
    { "uchar", PlyUInt8 }, { "uint8", PlyUInt8 }, { "short", PlyInt16 }, { "int16", PlyInt16 },
    { "ushort", PlyUInt16 }, { "uint16", PlyUInt16 }, { "int", PlyInt32 }, { "int32", PlyInt32 },
    { "uint", PlyUInt32 }, { "uint32", PlyUInt32 }, { "float", PlyFloat32 }, { "float32", PlyFloat32 },
    { "double", PlyFloat64 }, { "float64", PlyFloat64 } };
  auto it = types.find(name);
  if (it == types.end())
  {
    return false;
  }
  type = it->second;
  return true;
}

struct PlyProperty
{
  std::string Name;
  PlyType Type = PlyFloat32;
  bool IsList = false;
  PlyType CountType = PlyUInt8;
};

struct PlyElement
{
  std::string Name;
  uint64_t Count = 0;
  std::vector<PlyProperty> Properties;
};

class PlyDataReader
{
public:
  PlyDataReader(const std::string& data, size_t pos, int format)
    : Data(data)
    , Pos(pos)
    , Format(format)
  {
  }

  size_t Remaining() const { return this->Data.size() - std::min(this->Pos, this->Data.size()); }
  bool IsAscii() const { return this->Format == 0; }

  double Scalar(PlyType type, const std::string& what)
  {
    if (this->IsAscii())
    {
      std::string token = this->Token(what);
      double v;
      if (!ParseNumber(token, v))
      {
        Fail(what + ": " + Quote(token) + " is not a number");
      }
      return v;
    }
    int size = PlyTypeSize(type);
    if (this->Remaining() < static_cast<size_t>(size))
    {
      Fail("the file ends early inside " + what + " (the file is truncated)");
    }
    const auto* p = reinterpret_cast<const unsigned char*>(this->Data.data() + this->Pos);
    this->Pos += static_cast<size_t>(size);
    bool big = this->Format == 2;
    switch (type)
    {
      case PlyInt8:
      case PlyInt16:
      case PlyInt32: return static_cast<double>(LoadSigned(p, size, big));
      case PlyUInt8:
      case PlyUInt16:
      case PlyUInt32: return static_cast<double>(LoadUnsigned(p, size, big));
      case PlyFloat32: return LoadFloat(p, big);
      case PlyFloat64: return LoadDouble(p, big);
    }
    return 0;
  }

  // A list count or index: must be a whole number.
  int64_t Integer(PlyType type, const std::string& what)
  {
    double v = this->Scalar(type, what);
    if (!std::isfinite(v) || v != std::floor(v) || std::fabs(v) > 9.0e15)
    {
      Fail(what + ": " + FormatNumber(v) + " is not an integer");
    }
    return static_cast<int64_t>(v);
  }

private:
  std::string Token(const std::string& what)
  {
    while (this->Pos < this->Data.size() && IsSpace(this->Data[this->Pos]))
    {
      ++this->Pos;
    }
    if (this->Pos >= this->Data.size())
    {
      Fail("the file ends early inside " + what + " (the file is truncated)");
    }
    size_t start = this->Pos;
    while (this->Pos < this->Data.size() && !IsSpace(this->Data[this->Pos]))
    {
      ++this->Pos;
    }
    return this->Data.substr(start, this->Pos - start);
  }

  const std::string& Data;
  size_t Pos;
  int Format; // 0 ascii, 1 little endian, 2 big endian
};

unsigned char ColorComponent(double v, PlyType type)
{
  if (type == PlyFloat32 || type == PlyFloat64)
  {
    v *= 255.0; // floating colours are in [0, 1]
  }
  if (!(v > 0))
  {
    return 0;
  }
  return static_cast<unsigned char>(std::min(255.0, std::round(v)));
}

// ===========================================================================
// OBJ helpers
struct ObjReference
{
  int64_t Vertex = 0;
  int64_t Normal = 0; // 0: none
};

bool ParseObjReference(const std::string& token, int64_t vertices, int64_t normals, ObjReference& ref)
{
  // v, v/t, v//n or v/t/n; negative numbers count back from the latest.
  std::string parts[3];
  int n = 0;
  size_t start = 0;
  for (size_t i = 0; i <= token.size(); ++i)
  {
    if (i == token.size() || token[i] == '/')
    {
      if (n >= 3)
      {
        return false;
      }
      parts[n++] = token.substr(start, i - start);
      start = i + 1;
    }
  }
  long long v;
  if (!ParseInteger(parts[0], v) || v == 0)
  {
    return false;
  }
  ref.Vertex = v < 0 ? vertices + v + 1 : v;
  ref.Normal = 0;
  if (n == 3 && !parts[2].empty())
  {
    long long vn;
    if (!ParseInteger(parts[2], vn) || vn == 0)
    {
      return false;
    }
    ref.Normal = vn < 0 ? normals + vn + 1 : vn;
  }
  if (n >= 2 && !parts[1].empty())
  {
    long long vt;
    if (!ParseInteger(parts[1], vt))
    {
      return false;
    }
  }
  return true;
}
} // namespace

// ===========================================================================

const char* GetCoordinateSystemAsString(int system)
{
  switch (system)
  {
    case CoordinateSystemRAS: return "RAS";
    case CoordinateSystemLPS: return "LPS";
    default: return "";
  }
}

int GetCoordinateSystemFromString(const std::string& name)
{
  if (name == "RAS")
  {
    return CoordinateSystemRAS;
  }
  if (name == "LPS")
  {
    return CoordinateSystemLPS;
  }
  return CoordinateSystemUnknown;
}

int FindCoordinateSystemMarker(const std::string& text)
{
  size_t ras = text.find("SPACE=RAS");
  size_t lps = text.find("SPACE=LPS");
  if (ras == std::string::npos && lps == std::string::npos)
  {
    return CoordinateSystemUnknown;
  }
  return ras < lps ? CoordinateSystemRAS : CoordinateSystemLPS;
}

vtkUnsignedCharArray* FindColorArray(vtkPolyData* polyData)
{
  auto suitable = [](vtkAbstractArray* a) {
    auto* c = vtkUnsignedCharArray::SafeDownCast(a);
    return (c && (c->GetNumberOfComponents() == 3 || c->GetNumberOfComponents() == 4)) ? c : nullptr;
  };
  vtkPointData* pd = polyData->GetPointData();
  if (auto* c = suitable(pd->GetScalars()))
  {
    return c;
  }
  for (const char* name : { "RGB", "RGBA", "Colors" })
  {
    if (auto* c = suitable(pd->GetAbstractArray(name)))
    {
      return c;
    }
  }
  return nullptr;
}

void ValidatePolyData(vtkPolyData* polyData)
{
  if (!polyData || !polyData->GetPoints() || polyData->GetNumberOfPoints() == 0)
  {
    Fail("the file holds no points");
  }
  vtkIdType n = polyData->GetNumberOfPoints();
  if (n > MaximumNumberOfPoints)
  {
    Fail("the file holds " + std::to_string(n) + " points, more than LapNav reads");
  }
  vtkPoints* points = polyData->GetPoints();
  for (vtkIdType i = 0; i < n; ++i)
  {
    double p[3];
    points->GetPoint(i, p);
    if (!std::isfinite(p[0]) || !std::isfinite(p[1]) || !std::isfinite(p[2]))
    {
      Fail("point " + std::to_string(i) + " has a non-finite coordinate (NaN or infinity)");
    }
  }
  struct Named
  {
    vtkCellArray* Cells;
    const char* Name;
  };
  vtkIdType cells = 0;
  for (const Named& c : { Named{ polyData->GetVerts(), "vertex cell" }, Named{ polyData->GetLines(), "line" },
         Named{ polyData->GetPolys(), "polygon" }, Named{ polyData->GetStrips(), "triangle strip" } })
  {
    if (!c.Cells)
    {
      continue;
    }
    auto it = vtk::TakeSmartPointer(c.Cells->NewIterator());
    vtkIdType index = 0;
    for (it->GoToFirstCell(); !it->IsDoneWithTraversal(); it->GoToNextCell(), ++index)
    {
      vtkIdType npts;
      const vtkIdType* ids;
      it->GetCurrentCell(npts, ids);
      for (vtkIdType k = 0; k < npts; ++k)
      {
        if (ids[k] < 0 || ids[k] >= n)
        {
          Fail(std::string(c.Name) + " " + std::to_string(index) + " refers to point " + std::to_string(ids[k]) +
            ", but the file has only " + std::to_string(n) + " points");
        }
      }
    }
    cells += c.Cells->GetNumberOfCells();
  }
  if (cells > MaximumNumberOfCells)
  {
    Fail("the file holds " + std::to_string(cells) + " cells, more than LapNav reads");
  }
  vtkPointData* pd = polyData->GetPointData();
  for (int a = 0; a < pd->GetNumberOfArrays(); ++a)
  {
    vtkAbstractArray* array = pd->GetAbstractArray(a);
    if (array && array->GetNumberOfTuples() != n)
    {
      Fail(std::string("point data array '") + (array->GetName() ? array->GetName() : "") + "' has " +
        std::to_string(array->GetNumberOfTuples()) + " values for " + std::to_string(n) + " points");
    }
  }
  vtkCellData* cd = polyData->GetCellData();
  for (int a = 0; a < cd->GetNumberOfArrays(); ++a)
  {
    vtkAbstractArray* array = cd->GetAbstractArray(a);
    if (array && array->GetNumberOfTuples() != cells)
    {
      Fail(std::string("cell data array '") + (array->GetName() ? array->GetName() : "") + "' has " +
        std::to_string(array->GetNumberOfTuples()) + " values for " + std::to_string(cells) + " cells");
    }
  }
}

vtkSmartPointer<vtkPolyData> ToPointCloud(vtkPolyData* polyData)
{
  vtkSmartPointer<vtkPolyData> out = vtkSmartPointer<vtkPolyData>::New();
  if (!polyData || !polyData->GetPoints())
  {
    return out;
  }
  out->SetPoints(polyData->GetPoints());
  out->GetPointData()->ShallowCopy(polyData->GetPointData());
  out->SetVerts(MakeVertexCells(polyData->GetNumberOfPoints()));
  return out;
}

vtkSmartPointer<vtkPolyData> ConvertBetweenRASAndLPS(vtkPolyData* polyData)
{
  vtkSmartPointer<vtkPolyData> out = vtkSmartPointer<vtkPolyData>::New();
  if (!polyData)
  {
    return out;
  }
  if (!polyData->GetPoints())
  {
    out->ShallowCopy(polyData);
    return out;
  }
  // A rotation by 180 degrees about z: orientation and winding are kept.
  vtkNew<vtkTransform> flip;
  flip->Scale(-1, -1, 1);
  VTKMessageCapture capture;
  vtkNew<vtkTransformPolyDataFilter> filter;
  capture.ObserveAlgorithm(filter);
  filter->SetTransform(flip);
  filter->SetInputData(polyData);
  filter->Update();
  if (capture.HasError())
  {
    Fail("RAS/LPS conversion failed: " + capture.GetError());
  }
  out->ShallowCopy(filter->GetOutput());
  return out;
}

// --------------------------------------------------------------------------
ReadResult ReadLegacyVTK(const std::string& path)
{
  std::string data = ReadWholeFile(path);
  LegacyVTKScanner scanner(data);
  scanner.Scan();

  for (auto r = scanner.Metadata.rbegin(); r != scanner.Metadata.rend(); ++r)
  {
    data.erase(r->first, r->second - r->first);
  }
  VTKMessageCapture capture;
  vtkNew<vtkPolyDataReader> reader;
  capture.ObserveAlgorithm(reader);
  reader->ReadFromInputStringOn();
  reader->SetBinaryInputString(data.data(), static_cast<int>(data.size()));
  reader->ReadAllScalarsOn();
  reader->ReadAllVectorsOn();
  reader->ReadAllNormalsOn();
  reader->ReadAllTensorsOn();
  reader->ReadAllColorScalarsOn();
  reader->ReadAllTCoordsOn();
  reader->ReadAllFieldsOn();
  reader->Update();
  if (capture.HasError())
  {
    Fail("VTK could not read the file: " + capture.GetError());
  }
  ReadResult result;
  result.PolyData = vtkSmartPointer<vtkPolyData>::New();
  result.PolyData->ShallowCopy(reader->GetOutput());
  if (result.PolyData->GetNumberOfPoints() != scanner.NumberOfPoints)
  {
    Fail("VTK read " + std::to_string(result.PolyData->GetNumberOfPoints()) + " points where the file declares " +
      std::to_string(scanner.NumberOfPoints));
  }
  ValidatePolyData(result.PolyData);
  result.MarkedCoordinateSystem = FindCoordinateSystemMarker(scanner.Title);
  return result;
}

void WriteLegacyVTK(vtkPolyData* polyData, const std::string& path, const WriteOptions& options)
{
  VTKMessageCapture capture;
  vtkNew<vtkPolyDataWriter> writer;
  capture.ObserveAlgorithm(writer);
  // 4.2, as Slicer writes: 5.1 is not read by VTK < 9 and most other software.
  writer->SetFileVersion(vtkPolyDataWriter::VTK_LEGACY_READER_VERSION_4_2);
  writer->SetFileType(options.Binary ? VTK_BINARY : VTK_ASCII);
  writer->SetHeader(SlicerHeader(options.CoordinateSystem).c_str());
  writer->SetInputData(polyData);
  writer->SetFileName(path.c_str());
  int ok = writer->Write();
  if (capture.HasError() || !ok)
  {
    Fail("cannot write the legacy VTK file: " +
      (capture.HasError() ? capture.GetError() : std::string("unknown error")));
  }
}

// --------------------------------------------------------------------------
ReadResult ReadVTP(const std::string& path)
{
  std::string data = ReadWholeFile(path);
  VTPStructure structure = CheckVTPStructure(data);
  const uint64_t declaredPoints = structure.Points;
  const uint64_t declaredCells = structure.Cells;
  // Uncompressed, every coordinate and every cell offset takes at least a byte.
  if (!structure.Compressed && (3 * declaredPoints > data.size() || declaredCells > data.size()))
  {
    Fail("the file declares " + std::to_string(declaredPoints) + " points and " + std::to_string(declaredCells) +
      " cells, but has only " + std::to_string(data.size()) + " bytes (the file is truncated or corrupt)");
  }

  // Offsets into appended data count from its start: removing elements before it is safe.
  std::sort(structure.Removed.begin(), structure.Removed.end());
  for (size_t k = 1; k < structure.Removed.size(); ++k)
  {
    if (structure.Removed[k].first < structure.Removed[k - 1].second)
    {
      Fail("overlapping XML elements"); // expat reports elements nested, never overlapping
    }
  }
  for (auto r = structure.Removed.rbegin(); r != structure.Removed.rend(); ++r)
  {
    data.erase(r->first, r->second - r->first);
  }
  VTKMessageCapture capture;
  vtkNew<ObservedXMLPolyDataReader> reader;
  reader->Capture = &capture;
  // Every connectivity value takes a byte at least, or 1/1100 of one when
  // compressed (zlib's largest ratio is about 1032:1).
  reader->MaximumConnectivity = static_cast<vtkIdType>(
    std::min<uint64_t>(structure.Compressed ? 1100 * static_cast<uint64_t>(data.size()) : data.size(),
      static_cast<uint64_t>(MaximumNumberOfCells) * 4));
  capture.ObserveAlgorithm(reader);
  reader->ReadFromInputStringOn();
  reader->SetInputString(data);
  reader->Update();
  if (capture.HasError())
  {
    Fail("VTK could not read the file: " + capture.GetError());
  }
  ReadResult result;
  result.PolyData = vtkSmartPointer<vtkPolyData>::New();
  result.PolyData->ShallowCopy(reader->GetOutput());
  // VTK drops arrays it cannot decode (a damaged zlib stream) without an error.
  if (static_cast<uint64_t>(result.PolyData->GetNumberOfPoints()) != declaredPoints)
  {
    Fail("VTK read " + std::to_string(result.PolyData->GetNumberOfPoints()) + " points where the file declares " +
      std::to_string(declaredPoints) + " (its data are damaged or truncated)");
  }
  ValidatePolyData(result.PolyData);
  result.MarkedCoordinateSystem = structure.MarkedCoordinateSystem;
  return result;
}

void WriteVTP(vtkPolyData* polyData, const std::string& path, const WriteOptions& options)
{
  vtkNew<vtkPolyData> copy;
  copy->ShallowCopy(polyData);
  vtkNew<vtkFieldData> fieldData;
  if (polyData->GetFieldData())
  {
    fieldData->ShallowCopy(polyData->GetFieldData());
  }
  fieldData->RemoveArray("SPACE");
  vtkNew<vtkStringArray> space;
  space->SetName("SPACE");
  space->InsertNextValue(GetCoordinateSystemAsString(options.CoordinateSystem));
  fieldData->AddArray(space);
  copy->SetFieldData(fieldData);

  VTKMessageCapture capture;
  vtkNew<vtkXMLPolyDataWriter> writer;
  capture.ObserveAlgorithm(writer);
  writer->SetInputData(copy);
  writer->SetFileName(path.c_str());
  if (options.Binary)
  {
    writer->SetCompressorTypeToZLib();
    writer->SetDataModeToAppended();
  }
  else
  {
    writer->SetCompressorTypeToNone();
    writer->SetDataModeToAscii();
  }
  int ok = writer->Write();
  if (capture.HasError() || !ok)
  {
    Fail("cannot write the VTK XML file: " + (capture.HasError() ? capture.GetError() : std::string("unknown error")));
  }
}

// --------------------------------------------------------------------------
ReadResult ReadSTL(const std::string& path)
{
  std::string data = ReadWholeFile(path);
  uint64_t triangles = 0;
  uint64_t expected = 0;
  if (data.size() >= 84)
  {
    triangles = LoadUnsigned(reinterpret_cast<const unsigned char*>(data.data()) + 80, 4, false);
    expected = 84 + 50 * triangles;
  }
  bool solid = StartsWithSolid(data);
  ReadResult result;
  if (data.size() >= 84 && data.size() == expected)
  {
    result = ReadBinarySTL(data, triangles);
  }
  else if (solid)
  {
    result = ReadAsciiSTL(data);
  }
  else if (data.size() >= 84 && data.size() > expected)
  {
    // Some writers pad binary files; the declared triangles are all there.
    result = ReadBinarySTL(data, triangles);
  }
  else if (data.size() < 84)
  {
    Fail("not a valid STL file: too short for a binary STL (" + std::to_string(data.size()) +
      " bytes) and it does not start with 'solid' as an ASCII STL does");
  }
  else
  {
    Fail("not a valid STL file: its binary header declares " + std::to_string(triangles) + " triangles, which need " +
      std::to_string(expected) + " bytes, but the file has " + std::to_string(data.size()) +
      ", and it does not start with 'solid' as an ASCII STL does");
  }
  ValidatePolyData(result.PolyData);
  return result;
}

void WriteSTL(vtkPolyData* polyData, const std::string& path, const WriteOptions& options)
{
  vtkSmartPointer<vtkPolyData> triangles = Triangulate(polyData);
  vtkIdType n = triangles->GetNumberOfPolys();
  if (n == 0)
  {
    Fail("STL holds triangles only, and the model has no polygons");
  }
  if (static_cast<uint64_t>(n) > 0xffffffffu)
  {
    Fail("too many triangles for a binary STL");
  }
  std::string header = SlicerHeader(options.CoordinateSystem);
  std::string out;
  if (options.Binary)
  {
    out.reserve(84 + 50 * static_cast<size_t>(n));
    out += header;
    out.resize(80, '\0');
    StoreLittle(out, static_cast<uint64_t>(n), 4);
  }
  else
  {
    out += "solid " + header + "\n";
  }
  vtkPoints* points = triangles->GetPoints();
  auto it = vtk::TakeSmartPointer(triangles->GetPolys()->NewIterator());
  for (it->GoToFirstCell(); !it->IsDoneWithTraversal(); it->GoToNextCell())
  {
    vtkIdType npts;
    const vtkIdType* ids;
    it->GetCurrentCell(npts, ids);
    double p[3][3];
    for (int v = 0; v < 3; ++v)
    {
      points->GetPoint(ids[v], p[v]);
    }
    double e1[3] = { p[1][0] - p[0][0], p[1][1] - p[0][1], p[1][2] - p[0][2] };
    double e2[3] = { p[2][0] - p[0][0], p[2][1] - p[0][1], p[2][2] - p[0][2] };
    double normal[3] = { e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2], e1[0] * e2[1] - e1[1] * e2[0] };
    double length = std::sqrt(normal[0] * normal[0] + normal[1] * normal[1] + normal[2] * normal[2]);
    for (double& c : normal)
    {
      c = length > 0 ? c / length : 0.0;
    }
    if (options.Binary)
    {
      for (double c : normal)
      {
        StoreFloatLittle(out, static_cast<float>(c));
      }
      for (auto& vertex : p)
      {
        for (double c : vertex)
        {
          StoreFloatLittle(out, static_cast<float>(c));
        }
      }
      StoreLittle(out, 0, 2);
    }
    else
    {
      out += " facet normal " + FormatNumber(static_cast<float>(normal[0])) + " " +
        FormatNumber(static_cast<float>(normal[1])) + " " + FormatNumber(static_cast<float>(normal[2])) +
        "\n  outer loop\n";
      for (auto& vertex : p)
      {
        out += "   vertex " + FormatNumber(static_cast<float>(vertex[0])) + " " +
          FormatNumber(static_cast<float>(vertex[1])) + " " + FormatNumber(static_cast<float>(vertex[2])) + "\n";
      }
      out += "  endloop\n endfacet\n";
    }
  }
  if (!options.Binary)
  {
    out += "endsolid\n";
  }
  WriteWholeFile(path, out);
}

// --------------------------------------------------------------------------
ReadResult ReadPLY(const std::string& path)
{
  std::string data = ReadWholeFile(path);
  // Header: text lines up to "end_header".
  size_t pos = 0;
  auto nextLine = [&data, &pos]() {
    size_t end = data.find('\n', pos);
    if (end == std::string::npos)
    {
      Fail("the PLY header has no 'end_header' line (the file is truncated or not PLY)");
    }
    std::string line = data.substr(pos, end - pos);
    pos = end + 1;
    if (!line.empty() && line.back() == '\r')
    {
      line.pop_back();
    }
    return line;
  };
  if (data.compare(0, 3, "ply") != 0 || Trim(nextLine()) != "ply")
  {
    Fail("not a PLY file: the first line is not 'ply'");
  }
  int format = -1;
  std::vector<PlyElement> elements;
  std::string comments;
  int lineNumber = 1;
  for (;;)
  {
    if (pos > (1u << 20))
    {
      Fail("the PLY header is longer than 1 MiB");
    }
    std::string line = nextLine();
    ++lineNumber;
    std::vector<std::string> t = SplitWhitespace(line);
    std::string where = "PLY header line " + std::to_string(lineNumber) + ": ";
    if (t.empty())
    {
      continue;
    }
    if (t[0] == "end_header")
    {
      break;
    }
    if (t[0] == "comment" || t[0] == "obj_info")
    {
      comments += line + "\n";
    }
    else if (t[0] == "format")
    {
      if (t.size() != 3 || (t[1] != "ascii" && t[1] != "binary_little_endian" && t[1] != "binary_big_endian"))
      {
        Fail(where + "unknown format " + Quote(line));
      }
      format = t[1] == "ascii" ? 0 : (t[1] == "binary_little_endian" ? 1 : 2);
    }
    else if (t[0] == "element")
    {
      long long count;
      if (t.size() != 3 || !ParseInteger(t[2], count) || count < 0)
      {
        Fail(where + "expected 'element <name> <count>', found " + Quote(line));
      }
      PlyElement e;
      e.Name = t[1];
      e.Count = static_cast<uint64_t>(count);
      elements.push_back(e);
    }
    else if (t[0] == "property")
    {
      if (elements.empty())
      {
        Fail(where + "a property before any element");
      }
      PlyProperty p;
      bool ok;
      if (t.size() == 5 && t[1] == "list")
      {
        p.IsList = true;
        p.Name = t[4];
        ok = ParsePlyType(t[2], p.CountType) && ParsePlyType(t[3], p.Type) && p.CountType != PlyFloat32 &&
          p.CountType != PlyFloat64;
      }
      else
      {
        p.Name = t.size() == 3 ? t[2] : "";
        ok = t.size() == 3 && ParsePlyType(t[1], p.Type);
      }
      if (!ok)
      {
        Fail(where + "unreadable property " + Quote(line));
      }
      elements.back().Properties.push_back(p);
    }
    else
    {
      Fail(where + "unknown keyword " + Quote(t[0]));
    }
  }
  if (format < 0)
  {
    Fail("the PLY header has no 'format' line");
  }
  // Every element count against the bytes that remain, before any allocation.
  size_t remaining = data.size() - pos;
  uint64_t needed = 0;
  for (const PlyElement& e : elements)
  {
    uint64_t minimum = 0;
    for (const PlyProperty& p : e.Properties)
    {
      minimum += format == 0 ? 2 : static_cast<uint64_t>(PlyTypeSize(p.IsList ? p.CountType : p.Type));
    }
    if (minimum > 0 && e.Count > (remaining - std::min<uint64_t>(needed, remaining)) / minimum + (format == 0 ? 1 : 0))
    {
      Fail("the PLY header declares " + std::to_string(e.Count) + " " + e.Name + " elements, but only " +
        std::to_string(remaining) + " bytes of data follow (the file is truncated or its header is corrupt)");
    }
    needed += e.Count * minimum;
  }
  const PlyElement* vertexElement = nullptr;
  for (const PlyElement& e : elements)
  {
    if (e.Name == "vertex")
    {
      vertexElement = &e;
    }
  }
  if (!vertexElement)
  {
    Fail("the PLY file has no 'vertex' element");
  }
  if (vertexElement->Count > static_cast<uint64_t>(MaximumNumberOfPoints))
  {
    Fail("the PLY header declares " + std::to_string(vertexElement->Count) + " vertices, more than LapNav reads");
  }
  int xIndex = -1;
  for (size_t i = 0; i < vertexElement->Properties.size(); ++i)
  {
    if (vertexElement->Properties[i].Name == "x" && !vertexElement->Properties[i].IsList)
    {
      xIndex = static_cast<int>(i);
    }
  }
  auto hasScalar = [vertexElement](const char* name) {
    for (const PlyProperty& p : vertexElement->Properties)
    {
      if (p.Name == name && !p.IsList)
      {
        return true;
      }
    }
    return false;
  };
  if (xIndex < 0 || !hasScalar("y") || !hasScalar("z"))
  {
    Fail("the PLY vertices have no x, y, z properties");
  }
  const vtkIdType nv = static_cast<vtkIdType>(vertexElement->Count);
  vtkNew<vtkPoints> points;
  const bool doubleCoordinates = vertexElement->Properties[static_cast<size_t>(xIndex)].Type == PlyFloat64;
  points->SetDataType(doubleCoordinates ? VTK_DOUBLE : VTK_FLOAT);
  points->SetNumberOfPoints(nv);
  vtkSmartPointer<vtkFloatArray> normals;
  if (hasScalar("nx") && hasScalar("ny") && hasScalar("nz"))
  {
    normals = vtkSmartPointer<vtkFloatArray>::New();
    normals->SetName("Normals");
    normals->SetNumberOfComponents(3);
    normals->SetNumberOfTuples(nv);
  }
  vtkSmartPointer<vtkUnsignedCharArray> colors;
  if (hasScalar("red") && hasScalar("green") && hasScalar("blue"))
  {
    bool alpha = hasScalar("alpha");
    colors = vtkSmartPointer<vtkUnsignedCharArray>::New();
    colors->SetName(alpha ? "RGBA" : "RGB");
    colors->SetNumberOfComponents(alpha ? 4 : 3);
    colors->SetNumberOfTuples(nv);
  }
  vtkSmartPointer<vtkDoubleArray> timestamps;
  if (hasScalar("timestamp"))
  {
    timestamps = vtkSmartPointer<vtkDoubleArray>::New();
    timestamps->SetName(TimestampArrayName());
    timestamps->SetNumberOfTuples(nv);
  }
  vtkNew<vtkIdTypeArray> offsets;
  vtkNew<vtkIdTypeArray> connectivity;
  offsets->InsertNextValue(0);
  bool haveFaces = false;

  PlyDataReader reader(data, pos, format);
  for (const PlyElement& e : elements)
  {
    bool isVertex = &e == vertexElement;
    bool isFace = e.Name == "face";
    if (isFace)
    {
      haveFaces = true;
      if (e.Count > static_cast<uint64_t>(MaximumNumberOfCells))
      {
        Fail("the PLY header declares " + std::to_string(e.Count) + " faces, more than LapNav reads");
      }
    }
    // An element without properties occupies no bytes, whatever its count.
    const uint64_t count = e.Properties.empty() ? 0 : e.Count;
    for (uint64_t i = 0; i < count; ++i)
    {
      std::string what = e.Name + " " + std::to_string(i);
      double xyz[3] = { 0, 0, 0 };
      double n[3] = { 0, 0, 0 };
      unsigned char rgba[4] = { 0, 0, 0, 255 };
      for (const PlyProperty& p : e.Properties)
      {
        if (p.IsList)
        {
          int64_t count = reader.Integer(p.CountType, what);
          int size = format == 0 ? 2 : PlyTypeSize(p.Type);
          if (count < 0 || static_cast<uint64_t>(count) > reader.Remaining() / static_cast<uint64_t>(size) + 1)
          {
            Fail(what + " declares a list of " + std::to_string(count) +
              " items, more than the file holds (the file is truncated or corrupt)");
          }
          bool indices = isFace && (p.Name == "vertex_indices" || p.Name == "vertex_index");
          for (int64_t k = 0; k < count; ++k)
          {
            if (indices)
            {
              int64_t id = reader.Integer(p.Type, what);
              if (id < 0 || id >= nv)
              {
                Fail("face " + std::to_string(i) + " refers to vertex " + std::to_string(id) +
                  ", but the file has only " + std::to_string(nv) + " vertices");
              }
              connectivity->InsertNextValue(static_cast<vtkIdType>(id));
            }
            else
            {
              reader.Scalar(p.Type, what);
            }
          }
          if (indices && count > 0)
          {
            offsets->InsertNextValue(connectivity->GetNumberOfValues());
          }
          continue;
        }
        double v = reader.Scalar(p.Type, what);
        if (!isVertex)
        {
          continue;
        }
        const std::string& name = p.Name;
        if (name == "x" || name == "y" || name == "z")
        {
          if (!std::isfinite(v))
          {
            Fail("vertex " + std::to_string(i) + " has a non-finite coordinate (NaN or infinity)");
          }
          xyz[name[0] - 'x'] = v;
        }
        else if (normals && (name == "nx" || name == "ny" || name == "nz"))
        {
          n[name[1] - 'x'] = v;
        }
        else if (colors && (name == "red" || name == "green" || name == "blue" || name == "alpha"))
        {
          int c = name == "red" ? 0 : name == "green" ? 1 : name == "blue" ? 2 : 3;
          rgba[c] = ColorComponent(v, p.Type);
        }
        else if (timestamps && name == "timestamp")
        {
          timestamps->SetValue(static_cast<vtkIdType>(i), v);
        }
      }
      if (isVertex)
      {
        vtkIdType id = static_cast<vtkIdType>(i);
        points->SetPoint(id, xyz);
        if (normals)
        {
          normals->SetTuple3(id, n[0], n[1], n[2]);
        }
        if (colors)
        {
          for (int c = 0; c < colors->GetNumberOfComponents(); ++c)
          {
            colors->SetValue(id * colors->GetNumberOfComponents() + c, rgba[c]);
          }
        }
      }
    }
  }
  ReadResult result;
  result.MarkedCoordinateSystem = FindCoordinateSystemMarker(comments);
  result.PolyData = vtkSmartPointer<vtkPolyData>::New();
  result.PolyData->SetPoints(points);
  if (haveFaces)
  {
    vtkNew<vtkCellArray> polys;
    polys->SetData(offsets, connectivity);
    result.PolyData->SetPolys(polys);
  }
  else
  {
    // A vertices-only file is a point cloud: give each point a vertex cell.
    result.PolyData->SetVerts(MakeVertexCells(nv));
  }
  if (normals)
  {
    result.PolyData->GetPointData()->SetNormals(normals);
  }
  if (colors)
  {
    result.PolyData->GetPointData()->SetScalars(colors);
  }
  if (timestamps)
  {
    result.PolyData->GetPointData()->AddArray(timestamps);
  }
  ValidatePolyData(result.PolyData);
  return result;
}

void WritePLY(vtkPolyData* polyData, const std::string& path, const WriteOptions& options)
{
  vtkPoints* points = polyData->GetPoints();
  vtkIdType nv = points ? points->GetNumberOfPoints() : 0;
  bool doubles = points && points->GetDataType() == VTK_DOUBLE;
  vtkDataArray* normals = polyData->GetPointData()->GetNormals();
  if (normals && (normals->GetNumberOfComponents() != 3 || normals->GetNumberOfTuples() != nv))
  {
    normals = nullptr;
  }
  vtkUnsignedCharArray* colors = FindColorArray(polyData);
  if (colors && colors->GetNumberOfTuples() != nv)
  {
    colors = nullptr;
  }
  vtkDataArray* timestamps = FindTimestamps(polyData);
  if (timestamps && timestamps->GetNumberOfTuples() != nv)
  {
    timestamps = nullptr;
  }
  std::vector<std::vector<vtkIdType>> faces = CollectFaces(polyData);
  size_t largest = 0;
  for (const auto& f : faces)
  {
    largest = std::max(largest, f.size());
  }
  bool wideCounts = largest > 255;

  std::string out = "ply\n";
  out += options.Binary ? "format binary_little_endian 1.0\n" : "format ascii 1.0\n";
  out += "comment " + MarkerText(options.CoordinateSystem) + "\n";
  out += "element vertex " + std::to_string(nv) + "\n";
  const char* coordinateType = doubles ? "double" : "float";
  for (const char* c : { "x", "y", "z" })
  {
    out += std::string("property ") + coordinateType + " " + c + "\n";
  }
  if (normals)
  {
    out += "property float nx\nproperty float ny\nproperty float nz\n";
  }
  if (colors)
  {
    out += "property uchar red\nproperty uchar green\nproperty uchar blue\n";
    if (colors->GetNumberOfComponents() == 4)
    {
      out += "property uchar alpha\n";
    }
  }
  if (timestamps)
  {
    out += "property double timestamp\n";
  }
  if (!faces.empty())
  {
    out += "element face " + std::to_string(faces.size()) + "\n";
    out += wideCounts ? "property list int int vertex_indices\n" : "property list uchar int vertex_indices\n";
  }
  out += "end_header\n";
  for (vtkIdType i = 0; i < nv; ++i)
  {
    double p[3];
    points->GetPoint(i, p);
    std::string line;
    for (double c : p)
    {
      if (options.Binary)
      {
        doubles ? StoreDoubleLittle(out, c) : StoreFloatLittle(out, static_cast<float>(c));
      }
      else
      {
        line += (doubles ? FormatNumber(c) : FormatNumber(static_cast<float>(c))) + " ";
      }
    }
    if (normals)
    {
      double n[3];
      normals->GetTuple(i, n);
      for (double c : n)
      {
        float value = static_cast<float>(c);
        options.Binary ? StoreFloatLittle(out, value) : void(line += FormatNumber(value) + " ");
      }
    }
    if (colors)
    {
      for (int c = 0; c < colors->GetNumberOfComponents(); ++c)
      {
        unsigned char value = colors->GetValue(i * colors->GetNumberOfComponents() + c);
        options.Binary ? StoreLittle(out, value, 1) : void(line += std::to_string(value) + " ");
      }
    }
    if (timestamps)
    {
      double t = timestamps->GetTuple1(i);
      options.Binary ? StoreDoubleLittle(out, t) : void(line += FormatNumber(t) + " ");
    }
    if (!options.Binary)
    {
      line.back() = '\n';
      out += line;
    }
  }
  for (const auto& f : faces)
  {
    if (options.Binary)
    {
      StoreLittle(out, f.size(), wideCounts ? 4 : 1);
      for (vtkIdType id : f)
      {
        StoreLittle(out, static_cast<uint64_t>(id), 4);
      }
    }
    else
    {
      out += std::to_string(f.size());
      for (vtkIdType id : f)
      {
        out += " " + std::to_string(id);
      }
      out += "\n";
    }
  }
  WriteWholeFile(path, out);
}

// --------------------------------------------------------------------------
ReadResult ReadOBJ(const std::string& path)
{
  std::string data = ReadWholeFile(path);
  std::vector<double> v;
  std::vector<double> vn;
  struct Cell
  {
    char Kind; // 'f', 'l', 'p'
    long Line;
    std::vector<ObjReference> Refs;
  };
  std::vector<Cell> cells;
  std::string leadingComments;
  bool seenData = false;
  size_t pos = 0;
  long lineNumber = 0;
  while (pos < data.size())
  {
    size_t end = data.find('\n', pos);
    if (end == std::string::npos)
    {
      end = data.size();
    }
    std::string line = data.substr(pos, end - pos);
    pos = end + 1;
    ++lineNumber;
    std::string where = "line " + std::to_string(lineNumber) + ": ";
    size_t first = line.find_first_not_of(" \t\r");
    if (first == std::string::npos)
    {
      continue;
    }
    if (line[first] == '#')
    {
      if (!seenData)
      {
        leadingComments += line + "\n";
      }
      continue;
    }
    seenData = true;
    std::vector<std::string> t = SplitWhitespace(line);
    const std::string& key = t[0];
    if (key == "v" || key == "vn")
    {
      std::vector<double>& target = key == "v" ? v : vn;
      if (t.size() < 4)
      {
        Fail(where + "'" + key + "' needs three numbers");
      }
      for (int c = 1; c <= 3; ++c)
      {
        double value;
        if (!ParseNumber(t[static_cast<size_t>(c)], value))
        {
          Fail(where + Quote(t[static_cast<size_t>(c)]) + " is not a number");
        }
        if (key == "v" && !std::isfinite(value))
        {
          Fail(where + "non-finite coordinate (NaN or infinity)");
        }
        target.push_back(value);
      }
      if (key == "v" && static_cast<vtkIdType>(v.size() / 3) > MaximumNumberOfPoints)
      {
        Fail("the file holds more vertices than LapNav reads");
      }
    }
    else if (key == "f" || key == "l" || key == "p")
    {
      size_t minimum = key == "f" ? 3 : (key == "l" ? 2 : 1);
      if (t.size() - 1 < minimum)
      {
        Fail(where + "'" + key + "' needs at least " + std::to_string(minimum) + " vertices");
      }
      Cell cell{ key[0], lineNumber, {} };
      for (size_t k = 1; k < t.size(); ++k)
      {
        ObjReference ref;
        if (!ParseObjReference(t[k], static_cast<int64_t>(v.size() / 3), static_cast<int64_t>(vn.size() / 3), ref))
        {
          Fail(where + "unreadable vertex reference " + Quote(t[k]));
        }
        cell.Refs.push_back(ref);
      }
      cells.push_back(std::move(cell));
      if (static_cast<vtkIdType>(cells.size()) > MaximumNumberOfCells)
      {
        Fail("the file holds more cells than LapNav reads");
      }
    }
    // Groups, materials, smoothing, texture coordinates: not kept.
  }
  const int64_t nv = static_cast<int64_t>(v.size() / 3);
  const int64_t nn = static_cast<int64_t>(vn.size() / 3);
  vtkNew<vtkPoints> points;
  points->SetDataTypeToDouble();
  points->SetNumberOfPoints(nv);
  for (int64_t i = 0; i < nv; ++i)
  {
    points->SetPoint(i, &v[static_cast<size_t>(3 * i)]);
  }
  // Point normals when every vertex used with a normal always has the same one.
  std::vector<int64_t> normalOf(static_cast<size_t>(nv), 0);
  bool normalsConsistent = nn > 0;
  vtkNew<vtkCellArray> verts;
  vtkNew<vtkCellArray> lines;
  vtkNew<vtkCellArray> polys;
  std::vector<vtkIdType> ids;
  for (const Cell& cell : cells)
  {
    ids.clear();
    for (const ObjReference& ref : cell.Refs)
    {
      if (ref.Vertex < 1 || ref.Vertex > nv)
      {
        Fail("line " + std::to_string(cell.Line) + ": vertex index " + std::to_string(ref.Vertex) +
          " is out of range (the file has " + std::to_string(nv) + " vertices)");
      }
      if (ref.Normal != 0 && (ref.Normal < 1 || ref.Normal > nn))
      {
        Fail("line " + std::to_string(cell.Line) + ": normal index " + std::to_string(ref.Normal) +
          " is out of range (the file has " + std::to_string(nn) + " normals)");
      }
      if (cell.Kind == 'f' && normalsConsistent)
      {
        int64_t& assigned = normalOf[static_cast<size_t>(ref.Vertex - 1)];
        if (ref.Normal == 0)
        {
          normalsConsistent = false;
        }
        else if (assigned == 0)
        {
          assigned = ref.Normal;
        }
        else if (assigned != ref.Normal &&
          !std::equal(&vn[static_cast<size_t>(3 * (assigned - 1))], &vn[static_cast<size_t>(3 * assigned)],
            &vn[static_cast<size_t>(3 * (ref.Normal - 1))]))
        {
          normalsConsistent = false; // per-corner normals cannot become point normals
        }
      }
      ids.push_back(static_cast<vtkIdType>(ref.Vertex - 1));
    }
    vtkCellArray* target = cell.Kind == 'f' ? polys.GetPointer()
                                            : (cell.Kind == 'l' ? lines.GetPointer() : verts.GetPointer());
    target->InsertNextCell(static_cast<vtkIdType>(ids.size()), ids.data());
  }
  ReadResult result;
  result.MarkedCoordinateSystem = FindCoordinateSystemMarker(leadingComments);
  result.PolyData = vtkSmartPointer<vtkPolyData>::New();
  result.PolyData->SetPoints(points);
  if (verts->GetNumberOfCells() > 0)
  {
    result.PolyData->SetVerts(verts);
  }
  if (lines->GetNumberOfCells() > 0)
  {
    result.PolyData->SetLines(lines);
  }
  if (polys->GetNumberOfCells() > 0)
  {
    result.PolyData->SetPolys(polys);
  }
  if (normalsConsistent)
  {
    vtkNew<vtkFloatArray> normals;
    normals->SetName("Normals");
    normals->SetNumberOfComponents(3);
    normals->SetNumberOfTuples(nv);
    for (int64_t i = 0; i < nv; ++i)
    {
      int64_t k = normalOf[static_cast<size_t>(i)];
      if (k == 0)
      {
        normals->SetTuple3(i, 0, 0, 0);
      }
      else
      {
        const double* n = &vn[static_cast<size_t>(3 * (k - 1))];
        normals->SetTuple3(i, n[0], n[1], n[2]);
      }
    }
    result.PolyData->GetPointData()->SetNormals(normals);
  }
  ValidatePolyData(result.PolyData);
  return result;
}

void WriteOBJ(vtkPolyData* polyData, const std::string& path, const WriteOptions& options)
{
  vtkPoints* points = polyData->GetPoints();
  vtkIdType nv = points ? points->GetNumberOfPoints() : 0;
  vtkDataArray* normals = polyData->GetPointData()->GetNormals();
  if (normals && (normals->GetNumberOfComponents() != 3 || normals->GetNumberOfTuples() != nv))
  {
    normals = nullptr;
  }
  std::string out = "# " + SlicerHeader(options.CoordinateSystem) + "\n";
  for (vtkIdType i = 0; i < nv; ++i)
  {
    double p[3];
    points->GetPoint(i, p);
    out += "v " + FormatNumber(p[0]) + " " + FormatNumber(p[1]) + " " + FormatNumber(p[2]) + "\n";
  }
  if (normals)
  {
    for (vtkIdType i = 0; i < nv; ++i)
    {
      double n[3];
      normals->GetTuple(i, n);
      out += "vn " + FormatNumber(n[0]) + " " + FormatNumber(n[1]) + " " + FormatNumber(n[2]) + "\n";
    }
  }
  auto reference = [normals](vtkIdType id) {
    std::string k = std::to_string(id + 1);
    return normals ? k + "//" + k : k;
  };
  auto writeCells = [&out, &reference](vtkCellArray* cells, const char* key) {
    if (!cells)
    {
      return;
    }
    auto it = vtk::TakeSmartPointer(cells->NewIterator());
    for (it->GoToFirstCell(); !it->IsDoneWithTraversal(); it->GoToNextCell())
    {
      vtkIdType n;
      const vtkIdType* ids;
      it->GetCurrentCell(n, ids);
      out += key;
      for (vtkIdType k = 0; k < n; ++k)
      {
        out += " " + reference(ids[k]);
      }
      out += "\n";
    }
  };
  writeCells(polyData->GetVerts(), "p");
  writeCells(polyData->GetLines(), "l");
  for (const auto& f : CollectFaces(polyData))
  {
    out += "f";
    for (vtkIdType id : f)
    {
      out += " " + reference(id);
    }
    out += "\n";
  }
  WriteWholeFile(path, out);
}

// --------------------------------------------------------------------------
ReadResult ReadPointText(const std::string& path)
{
  std::string data = ReadWholeFile(path);
  std::vector<double> xyz;
  std::vector<double> normals;
  std::string comments;
  size_t columns = 0;
  size_t pos = 0;
  long lineNumber = 0;
  while (pos < data.size())
  {
    size_t end = data.find('\n', pos);
    if (end == std::string::npos)
    {
      end = data.size();
    }
    std::string line = data.substr(pos, end - pos);
    pos = end + 1;
    ++lineNumber;
    size_t hash = line.find('#');
    if (hash != std::string::npos)
    {
      comments += line.substr(hash) + "\n";
      line.erase(hash);
    }
    std::replace(line.begin(), line.end(), ',', ' ');
    std::vector<std::string> t = SplitWhitespace(line);
    if (t.empty())
    {
      continue;
    }
    std::string where = "line " + std::to_string(lineNumber) + ": ";
    if (t.size() != 3 && t.size() != 6)
    {
      Fail(where + "expected 3 columns (x y z) or 6 (x y z nx ny nz), found " + std::to_string(t.size()));
    }
    if (columns == 0)
    {
      columns = t.size();
    }
    else if (t.size() != columns)
    {
      Fail(where + "has " + std::to_string(t.size()) + " columns, but earlier lines have " + std::to_string(columns));
    }
    for (size_t c = 0; c < t.size(); ++c)
    {
      double value;
      if (!ParseNumber(t[c], value))
      {
        Fail(where + Quote(t[c]) + " is not a number");
      }
      if (!std::isfinite(value))
      {
        Fail(where + "non-finite value (NaN or infinity)");
      }
      (c < 3 ? xyz : normals).push_back(value);
    }
    if (static_cast<vtkIdType>(xyz.size() / 3) > MaximumNumberOfPoints)
    {
      Fail("the file holds more points than LapNav reads");
    }
  }
  const vtkIdType n = static_cast<vtkIdType>(xyz.size() / 3);
  ReadResult result;
  result.MarkedCoordinateSystem = FindCoordinateSystemMarker(comments);
  result.PolyData = vtkSmartPointer<vtkPolyData>::New();
  vtkNew<vtkPoints> points;
  points->SetDataTypeToDouble();
  points->SetNumberOfPoints(n);
  for (vtkIdType i = 0; i < n; ++i)
  {
    points->SetPoint(i, &xyz[static_cast<size_t>(3 * i)]);
  }
  result.PolyData->SetPoints(points);
  result.PolyData->SetVerts(MakeVertexCells(n));
  if (columns == 6)
  {
    vtkNew<vtkDoubleArray> array;
    array->SetName("Normals");
    array->SetNumberOfComponents(3);
    array->SetNumberOfTuples(n);
    for (vtkIdType i = 0; i < n; ++i)
    {
      array->SetTuple(i, &normals[static_cast<size_t>(3 * i)]);
    }
    result.PolyData->GetPointData()->SetNormals(array);
  }
  ValidatePolyData(result.PolyData);
  return result;
}

void WritePointText(vtkPolyData* polyData, const std::string& path, const WriteOptions& options)
{
  vtkPoints* points = polyData->GetPoints();
  vtkIdType n = points ? points->GetNumberOfPoints() : 0;
  vtkDataArray* normals = polyData->GetPointData()->GetNormals();
  if (normals && (normals->GetNumberOfComponents() != 3 || normals->GetNumberOfTuples() != n))
  {
    normals = nullptr;
  }
  std::string out = "# LapNav point cloud, millimetres. " + MarkerText(options.CoordinateSystem) + "\n";
  out += normals ? "# x y z nx ny nz\n" : "# x y z\n";
  for (vtkIdType i = 0; i < n; ++i)
  {
    double p[3];
    points->GetPoint(i, p);
    out += FormatNumber(p[0]) + " " + FormatNumber(p[1]) + " " + FormatNumber(p[2]);
    if (normals)
    {
      double v[3];
      normals->GetTuple(i, v);
      out += " " + FormatNumber(v[0]) + " " + FormatNumber(v[1]) + " " + FormatNumber(v[2]);
    }
    out += "\n";
  }
  WriteWholeFile(path, out);
}

// --------------------------------------------------------------------------
ReadResult ReadFile(const std::string& path, const std::string& extension)
{
  if (extension == ".vtk")
  {
    return ReadLegacyVTK(path);
  }
  if (extension == ".vtp")
  {
    return ReadVTP(path);
  }
  if (extension == ".stl")
  {
    return ReadSTL(path);
  }
  if (extension == ".ply")
  {
    return ReadPLY(path);
  }
  if (extension == ".obj")
  {
    return ReadOBJ(path);
  }
  if (extension == ".xyz" || extension == ".txt")
  {
    return ReadPointText(path);
  }
  Fail("no reader for files of type " + Quote(extension));
}

void WriteFile(
  vtkPolyData* polyData, const std::string& path, const std::string& extension, const WriteOptions& options)
{
  if (!polyData || !polyData->GetPoints() || polyData->GetNumberOfPoints() == 0)
  {
    Fail("there are no points to write");
  }
  if (extension == ".vtk")
  {
    WriteLegacyVTK(polyData, path, options);
  }
  else if (extension == ".vtp")
  {
    WriteVTP(polyData, path, options);
  }
  else if (extension == ".stl")
  {
    WriteSTL(polyData, path, options);
  }
  else if (extension == ".ply")
  {
    WritePLY(polyData, path, options);
  }
  else if (extension == ".obj")
  {
    WriteOBJ(polyData, path, options);
  }
  else if (extension == ".xyz" || extension == ".txt")
  {
    WritePointText(polyData, path, options);
  }
  else
  {
    Fail("no writer for files of type " + Quote(extension));
  }
}
} // namespace mrmlmodelio
