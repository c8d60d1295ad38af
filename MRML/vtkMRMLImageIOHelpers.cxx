#include "vtkMRMLImageIOHelpers.h"

#include "vtkMRMLStorageNode.h"

#include <vtkDataArray.h>
#include <vtkImageData.h>
#include <vtkMatrix4x4.h>
#include <vtkNew.h>
#include <vtkPointData.h>
#include <vtkType.h>

#include <itkGDCMImageIO.h>
#include <itkGDCMImageIOFactory.h>
#include <itkGDCMSeriesFileNames.h>
#include <itkImage.h>
#include <itkImageFileReader.h>
#include <itkImageFileWriter.h>
#include <itkImageIOBase.h>
#include <itkImageIOFactory.h>
#include <itkImageSeriesReader.h>
#include <itkMetaDataObject.h>
#include <itkMetaImageIOFactory.h>
#include <itkNiftiImageIOFactory.h>
#include <itkNrrdImageIOFactory.h>
#include <itk_zlib.h>

#include <algorithm>
#include <cctype>
#include <climits>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>
#include <mutex>
#include <sstream>
#include <stdexcept>
#include <vector>

namespace fs = std::filesystem;

namespace
{
using IOComponent = itk::IOComponentEnum;

// Deflate cannot shrink data by more than about 1032:1, so a compressed file
// of n bytes never holds more than this many times n bytes of voxels.
constexpr double MaximumCompressionRatio = 1100.0;

std::string ITKMessage(const itk::ExceptionObject& e)
{
  std::string d = e.GetDescription();
  while (!d.empty() && (d.back() == '\n' || d.back() == ' '))
  {
    d.pop_back();
  }
  return d;
}

int ToVTKScalarType(IOComponent type)
{
  switch (type)
  {
    case IOComponent::UCHAR:
      return VTK_UNSIGNED_CHAR;
    case IOComponent::CHAR:
      return VTK_SIGNED_CHAR;
    case IOComponent::USHORT:
      return VTK_UNSIGNED_SHORT;
    case IOComponent::SHORT:
      return VTK_SHORT;
    case IOComponent::UINT:
      return VTK_UNSIGNED_INT;
    case IOComponent::INT:
      return VTK_INT;
    case IOComponent::FLOAT:
      return VTK_FLOAT;
    case IOComponent::DOUBLE:
      return VTK_DOUBLE;
    default:
      return 0;
  }
}

std::string Plural(size_t n, const char* word)
{
  return std::to_string(n) + " " + word + (n == 1 ? "" : "s");
}

// LPS (ITK) <-> RAS: the first two coordinates change sign.
constexpr double LPSSign[3] = { -1.0, -1.0, 1.0 };

vtkMRMLImageGeometry GeometryFromLPS(const double originLPS[3], const double spacing[3], const double dirLPS[3][3])
{
  vtkMRMLImageGeometry g;
  double origin[3];
  double dirs[3][3];
  for (int r = 0; r < 3; ++r)
  {
    origin[r] = LPSSign[r] * originLPS[r];
    for (int c = 0; c < 3; ++c)
    {
      dirs[r][c] = LPSSign[r] * dirLPS[r][c];
    }
  }
  g.SetOrigin(origin);
  g.SetSpacing(spacing);
  g.SetIJKToRASDirections(dirs);
  // Directions that are not unit vectors scale their axis, as ITK applies
  // them: fold the length into the spacing so that the directions are unit.
  bool unit = true;
  for (int c = 0; c < 3; ++c)
  {
    double norm2 = dirs[0][c] * dirs[0][c] + dirs[1][c] * dirs[1][c] + dirs[2][c] * dirs[2][c];
    unit = unit && std::abs(norm2 - 1.0) < 1e-12;
  }
  vtkNew<vtkMatrix4x4> ijkToRAS;
  g.GetIJKToRASMatrix(ijkToRAS);
  vtkMRMLImageGeometry normalized;
  if (!unit && normalized.SetIJKToRASMatrix(ijkToRAS))
  {
    return normalized;
  }
  return g;
}

void CheckGeometry(const vtkMRMLImageGeometry& g)
{
  std::string problem = g.Validate();
  if (!problem.empty())
  {
    throw std::runtime_error("invalid image geometry: " + problem);
  }
}

std::map<std::string, std::string> StringMetaData(const itk::MetaDataDictionary& dictionary)
{
  std::map<std::string, std::string> out;
  for (const std::string& key : dictionary.GetKeys())
  {
    std::string value;
    if (itk::ExposeMetaData<std::string>(dictionary, key, value))
    {
      out[key] = value;
    }
  }
  return out;
}

// Geometry numbers in a header, checked before ITK sees them: ITK's readers
// abort (vnl assert) or never return (SVD) on non-finite or overflowing ones.
enum class GeometryNumber
{
  Spacing,
  Origin,
  Direction
};

constexpr double MaximumGeometryMagnitude = 1e9; // mm; beyond any scanner

void CheckGeometryNumber(GeometryNumber kind, double v)
{
  static const char* const finiteMessage[] = { "spacing must be positive and finite", "origin is not finite",
    "axis directions are not finite" };
  static const char* const names[] = { "spacing", "origin", "axis direction" };
  int k = static_cast<int>(kind);
  if (!std::isfinite(v))
  {
    throw std::runtime_error(std::string("invalid image geometry: ") + finiteMessage[k]);
  }
  if (std::abs(v) > MaximumGeometryMagnitude)
  {
    std::ostringstream what;
    what << "invalid image geometry: " << names[k] << " value " << v << " is out of range";
    throw std::runtime_error(what.str());
  }
}

// Every number in a header value such as "(1,0,0) (0,1,0) none" or "0.5 0.5 2".
void CheckGeometryNumbers(GeometryNumber kind, const std::string& value)
{
  std::string lower = value;
  std::transform(lower.begin(), lower.end(), lower.begin(), [](unsigned char c) { return std::tolower(c); });
  if (lower.find("nan") != std::string::npos || lower.find("inf") != std::string::npos)
  {
    CheckGeometryNumber(kind, std::nan(""));
  }
  const char* p = value.c_str();
  while (*p)
  {
    if (std::strchr("0123456789+-.", *p))
    {
      char* end = nullptr;
      double v = std::strtod(p, &end);
      if (end != p)
      {
        CheckGeometryNumber(kind, v);
        p = end;
        continue;
      }
    }
    ++p;
  }
}

// The header lines of a NRRD file (text up to the first empty line).
std::vector<std::string> NRRDHeaderLines(const std::string& path)
{
  std::vector<std::string> lines;
  std::string ext = vtkMRMLStorageNode::GetLowercaseExtension(path);
  if (ext != ".nrrd" && ext != ".nhdr" && ext != ".seg.nrrd" && ext != ".seg.nhdr")
  {
    return lines;
  }
  std::ifstream in(path, std::ios::binary);
  std::string line;
  while (lines.size() < 10000 && std::getline(in, line) && !line.empty() && line != "\r")
  {
    lines.push_back(line);
  }
  return lines;
}

// Voxels in another file: the header's own size says nothing about them.
bool IsDetachedHeader(const std::string& path)
{
  std::string ext = vtkMRMLStorageNode::GetLowercaseExtension(path);
  if (ext == ".nhdr" || ext == ".seg.nhdr" || ext == ".mhd" || ext == ".hdr")
  {
    return true;
  }
  for (const std::string& line : NRRDHeaderLines(path))
  {
    if (line.rfind("data file:", 0) == 0 || line.rfind("datafile:", 0) == 0)
    {
      return true;
    }
  }
  return false;
}

// ITK's bundled NrrdIO (teem) parses per-axis fields into fixed arrays
// (NRRD_DIM_MAX = 16 axes, NRRD_SPACE_DIM_MAX = 8 components): a long run of
// commas in "space directions" smashes its stack (found by the loader fuzz
// test). Check the shape of those fields before ITK sees them.
void CheckNRRDHeaderStructure(const std::vector<std::string>& lines)
{
  auto fail = [](size_t lineNumber, const std::string& what) {
    throw std::runtime_error("malformed NRRD header, line " + std::to_string(lineNumber + 1) + ": " + what);
  };
  auto checkVector = [&](size_t n, const std::string& token) {
    if (token.size() < 2 || token.front() != '(' || token.back() != ')')
    {
      fail(n, "a vector must look like (x,y,z), found '" + token.substr(0, 40) + "'");
    }
    std::string inner = token.substr(1, token.size() - 2);
    size_t components = 1;
    size_t start = 0;
    for (size_t i = 0; i <= inner.size(); ++i)
    {
      if (i == inner.size() || inner[i] == ',')
      {
        if (i == start)
        {
          fail(n, "empty vector component");
        }
        start = i + 1;
        components += i < inner.size();
      }
      else if (inner[i] == '(' || inner[i] == ')')
      {
        fail(n, "nested parentheses in a vector");
      }
    }
    if (components > 8)
    {
      fail(n, "a vector has more than 8 components");
    }
  };
  static const std::set<std::string> perAxis = { "sizes", "spacings", "thicknesses", "axis mins", "axismins",
    "axis maxs", "axismaxs", "centers", "centerings", "kinds", "space directions" };
  for (size_t n = 0; n < lines.size(); ++n)
  {
    const std::string& line = lines[n];
    size_t colon = line.find(':');
    bool keyValue = colon != std::string::npos && line.compare(colon, 2, ":=") == 0;
    // Field lines go through fixed-size buffers in NrrdIO; key:=value lines
    // (Slicer's segment metadata) are kept in growing strings.
    if (line.size() > (keyValue ? size_t(1) << 20 : size_t(1024)))
    {
      fail(n, "line too long");
    }
    if (colon == std::string::npos || keyValue)
    {
      continue;
    }
    std::string field = line.substr(0, colon);
    std::istringstream tokens(line.substr(colon + 1));
    std::vector<std::string> items;
    for (std::string t; tokens >> t;)
    {
      items.push_back(t);
    }
    if (perAxis.count(field) && items.size() > 16)
    {
      fail(n, "'" + field + "' lists more than 16 axes");
    }
    for (const std::string& t : items)
    {
      if (t.size() > 128)
      {
        fail(n, "'" + field + "' has a value longer than 128 characters");
      }
    }
    if (field == "dimension" && (items.size() != 1 || items[0].size() > 2))
    {
      fail(n, "'dimension' must be one small number");
    }
    if (field == "space directions")
    {
      for (const std::string& t : items)
      {
        if (t != "none")
        {
          checkVector(n, t);
        }
      }
    }
    else if (field == "space origin")
    {
      if (items.size() != 1)
      {
        fail(n, "'space origin' must be one vector (x,y,z)");
      }
      checkVector(n, items[0]);
    }
  }
}

// ITK reads a NRRD "spacings: nan" as spacing 1 without a word; look first.
void CheckNRRDHeaderNumbers(const std::string& path)
{
  CheckNRRDHeaderStructure(NRRDHeaderLines(path));
  for (const std::string& line : NRRDHeaderLines(path))
  {
    size_t colon = line.find(':');
    if (colon == std::string::npos || line.compare(colon, 2, ":=") == 0)
    {
      continue;
    }
    std::string field = line.substr(0, colon);
    std::string value = line.substr(colon + 1);
    if (field == "spacings" || field == "space directions")
    {
      CheckGeometryNumbers(field == "spacings" ? GeometryNumber::Spacing : GeometryNumber::Direction, value);
    }
    else if (field == "space origin")
    {
      CheckGeometryNumbers(GeometryNumber::Origin, value);
    }
  }
}

// NIfTI-1 header fields the library reads (nifti1.h offsets), in file byte order.
template <typename T>
T NiftiField(const unsigned char* header, size_t offset, bool swap)
{
  unsigned char b[sizeof(T)];
  std::memcpy(b, header + offset, sizeof(T));
  if (swap)
  {
    std::reverse(b, b + sizeof(T));
  }
  T v;
  std::memcpy(&v, b, sizeof(T));
  return v;
}

// ITK's NIfTI reader aborts on a non-finite sform or quaternion, replaces a
// NaN pixdim by 1 and quietly accepts a file cut short (the missing voxels
// are garbage): check the header first and, with `countData`, the bytes.
void CheckNIfTIFile(const std::string& path, bool countData)
{
  std::string ext = vtkMRMLStorageNode::GetLowercaseExtension(path);
  if (ext != ".nii" && ext != ".nii.gz")
  {
    return;
  }
  gzFile f = gzopen(path.c_str(), "rb"); // reads uncompressed files too
  if (!f)
  {
    return;
  }
  unsigned char header[348];
  int got = gzread(f, header, sizeof(header));
  if (got != static_cast<int>(sizeof(header)))
  {
    gzclose(f);
    return; // too short for NIfTI-1: ITK will say what it is
  }
  int32_t sizeofHdr = NiftiField<int32_t>(header, 0, false);
  bool swap = sizeofHdr != 348;
  if (swap && NiftiField<int32_t>(header, 0, true) != 348)
  {
    gzclose(f);
    return; // not NIfTI-1
  }
  auto check = [&](GeometryNumber kind, size_t offset, int n) {
    for (int i = 0; i < n; ++i)
    {
      CheckGeometryNumber(kind, NiftiField<float>(header, offset + 4 * static_cast<size_t>(i), swap));
    }
  };
  try
  {
    check(GeometryNumber::Spacing, 80, 3);    // pixdim[1..3]
    check(GeometryNumber::Direction, 256, 3); // quatern_b, c, d
    check(GeometryNumber::Origin, 268, 3);    // qoffset_x, y, z
    check(GeometryNumber::Direction, 280, 3); // srow_x (its 4th value is an origin)
    check(GeometryNumber::Direction, 296, 3);
    check(GeometryNumber::Direction, 312, 3);
    check(GeometryNumber::Origin, 292, 1);
    check(GeometryNumber::Origin, 308, 1);
    check(GeometryNumber::Origin, 324, 1);
  }
  catch (...)
  {
    gzclose(f);
    throw;
  }
  if (!countData)
  {
    gzclose(f);
    return;
  }
  int16_t nd = NiftiField<int16_t>(header, 40, swap);
  int16_t bitpix = NiftiField<int16_t>(header, 72, swap);
  float voxOffset = NiftiField<float>(header, 108, swap);
  double needed = std::isfinite(voxOffset) ? std::max(352.0, static_cast<double>(voxOffset)) : 352.0;
  double voxels = 1;
  for (int i = 1; i <= std::min<int>(nd, 7); ++i)
  {
    voxels *= std::max<int16_t>(1, NiftiField<int16_t>(header, 40 + 2 * static_cast<size_t>(i), swap));
  }
  needed += voxels * std::max<int16_t>(0, bitpix) / 8.0;
  double total = sizeof(header);
  std::vector<unsigned char> buffer(1 << 18);
  while (total < needed)
  {
    int n = gzread(f, buffer.data(), static_cast<unsigned>(buffer.size()));
    if (n <= 0)
    {
      break;
    }
    total += n;
  }
  gzclose(f);
  if (total < needed)
  {
    std::ostringstream what;
    what << "cannot read the voxel data: the file is truncated (" << static_cast<long long>(needed)
         << " bytes expected, " << static_cast<long long>(total) << " found)";
    throw std::runtime_error(what.str());
  }
}

// The "Key = Value" lines of a MetaImage header, up to ElementDataFile (its
// last field), and where the inline data start.
struct MetaImageHeader
{
  std::vector<std::pair<std::string, std::string>> Fields;
  std::streamoff DataStart = -1;
};

MetaImageHeader ReadMetaImageHeader(const std::string& path)
{
  MetaImageHeader header;
  std::string ext = vtkMRMLStorageNode::GetLowercaseExtension(path);
  if (ext != ".mha" && ext != ".mhd")
  {
    return header;
  }
  std::ifstream in(path, std::ios::binary);
  std::string line;
  auto trim = [](std::string& t) {
    t.erase(0, t.find_first_not_of(" \t\r"));
    t.erase(t.find_last_not_of(" \t\r") + 1);
  };
  for (int n = 0; n < 1000 && std::getline(in, line); ++n)
  {
    size_t eq = line.find('=');
    if (eq == std::string::npos)
    {
      continue;
    }
    std::string key = line.substr(0, eq);
    std::string value = line.substr(eq + 1);
    trim(key);
    trim(value);
    header.Fields.emplace_back(key, value);
    if (key == "ElementDataFile")
    {
      header.DataStart = in.tellg();
      break;
    }
  }
  return header;
}

// MetaIO reads NDims * NDims numbers for some fields and loops for ever on an
// absurd NDims: check the counts before ITK sees the header.
void CheckMetaImageHeader(const std::string& path)
{
  for (const auto& kv : ReadMetaImageHeader(path).Fields)
  {
    const std::string& key = kv.first;
    // MetaIO copies keys and values into fixed buffers (255 characters for a
    // key): a long one overruns its stack (found by the loader fuzz test).
    if (key.size() > 64 || kv.second.size() > 4000)
    {
      throw std::runtime_error("not an image file ITK can read: MetaImage header line too long (key '" +
        key.substr(0, 40) + "')");
    }
    if (key == "ElementSpacing" || key == "ElementSize")
    {
      CheckGeometryNumbers(GeometryNumber::Spacing, kv.second);
    }
    else if (key == "Offset" || key == "Origin" || key == "Position" || key == "CenterOfRotation")
    {
      CheckGeometryNumbers(GeometryNumber::Origin, kv.second);
    }
    else if (key == "TransformMatrix" || key == "Rotation" || key == "Orientation")
    {
      CheckGeometryNumbers(GeometryNumber::Direction, kv.second);
    }
    if (key != "NDims" && key != "ElementNumberOfChannels")
    {
      continue;
    }
    char* end = nullptr;
    long v = std::strtol(kv.second.c_str(), &end, 10);
    long limit = kv.first == "NDims" ? 8 : 1024;
    if (end == kv.second.c_str() || *end != '\0' || v < 1 || v > limit)
    {
      throw std::runtime_error("not an image file ITK can read: MetaImage " + kv.first + " = " + kv.second +
        " is not a count between 1 and " + std::to_string(limit));
    }
  }
}

// MetaIO reports a short read on stderr but ITK returns the image anyway:
// compare the data's size with what the header promises.
void CheckMetaImageFile(const std::string& path, double expectedBytes)
{
  MetaImageHeader header = ReadMetaImageHeader(path);
  std::string dataFile;
  bool compressed = false;
  double compressedSize = -1;
  for (const auto& kv : header.Fields)
  {
    if (kv.first == "HeaderSize")
    {
      return; // raw data behind a foreign header: ITK finds it, we do not guess
    }
    if (kv.first == "CompressedData")
    {
      compressed = kv.second == "True" || kv.second == "true" || kv.second == "1";
    }
    else if (kv.first == "CompressedDataSize")
    {
      compressedSize = std::atof(kv.second.c_str());
    }
    else if (kv.first == "ElementDataFile")
    {
      dataFile = kv.second;
    }
  }
  if (dataFile.empty() || dataFile.find_first_of(" %") != std::string::npos || dataFile == "LIST")
  {
    return; // lists and patterns of slice files are ITK's business
  }
  std::error_code ec;
  double available = 0;
  if (dataFile == "LOCAL")
  {
    available = static_cast<double>(fs::file_size(path, ec)) - static_cast<double>(header.DataStart);
  }
  else
  {
    fs::path data = fs::path(path).parent_path() / dataFile;
    available = static_cast<double>(fs::file_size(data, ec));
  }
  if (ec)
  {
    return;
  }
  double needed = compressed ? compressedSize : expectedBytes;
  if (needed > 0 && available < needed)
  {
    std::ostringstream what;
    what << "cannot read the voxel data: the file is truncated (" << static_cast<long long>(needed) << " bytes expected, "
         << static_cast<long long>(available) << " found)";
    throw std::runtime_error(what.str());
  }
}

itk::ImageIOBase::Pointer OpenHeader(const std::string& path)
{
  mrmlimageio::RegisterImageIOFactories();
  std::error_code ec;
  if (!fs::is_regular_file(path, ec))
  {
    throw std::runtime_error("not a regular file");
  }
  CheckNRRDHeaderNumbers(path);
  CheckMetaImageHeader(path);
  CheckNIfTIFile(path, false);
  itk::ImageIOBase::Pointer io;
  try
  {
    io = itk::ImageIOFactory::CreateImageIO(path.c_str(), itk::IOFileModeEnum::ReadMode);
  }
  catch (const itk::ExceptionObject& e)
  {
    throw std::runtime_error("not an image file ITK can read: " + ITKMessage(e));
  }
  if (!io)
  {
    throw std::runtime_error("not an image file ITK can read");
  }
  io->SetFileName(path);
  try
  {
    io->ReadImageInformation();
  }
  catch (const itk::ExceptionObject& e)
  {
    throw std::runtime_error("not an image file ITK can read: " + ITKMessage(e));
  }
  return io;
}

// The checks every file and series goes through before a voxel is allocated.
mrmlimageio::ImageInformation CheckedInformation(itk::ImageIOBase* io, const std::string& path, size_t slices)
{
  mrmlimageio::ImageInformation info;
  unsigned int nd = io->GetNumberOfDimensions();
  // A DICOM series stacks 2D slices; every other source must be 3D itself.
  unsigned int needed = slices > 0 ? 2 : 3;
  bool trailingOnes = true;
  for (unsigned int i = 3; i < nd; ++i)
  {
    trailingOnes = trailingOnes && io->GetDimensions(i) == 1;
  }
  if (nd < needed || (nd > 3 && !trailingOnes) || (slices > 1 && nd == 3 && io->GetDimensions(2) > 1))
  {
    throw std::runtime_error("expected a 3D image, found " + Plural(nd, "dimension"));
  }
  double values = std::max(1u, io->GetNumberOfComponents());
  for (unsigned int i = 0; i < 3; ++i)
  {
    double n = i < nd ? static_cast<double>(io->GetDimensions(i)) : 1.0;
    if (i == 2 && slices > 0)
    {
      n = static_cast<double>(slices);
    }
    if (n < 1)
    {
      throw std::runtime_error("the image has an empty axis");
    }
    values *= n;
    info.Dimensions[i] = n > INT_MAX ? INT_MAX : static_cast<int>(n);
  }
  if (values > static_cast<double>(mrmlimageio::MaximumNumberOfValues))
  {
    std::ostringstream what;
    what << "image too large: " << (nd > 0 ? io->GetDimensions(0) : 0) << " x " << (nd > 1 ? io->GetDimensions(1) : 1)
         << " x " << (slices > 0 ? slices : (nd > 2 ? io->GetDimensions(2) : 1)) << " voxels (more than 2^31 values)";
    throw std::runtime_error(what.str());
  }
  info.NumberOfComponents = static_cast<int>(io->GetNumberOfComponents());
  info.ScalarType = ToVTKScalarType(io->GetComponentType());
  if (!info.ScalarType)
  {
    throw std::runtime_error("voxel type '" + itk::ImageIOBase::GetComponentTypeAsString(io->GetComponentType()) +
      "' is not supported");
  }
  if (slices == 0 && !IsDetachedHeader(path))
  {
    std::error_code ec;
    double fileSize = static_cast<double>(fs::file_size(path, ec));
    double bytes = values * static_cast<double>(io->GetComponentSize());
    if (!ec && bytes > fileSize * MaximumCompressionRatio + 65536.0)
    {
      std::ostringstream what;
      what << "the header declares " << static_cast<long long>(values) << " voxel values, more than a file of "
           << static_cast<long long>(fileSize) << " bytes can hold";
      throw std::runtime_error(what.str());
    }
  }
  double origin[3] = { 0, 0, 0 };
  double spacing[3] = { 1, 1, 1 };
  double dirs[3][3] = { { 1, 0, 0 }, { 0, 1, 0 }, { 0, 0, 1 } };
  for (unsigned int c = 0; c < std::min(nd, 3u); ++c)
  {
    origin[c] = io->GetOrigin(c);
    spacing[c] = io->GetSpacing(c);
    std::vector<double> axis = io->GetDirection(c);
    for (unsigned int r = 0; r < std::min<size_t>(3, axis.size()); ++r)
    {
      dirs[r][c] = axis[r];
    }
  }
  // ITK's reader inverts the direction matrix by SVD, which never returns on
  // overflowing numbers (netlib drotg): axis vectors must be of sane length.
  for (int c = 0; c < 3; ++c)
  {
    if (!std::isfinite(spacing[c]) || !(spacing[c] > 0))
    {
      throw std::runtime_error("invalid image geometry: spacing must be positive and finite");
    }
  }
  for (int c = 0; c < 3; ++c)
  {
    double norm = std::sqrt(dirs[0][c] * dirs[0][c] + dirs[1][c] * dirs[1][c] + dirs[2][c] * dirs[2][c]);
    if (!std::isfinite(norm) || norm > 1e6)
    {
      throw std::runtime_error("invalid image geometry: axis directions are not finite");
    }
    if (!(norm > 1e-6))
    {
      throw std::runtime_error("invalid image geometry: axis directions are singular");
    }
  }
  info.Geometry = GeometryFromLPS(origin, spacing, dirs);
  CheckGeometry(info.Geometry);
  if (slices == 0)
  {
    CheckNIfTIFile(path, true);
    CheckMetaImageFile(path, values * static_cast<double>(io->GetComponentSize()));
  }
  info.MetaData = StringMetaData(io->GetMetaDataDictionary());
  return info;
}

template <typename ImageType>
vtkMRMLImageGeometry GeometryOfITKImage(ImageType* image)
{
  double origin[3];
  double spacing[3];
  double dirs[3][3];
  for (unsigned int r = 0; r < 3; ++r)
  {
    origin[r] = image->GetOrigin()[r];
    spacing[r] = image->GetSpacing()[r];
    for (unsigned int c = 0; c < 3; ++c)
    {
      dirs[r][c] = image->GetDirection()[r][c];
    }
  }
  return GeometryFromLPS(origin, spacing, dirs);
}

template <typename T>
vtkSmartPointer<vtkImageData> ToVTK(itk::Image<T, 3>* image, int vtkType)
{
  auto size = image->GetLargestPossibleRegion().GetSize();
  vtkSmartPointer<vtkImageData> out = vtkSmartPointer<vtkImageData>::New();
  out->SetDimensions(static_cast<int>(size[0]), static_cast<int>(size[1]), static_cast<int>(size[2]));
  out->AllocateScalars(vtkType, 1);
  size_t n = static_cast<size_t>(size[0]) * size[1] * size[2];
  std::memcpy(out->GetScalarPointer(), image->GetBufferPointer(), n * sizeof(T));
  return out;
}

template <typename T>
vtkSmartPointer<vtkImageData> ReadVoxels(itk::ImageIOBase* io, const std::string& path, int vtkType, const int dims[3])
{
  using ImageType = itk::Image<T, 3>;
  auto reader = itk::ImageFileReader<ImageType>::New();
  reader->SetImageIO(io);
  reader->SetFileName(path);
  try
  {
    reader->Update();
  }
  catch (const itk::ExceptionObject& e)
  {
    throw std::runtime_error("cannot read the voxel data: " + ITKMessage(e));
  }
  ImageType* image = reader->GetOutput();
  auto size = image->GetLargestPossibleRegion().GetSize();
  for (int i = 0; i < 3; ++i)
  {
    if (static_cast<int>(size[static_cast<unsigned>(i)]) != dims[i])
    {
      throw std::runtime_error("the voxel data do not match the header's size");
    }
  }
  return ToVTK<T>(image, vtkType);
}

template <typename T>
mrmlimageio::Image ReadSeriesVoxels(itk::ImageIOBase* io, const std::vector<std::string>& files, int vtkType)
{
  using ImageType = itk::Image<T, 3>;
  auto reader = itk::ImageSeriesReader<ImageType>::New();
  reader->SetImageIO(io);
  reader->SetFileNames(files);
  try
  {
    reader->Update();
  }
  catch (const itk::ExceptionObject& e)
  {
    throw std::runtime_error("cannot read the DICOM series: " + ITKMessage(e));
  }
  mrmlimageio::Image out;
  out.Geometry = GeometryOfITKImage(reader->GetOutput());
  CheckGeometry(out.Geometry);
  out.Data = ToVTK<T>(reader->GetOutput(), vtkType);
  return out;
}

template <typename T>
void WriteVoxels(vtkImageData* image, const vtkMRMLImageGeometry& geometry, const std::map<std::string, std::string>& metaData,
  const std::string& path, bool useCompression)
{
  using ImageType = itk::Image<T, 3>;
  int dims[3];
  image->GetDimensions(dims);
  int extent[6];
  image->GetExtent(extent);
  auto out = ImageType::New();
  typename ImageType::RegionType region;
  typename ImageType::SizeType size;
  for (unsigned int i = 0; i < 3; ++i)
  {
    size[i] = static_cast<itk::SizeValueType>(dims[i]);
  }
  region.SetSize(size);
  out->SetRegions(region);
  out->Allocate();
  std::memcpy(out->GetBufferPointer(), image->GetScalarPointer(), static_cast<size_t>(dims[0]) * dims[1] * dims[2] * sizeof(T));

  // A VTK extent may start anywhere; ITK's index starts at 0, so the origin
  // moves to the first voxel.
  vtkNew<vtkMatrix4x4> ijkToRAS;
  geometry.GetIJKToRASMatrix(ijkToRAS);
  double first[4] = { static_cast<double>(extent[0]), static_cast<double>(extent[2]), static_cast<double>(extent[4]), 1.0 };
  double firstRAS[4];
  ijkToRAS->MultiplyPoint(first, firstRAS);
  typename ImageType::PointType origin;
  typename ImageType::SpacingType spacing;
  typename ImageType::DirectionType direction;
  double dirs[3][3];
  geometry.GetIJKToRASDirections(dirs);
  for (unsigned int r = 0; r < 3; ++r)
  {
    origin[r] = LPSSign[r] * firstRAS[r];
    spacing[r] = geometry.GetSpacing()[r];
    for (unsigned int c = 0; c < 3; ++c)
    {
      direction[r][c] = LPSSign[r] * dirs[r][c];
    }
  }
  out->SetOrigin(origin);
  out->SetSpacing(spacing);
  out->SetDirection(direction);
  itk::MetaDataDictionary& dictionary = out->GetMetaDataDictionary();
  for (const auto& kv : metaData)
  {
    itk::EncapsulateMetaData<std::string>(dictionary, kv.first, kv.second);
  }

  auto writer = itk::ImageFileWriter<ImageType>::New();
  writer->SetInput(out);
  writer->SetFileName(path);
  writer->SetUseCompression(useCompression);
  try
  {
    writer->Update();
  }
  catch (const itk::ExceptionObject& e)
  {
    throw std::runtime_error("ITK could not write the image: " + ITKMessage(e));
  }
}

// Calls `f.template operator()<T>()` with the C++ type of a VTK scalar type.
template <typename F>
auto DispatchScalarType(int vtkType, F&& f)
{
  switch (vtkType)
  {
    case VTK_UNSIGNED_CHAR:
      return f(static_cast<unsigned char*>(nullptr));
    case VTK_CHAR:
    case VTK_SIGNED_CHAR:
      return f(static_cast<signed char*>(nullptr));
    case VTK_UNSIGNED_SHORT:
      return f(static_cast<unsigned short*>(nullptr));
    case VTK_SHORT:
      return f(static_cast<short*>(nullptr));
    case VTK_UNSIGNED_INT:
      return f(static_cast<unsigned int*>(nullptr));
    case VTK_INT:
      return f(static_cast<int*>(nullptr));
    case VTK_FLOAT:
      return f(static_cast<float*>(nullptr));
    case VTK_DOUBLE:
      return f(static_cast<double*>(nullptr));
    default:
      throw std::runtime_error(std::string("voxel type '") + vtkImageScalarTypeNameMacro(vtkType) + "' is not supported");
  }
}
} // namespace

namespace mrmlimageio
{
void RegisterImageIOFactories()
{
  static std::once_flag once;
  std::call_once(once, [] {
    itk::NrrdImageIOFactory::RegisterOneFactory();
    itk::NiftiImageIOFactory::RegisterOneFactory();
    itk::MetaImageIOFactory::RegisterOneFactory();
    // Last: DICOM probing of a file is the most permissive.
    itk::GDCMImageIOFactory::RegisterOneFactory();
  });
}

ImageInformation ReadImageInformation(const std::string& path)
{
  itk::ImageIOBase::Pointer io = OpenHeader(path);
  return CheckedInformation(io, path, 0);
}

Image ReadImageFile(const std::string& path)
{
  itk::ImageIOBase::Pointer io = OpenHeader(path);
  ImageInformation info = CheckedInformation(io, path, 0);
  if (info.NumberOfComponents != 1)
  {
    throw std::runtime_error("expected a single-component (scalar) image, found " +
      Plural(static_cast<size_t>(info.NumberOfComponents), "component"));
  }
  Image out;
  out.Geometry = info.Geometry;
  out.MetaData = info.MetaData;
  out.Data = DispatchScalarType(info.ScalarType, [&](auto* tag) {
    using T = std::remove_pointer_t<decltype(tag)>;
    return ReadVoxels<T>(io, path, info.ScalarType, info.Dimensions);
  });
  return out;
}

bool IsDICOMPath(const std::string& path)
{
  std::error_code ec;
  if (fs::is_directory(path, ec))
  {
    return true;
  }
  std::string ext = vtkMRMLStorageNode::GetLowercaseExtension(path);
  return ext == ".dcm" || ext == ".ima";
}

Image ReadDICOMSeries(const std::string& path)
{
  RegisterImageIOFactories();
  std::error_code ec;
  bool isFolder = fs::is_directory(path, ec);
  fs::path folder = isFolder ? fs::path(path) : fs::path(path).parent_path();
  if (folder.empty())
  {
    folder = ".";
  }
  if (isFolder)
  {
    // GDCMSeriesFileNames warns on stderr about a folder without DICOM: look first.
    bool found = false;
    auto probe = itk::GDCMImageIO::New();
    for (const auto& entry : fs::directory_iterator(folder, ec))
    {
      if (entry.is_regular_file(ec) && probe->CanReadFile(entry.path().string().c_str()))
      {
        found = true;
        break;
      }
    }
    if (!found)
    {
      throw std::runtime_error("no DICOM series found in the folder");
    }
  }
  auto names = itk::GDCMSeriesFileNames::New();
  names->SetUseSeriesDetails(true);
  std::vector<std::string> files;
  try
  {
    names->SetDirectory(folder.string());
    const std::vector<std::string>& uids = names->GetSeriesUIDs();
    std::string wanted = isFolder ? std::string() : fs::weakly_canonical(path, ec).string();
    for (const std::string& uid : uids)
    {
      std::vector<std::string> candidate = names->GetFileNames(uid);
      if (isFolder)
      {
        if (candidate.size() > files.size())
        {
          files = candidate;
        }
        continue;
      }
      for (const std::string& f : candidate)
      {
        if (fs::weakly_canonical(f, ec).string() == wanted)
        {
          files = candidate;
          break;
        }
      }
    }
  }
  catch (const itk::ExceptionObject& e)
  {
    throw std::runtime_error("cannot scan the DICOM folder: " + ITKMessage(e));
  }
  if (files.empty())
  {
    throw std::runtime_error(isFolder ? "no DICOM series found in the folder" : "not part of a DICOM series ITK can read");
  }
  auto io = itk::GDCMImageIO::New();
  io->SetFileName(files.front());
  try
  {
    io->ReadImageInformation();
  }
  catch (const itk::ExceptionObject& e)
  {
    throw std::runtime_error("not a DICOM file ITK can read: " + ITKMessage(e));
  }
  ImageInformation info = CheckedInformation(io, files.front(), files.size());
  if (info.NumberOfComponents != 1)
  {
    throw std::runtime_error("expected a single-component (scalar) image, found " +
      Plural(static_cast<size_t>(info.NumberOfComponents), "component"));
  }
  Image out = DispatchScalarType(info.ScalarType, [&](auto* tag) {
    using T = std::remove_pointer_t<decltype(tag)>;
    return ReadSeriesVoxels<T>(io, files, info.ScalarType);
  });
  out.MetaData = info.MetaData;
  return out;
}

void WriteImageFile(vtkImageData* image, const vtkMRMLImageGeometry& geometry,
  const std::map<std::string, std::string>& metaData, const std::string& path, bool useCompression)
{
  RegisterImageIOFactories();
  if (!image || !image->GetPointData()->GetScalars())
  {
    throw std::runtime_error("there is no image to write");
  }
  if (image->GetNumberOfScalarComponents() != 1)
  {
    throw std::runtime_error("only single-component images can be written");
  }
  CheckGeometry(geometry);
  DispatchScalarType(image->GetScalarType(), [&](auto* tag) {
    using T = std::remove_pointer_t<decltype(tag)>;
    WriteVoxels<T>(image, geometry, metaData, path, useCompression);
    return 0;
  });
}

bool IsIntegerScalarType(int t)
{
  return t == VTK_UNSIGNED_CHAR || t == VTK_CHAR || t == VTK_SIGNED_CHAR || t == VTK_UNSIGNED_SHORT || t == VTK_SHORT ||
    t == VTK_UNSIGNED_INT || t == VTK_INT || t == VTK_LONG || t == VTK_UNSIGNED_LONG || t == VTK_LONG_LONG ||
    t == VTK_UNSIGNED_LONG_LONG;
}

vtkSmartPointer<vtkImageData> ToIntegerLabels(vtkImageData* image)
{
  if (!image || IsIntegerScalarType(image->GetScalarType()))
  {
    return image;
  }
  vtkDataArray* scalars = image->GetPointData()->GetScalars();
  if (!scalars || scalars->GetNumberOfComponents() != 1)
  {
    throw std::runtime_error("label map voxels must be single integers");
  }
  vtkIdType n = scalars->GetNumberOfTuples();
  for (vtkIdType i = 0; i < n; ++i)
  {
    double v = scalars->GetTuple1(i);
    if (!std::isfinite(v) || v != std::floor(v) || v < INT_MIN || v > INT_MAX)
    {
      throw std::runtime_error("label map voxels must be integers, found " + std::to_string(v));
    }
  }
  vtkSmartPointer<vtkImageData> out = vtkSmartPointer<vtkImageData>::New();
  out->SetExtent(image->GetExtent());
  out->AllocateScalars(VTK_INT, 1);
  int* dst = static_cast<int*>(out->GetScalarPointer());
  for (vtkIdType i = 0; i < n; ++i)
  {
    dst[i] = static_cast<int>(scalars->GetTuple1(i));
  }
  return out;
}
} // namespace mrmlimageio
