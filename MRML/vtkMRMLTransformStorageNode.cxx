#include "vtkMRMLTransformStorageNode.h"

#include "vtkLapNavBSplineTransform.h"
#include "vtkMRMLBSplineTransformNode.h"
#include "vtkMRMLLinearTransformNode.h"
#include "vtkMRMLXMLHelpers.h"

#include <vtkMatrix4x4.h>
#include <vtkNew.h>
#include <vtkObjectFactory.h>

#include <itkAffineTransform.h>
#include <itkBSplineTransform.h>
#include <itkCompositeTransformIOHelper.h>
#include <itkHDF5TransformIOFactory.h>
#include <itkMatrixOffsetTransformBase.h>
#include <itkTransformFactory.h>
#include <itkTransformFactoryBase.h>
#include <itkTransformFileReader.h>
#include <itkTransformFileWriter.h>
#include <itkTranslationTransform.h>
#include <itkTxtTransformIOFactory.h>

#include <hdf5.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <mutex>
#include <set>
#include <sstream>
#include <stdexcept>
#include <system_error>

vtkStandardNewMacro(vtkMRMLTransformStorageNode);

namespace
{
using ITKTransformType = itk::TransformBaseTemplate<double>;
using BSplineType = itk::BSplineTransform<double, 3, 3>;
using LinearBaseType = itk::MatrixOffsetTransformBase<double, 3, 3>;

// Slicer's storage-only class (vtkITKTransformInverse.h): the parameters of a
// grid whose inverse is the transform in the file. It cannot evaluate.
class InverseBSplineTransform : public BSplineType
{
public:
  using Self = InverseBSplineTransform;
  using Superclass = BSplineType;
  using Pointer = itk::SmartPointer<Self>;
  using ConstPointer = itk::SmartPointer<const Self>;
  itkNewMacro(Self);
  const char* GetNameOfClass() const override { return "InverseBSplineTransform"; }

  using Superclass::TransformPoint;
  OutputPointType TransformPoint(const InputPointType&) const override
  {
    itkExceptionMacro("InverseBSplineTransform only stores parameters");
  }

protected:
  InverseBSplineTransform() = default;
  ~InverseBSplineTransform() override = default;
};

constexpr size_t MaximumFixedParameters = 1000;
constexpr double MaximumParameters = 3 * vtkLapNavBSplineTransform::MaximumNumberOfControlPoints;
constexpr size_t MaximumPlainMatrixFileSize = 64 * 1024;

void RegisterITKTransformIO()
{
  static std::once_flag once;
  std::call_once(once, [] {
    itk::TransformFactoryBase::RegisterDefaultTransforms();
    itk::TransformFactory<InverseBSplineTransform>::RegisterTransform();
    // Slicer reads it; ITK's defaults do not include it.
    itk::TransformFactory<LinearBaseType>::RegisterTransform();
    itk::HDF5TransformIOFactory::RegisterOneFactory();
    itk::TxtTransformIOFactory::RegisterOneFactory();
  });
}

// F = diag(-1, -1, 1): m -> F m F flips the signs of the x/y rows and columns.
void ConjugateLPSRAS(vtkMatrix4x4* m)
{
  const double f[4] = { -1, -1, 1, 1 };
  for (int r = 0; r < 4; ++r)
  {
    for (int c = 0; c < 4; ++c)
    {
      m->SetElement(r, c, f[r] * f[c] * m->GetElement(r, c));
    }
  }
}

void LPSRASMatrix(vtkMatrix4x4* f)
{
  f->Identity();
  f->SetElement(0, 0, -1);
  f->SetElement(1, 1, -1);
}

// Linear maps as compact as these are refused as singular.
bool IsSingular3x3(vtkMatrix4x4* m)
{
  double scale = 0;
  double a[3][3];
  for (int r = 0; r < 3; ++r)
  {
    for (int c = 0; c < 3; ++c)
    {
      a[r][c] = m->GetElement(r, c);
      scale = std::max(scale, std::fabs(a[r][c]));
    }
  }
  const double det = a[0][0] * (a[1][1] * a[2][2] - a[1][2] * a[2][1]) - a[0][1] * (a[1][0] * a[2][2] - a[1][2] * a[2][0]) +
    a[0][2] * (a[1][0] * a[2][1] - a[1][1] * a[2][0]);
  return scale == 0 || !std::isfinite(det) || std::fabs(det) <= 1e-12 * scale * scale * scale;
}

bool IsFiniteMatrix(vtkMatrix4x4* m)
{
  for (int r = 0; r < 4; ++r)
  {
    for (int c = 0; c < 4; ++c)
    {
      if (!std::isfinite(m->GetElement(r, c)))
      {
        return false;
      }
    }
  }
  return true;
}

bool IsAffine(vtkMatrix4x4* m)
{
  return m->GetElement(3, 0) == 0 && m->GetElement(3, 1) == 0 && m->GetElement(3, 2) == 0 && m->GetElement(3, 3) == 1;
}

// Locale-independent number parsing (a GUI may set a decimal comma). False for
// text that is no number; overflow reads as infinity, underflow as zero.
bool ParseNumber(const std::string& token, double& value)
{
  const char* begin = token.data();
  const char* end = begin + token.size();
  if (begin < end && *begin == '+')
  {
    ++begin;
  }
  auto result = std::from_chars(begin, end, value);
  if (result.ec == std::errc::invalid_argument || result.ptr != end)
  {
    return false;
  }
  if (result.ec == std::errc::result_out_of_range)
  {
    const bool underflow = token.find("e-") != std::string::npos || token.find("E-") != std::string::npos;
    value = underflow ? 0.0 : HUGE_VAL;
  }
  return true;
}

std::string Trim(const std::string& s)
{
  const char* space = " \t\r\n\f\v";
  size_t first = s.find_first_not_of(space);
  if (first == std::string::npos)
  {
    return std::string();
  }
  size_t last = s.find_last_not_of(space);
  return s.substr(first, last - first + 1);
}

// --- the file's transforms as declared, checked before ITK reads them ---

struct DeclaredTransform
{
  std::string Where; // "line 3", "/TransformGroup/0"
  std::string Type;  // as written
  bool HasFixed = false;
  bool HasParameters = false;
  double FixedCount = 0;
  double ParameterCount = 0;
  std::vector<double> Fixed; // kept when there are few
};

enum class TransformKind
{
  Linear,
  BSpline,
  InverseBSpline,
  Composite,
  Unsupported
};

const std::set<std::string>& LinearClassNames()
{
  // Slicer's vtkITKTransformConverter reads these through their matrix and offset.
  static const std::set<std::string> names = { "AffineTransform", "MatrixOffsetTransformBase", "Euler3DTransform",
    "CenteredEuler3DTransform", "Rigid3DTransform", "VersorTransform", "VersorRigid3DTransform",
    "QuaternionRigidTransform", "Similarity3DTransform", "ScaleVersor3DTransform", "ScaleSkewVersor3DTransform",
    "ScaleTransform", "ScaleLogarithmicTransform", "CenteredAffineTransform", "TranslationTransform",
    "IdentityTransform" };
  return names;
}

// ITK reads a float file as double (TransformIOBase::CorrectTransformPrecisionType).
std::string AsDoubleTypeName(const std::string& type)
{
  std::string out = type;
  size_t pos = out.find("_float_");
  if (pos != std::string::npos)
  {
    out.replace(pos, 7, "_double_");
  }
  return out;
}

// Splits "Class_double_3_3"; empty reason when it is a supported 3-D type.
TransformKind ClassifyType(const std::string& type, std::string& reason)
{
  const std::string name = AsDoubleTypeName(type);
  const std::string suffix = "_double_3_3";
  if (name.size() <= suffix.size() || name.compare(name.size() - suffix.size(), suffix.size(), suffix) != 0)
  {
    size_t d = name.find("_double_");
    if (d != std::string::npos && name.compare(d, std::string::npos, suffix) != 0 &&
      name.find_first_not_of("0123456789_", d + 8) == std::string::npos)
    {
      reason = "only 3-D transforms are supported ('" + type + "')";
    }
    else
    {
      reason = "unsupported transform type '" + type + "'";
    }
    return TransformKind::Unsupported;
  }
  const std::string className = name.substr(0, name.size() - suffix.size());
  if (className == "BSplineTransform")
  {
    return TransformKind::BSpline;
  }
  if (className == "InverseBSplineTransform")
  {
    return TransformKind::InverseBSpline;
  }
  if (className == "CompositeTransform")
  {
    return TransformKind::Composite;
  }
  if (LinearClassNames().count(className))
  {
    return TransformKind::Linear;
  }
  reason = "unsupported transform type '" + type + "'";
  return TransformKind::Unsupported;
}

std::string FormatCount(double n)
{
  std::ostringstream s;
  s.precision(15);
  s << n;
  return s.str();
}

// The one transform of the file, checked against what the node can hold.
// Throws std::runtime_error naming what is wrong.
const DeclaredTransform& CheckDeclaredTransforms(const std::vector<DeclaredTransform>& declared, bool intoBSplineNode)
{
  if (declared.empty())
  {
    throw std::runtime_error("no transform in the file");
  }
  std::vector<const DeclaredTransform*> actual;
  for (size_t i = 0; i < declared.size(); ++i)
  {
    std::string reason;
    TransformKind kind = ClassifyType(declared[i].Type, reason);
    if (kind == TransformKind::Composite)
    {
      if (i != 0)
      {
        throw std::runtime_error(declared[i].Where + ": a CompositeTransform must be the first transform of the file");
      }
      continue;
    }
    if (kind == TransformKind::Unsupported)
    {
      throw std::runtime_error(declared[i].Where + ": " + reason);
    }
    actual.push_back(&declared[i]);
  }
  if (actual.size() != 1)
  {
    std::string types;
    for (const DeclaredTransform* t : actual)
    {
      types += (types.empty() ? "" : ", ") + t->Type;
    }
    throw std::runtime_error("the file holds " + std::to_string(actual.size()) + " transforms (" + types +
      "); only files with a single transform are read (a list is not a composition)");
  }
  const DeclaredTransform& t = *actual.front();
  std::string reason;
  TransformKind kind = ClassifyType(t.Type, reason);
  const bool isBSpline = kind == TransformKind::BSpline || kind == TransformKind::InverseBSpline;
  if (isBSpline && !intoBSplineNode)
  {
    throw std::runtime_error("the file holds a B-spline transform (" + t.Type + "); it cannot be read into a linear transform node");
  }
  if (!isBSpline && intoBSplineNode)
  {
    throw std::runtime_error("the file holds a linear transform (" + t.Type + "); it cannot be read into a B-spline transform node");
  }
  if (!t.HasParameters)
  {
    throw std::runtime_error(t.Where + ": transform " + t.Type + " has no Parameters");
  }
  if (!t.HasFixed)
  {
    throw std::runtime_error(t.Where + ": transform " + t.Type + " has no FixedParameters");
  }
  if (!isBSpline)
  {
    // A linear type has a fixed number of parameters; ITK does not check all of them.
    itk::LightObject::Pointer object = itk::ObjectFactoryBase::CreateInstance(AsDoubleTypeName(t.Type).c_str());
    if (object)
    {
      object->UnRegister(); // the factory hands out one reference more than the smart pointer holds
    }
    auto* prototype = dynamic_cast<ITKTransformType*>(object.GetPointer());
    if (!prototype)
    {
      throw std::runtime_error(t.Where + ": ITK cannot create a transform of type '" + t.Type + "'");
    }
    const double expected = static_cast<double>(prototype->GetNumberOfParameters());
    const double expectedFixed = static_cast<double>(prototype->GetFixedParameters().Size());
    if (t.ParameterCount != expected || t.FixedCount != expectedFixed)
    {
      throw std::runtime_error(t.Where + ": " + t.Type + " has " + FormatCount(expected) + " parameters and " +
        FormatCount(expectedFixed) + " fixed parameters; the file gives " + FormatCount(t.ParameterCount) + " and " +
        FormatCount(t.FixedCount));
    }
    return t;
  }
  if (t.FixedCount != 18 || t.Fixed.size() != 18)
  {
    throw std::runtime_error(t.Where + ": a B-spline transform has 18 fixed parameters (grid size, origin, spacing, "
                                       "direction); the file gives " +
      FormatCount(t.FixedCount));
  }
  for (size_t i = 0; i < t.Fixed.size(); ++i)
  {
    if (!std::isfinite(t.Fixed[i]))
    {
      throw std::runtime_error(t.Where + ": fixed parameter " + std::to_string(i + 1) + " is not a finite number");
    }
  }
  const double* f = t.Fixed.data();
  const double direction[3][3] = { { f[9], f[10], f[11] }, { f[12], f[13], f[14] }, { f[15], f[16], f[17] } };
  std::string why = vtkLapNavBSplineTransform::CheckGrid(f + 3, f + 6, direction, f);
  if (!why.empty())
  {
    throw std::runtime_error(t.Where + ": B-spline " + why);
  }
  const double needed = 3 * f[0] * f[1] * f[2];
  if (t.ParameterCount != needed)
  {
    throw std::runtime_error(t.Where + ": the B-spline grid of " + FormatCount(f[0]) + " x " + FormatCount(f[1]) + " x " +
      FormatCount(f[2]) + " control points needs " + FormatCount(needed) + " parameters; the file gives " +
      FormatCount(t.ParameterCount));
  }
  return t;
}

// --- ITK text files (itkTxtTransformIO.cxx layout), scanned without holding
// whole lines: a B-spline Parameters line can be gigabytes long. ---

class TextScanner
{
public:
  explicit TextScanner(const std::string& path)
    : In(path, std::ios::binary)
  {
    if (!this->In)
    {
      throw std::runtime_error("cannot open the file");
    }
  }

  std::vector<DeclaredTransform> Scan()
  {
    std::vector<DeclaredTransform> out;
    int c;
    while ((c = this->Next()) != EOF)
    {
      if (c == '\n' || c == ' ' || c == '\t' || c == '\r' || c == '\f' || c == '\v')
      {
        continue;
      }
      if (c == '#')
      {
        this->SkipLine();
        continue;
      }
      // "Name: value"
      this->LineStart = this->Line;
      std::string name(1, static_cast<char>(c));
      while ((c = this->Next()) != EOF && c != ':' && c != '\n')
      {
        name += static_cast<char>(c);
        if (name.size() > 256)
        {
          break;
        }
      }
      if (c != ':')
      {
        throw std::runtime_error(this->Where() + ": expected 'Name: value' (not an ITK transform file?)");
      }
      name = Trim(name);
      if (name == "Transform")
      {
        if (out.size() >= static_cast<size_t>(vtkMRMLTransformStorageNode::MaximumNumberOfTransformsInFile))
        {
          throw std::runtime_error("the file holds more than " +
            std::to_string(vtkMRMLTransformStorageNode::MaximumNumberOfTransformsInFile) + " transforms");
        }
        DeclaredTransform t;
        t.Where = this->Where();
        t.Type = Trim(this->RestOfLine(1024));
        out.push_back(t);
      }
      else if (name == "Parameters" || name == "FixedParameters")
      {
        const bool fixed = name == "FixedParameters";
        if (out.empty())
        {
          throw std::runtime_error(this->Where() + ": " + name + " before any Transform line");
        }
        DeclaredTransform& t = out.back();
        if ((fixed && t.HasFixed) || (!fixed && t.HasParameters))
        {
          throw std::runtime_error(this->Where() + ": a second " + name + " line for transform " + t.Type);
        }
        this->ReadNumbers(name, fixed ? &t.Fixed : nullptr, fixed ? t.FixedCount : t.ParameterCount);
        (fixed ? t.HasFixed : t.HasParameters) = true;
      }
      else if (name == "ComponentTransformFile")
      {
        throw std::runtime_error(this->Where() + ": component transform files (ComponentTransformFile) are not supported");
      }
      else
      {
        this->SkipLine();
      }
    }
    if (this->In.bad())
    {
      throw std::runtime_error("read error");
    }
    return out;
  }

private:
  int Next()
  {
    int c = this->In.get();
    if (c == '\n')
    {
      ++this->Line;
    }
    return c;
  }
  std::string Where() const { return "line " + std::to_string(this->LineStart + 1); }
  void SkipLine()
  {
    int c;
    while ((c = this->Next()) != EOF && c != '\n')
    {
    }
  }
  std::string RestOfLine(size_t limit)
  {
    std::string s;
    int c;
    while ((c = this->Next()) != EOF && c != '\n')
    {
      if (s.size() < limit)
      {
        s += static_cast<char>(c);
      }
    }
    return s;
  }
  void ReadNumbers(const std::string& name, std::vector<double>* keep, double& count)
  {
    const std::string where = this->Where();
    std::string token;
    int c;
    auto flush = [&]() {
      if (token.empty())
      {
        return;
      }
      double v = 0;
      if (!ParseNumber(token, v))
      {
        throw std::runtime_error(where + ": '" + token.substr(0, 40) + "' in " + name + " is not a number");
      }
      if (!std::isfinite(v))
      {
        throw std::runtime_error(where + ": value " + FormatCount(count + 1) + " of " + name + " is not a finite number ('" +
          token.substr(0, 40) + "')");
      }
      // ITK parses with iostreams, which stop at numbers below the normal
      // range; it would then see fewer values than counted here.
      const std::string mantissa = token.substr(0, token.find_first_of("eE"));
      const bool underflow = v == 0 && mantissa.find_first_of("123456789") != std::string::npos;
      if (underflow || (v != 0 && std::fabs(v) < std::numeric_limits<double>::min()))
      {
        throw std::runtime_error(where + ": value " + FormatCount(count + 1) + " of " + name +
          " is too small for ITK's text reader ('" + token.substr(0, 40) + "')");
      }
      if (keep && keep->size() < MaximumFixedParameters)
      {
        keep->push_back(v);
      }
      count += 1;
      if (count > MaximumParameters)
      {
        throw std::runtime_error(where + ": more than " + FormatCount(MaximumParameters) + " values in " + name);
      }
      token.clear();
    };
    while ((c = this->Next()) != EOF && c != '\n')
    {
      if (c == ' ' || c == '\t' || c == '\r' || c == '\f' || c == '\v')
      {
        flush();
        continue;
      }
      token += static_cast<char>(c);
      if (token.size() > 64)
      {
        throw std::runtime_error(where + ": '" + token.substr(0, 40) + "...' in " + name + " is not a number");
      }
    }
    flush();
  }

  std::ifstream In;
  long Line = 0;      // newlines read so far
  long LineStart = 0; // the line the current entry began on
};

// --- ITK HDF5 files (itkHDF5TransformIO.cxx layout) ---

class HDF5Id
{
public:
  HDF5Id(hid_t id, herr_t (*close)(hid_t))
    : Id(id)
    , Close(close)
  {
  }
  ~HDF5Id()
  {
    if (this->Id >= 0)
    {
      this->Close(this->Id);
    }
  }
  HDF5Id(const HDF5Id&) = delete;
  HDF5Id& operator=(const HDF5Id&) = delete;
  hid_t Id;

private:
  herr_t (*Close)(hid_t);
};

// HDF5 prints its error stack to stderr by default; readers here must not.
class HDF5Quiet
{
public:
  HDF5Quiet()
  {
    H5Eget_auto2(H5E_DEFAULT, &this->Function, &this->Data);
    H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  }
  ~HDF5Quiet() { H5Eset_auto2(H5E_DEFAULT, this->Function, this->Data); }
  HDF5Quiet(const HDF5Quiet&) = delete;
  HDF5Quiet& operator=(const HDF5Quiet&) = delete;

private:
  H5E_auto2_t Function = nullptr;
  void* Data = nullptr;
};

bool HDF5LinkExists(hid_t file, const std::string& path)
{
  return H5Lexists(file, path.c_str(), H5P_DEFAULT) > 0;
}

std::string ReadHDF5TypeString(hid_t file, const std::string& path)
{
  HDF5Id dataset(H5Dopen2(file, path.c_str(), H5P_DEFAULT), H5Dclose);
  if (dataset.Id < 0)
  {
    throw std::runtime_error(path + ": missing");
  }
  HDF5Id type(H5Dget_type(dataset.Id), H5Tclose);
  HDF5Id space(H5Dget_space(dataset.Id), H5Sclose);
  if (type.Id < 0 || space.Id < 0 || H5Tget_class(type.Id) != H5T_STRING || H5Tis_variable_str(type.Id) <= 0 ||
    H5Sget_simple_extent_npoints(space.Id) != 1)
  {
    throw std::runtime_error(path + ": not a single variable-length string, as ITK writes it");
  }
  HDF5Id memoryType(H5Tcopy(H5T_C_S1), H5Tclose);
  H5Tset_size(memoryType.Id, H5T_VARIABLE);
  char* text = nullptr;
  if (H5Dread(dataset.Id, memoryType.Id, H5S_ALL, H5S_ALL, H5P_DEFAULT, &text) < 0 || !text)
  {
    throw std::runtime_error(path + ": cannot read the transform type");
  }
  std::string value(text, strnlen(text, 1024));
  H5free_memory(text);
  return value;
}

// The length of a 1-D floating point dataset, from its header only.
double HDF5DatasetLength(hid_t file, const std::string& path)
{
  HDF5Id dataset(H5Dopen2(file, path.c_str(), H5P_DEFAULT), H5Dclose);
  if (dataset.Id < 0)
  {
    throw std::runtime_error(path + ": cannot open the dataset");
  }
  HDF5Id type(H5Dget_type(dataset.Id), H5Tclose);
  HDF5Id space(H5Dget_space(dataset.Id), H5Sclose);
  if (type.Id < 0 || H5Tget_class(type.Id) != H5T_FLOAT)
  {
    throw std::runtime_error(path + ": not a floating point dataset");
  }
  if (space.Id < 0 || H5Sget_simple_extent_ndims(space.Id) != 1)
  {
    throw std::runtime_error(path + ": not a one-dimensional dataset");
  }
  hsize_t length = 0;
  H5Sget_simple_extent_dims(space.Id, &length, nullptr);
  return static_cast<double>(length);
}

std::vector<double> ReadHDF5Doubles(hid_t file, const std::string& path, size_t count)
{
  HDF5Id dataset(H5Dopen2(file, path.c_str(), H5P_DEFAULT), H5Dclose);
  std::vector<double> values(count);
  if (dataset.Id < 0 ||
    (count > 0 && H5Dread(dataset.Id, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, values.data()) < 0))
  {
    throw std::runtime_error(path + ": cannot read the values");
  }
  return values;
}

// ITK reads the misspelled "Tranform..." names of old files too: both count.
bool HDF5ParameterLength(hid_t file, const std::string& group, const std::string& name, const std::string& misspelled,
  double& length, std::string& path)
{
  bool found = false;
  for (const std::string& n : { name, misspelled })
  {
    const std::string p = group + n;
    if (!HDF5LinkExists(file, p))
    {
      continue;
    }
    double l = HDF5DatasetLength(file, p);
    if (found && l != length)
    {
      throw std::runtime_error(group + ": " + name + " and " + misspelled + " differ in length");
    }
    found = true;
    length = l;
    path = p;
  }
  return found;
}

std::vector<DeclaredTransform> ScanHDF5(const std::string& path)
{
  if (H5Fis_hdf5(path.c_str()) <= 0)
  {
    throw std::runtime_error("not an HDF5 file");
  }
  HDF5Id file(H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT), H5Fclose);
  if (file.Id < 0)
  {
    throw std::runtime_error("cannot open the HDF5 file (truncated or damaged?)");
  }
  if (!HDF5LinkExists(file.Id, "/TransformGroup"))
  {
    throw std::runtime_error("not an ITK transform file (no /TransformGroup)");
  }
  HDF5Id group(H5Gopen2(file.Id, "/TransformGroup", H5P_DEFAULT), H5Gclose);
  H5G_info_t info;
  if (group.Id < 0 || H5Gget_info(group.Id, &info) < 0)
  {
    throw std::runtime_error("/TransformGroup: not a group");
  }
  if (info.nlinks > static_cast<hsize_t>(vtkMRMLTransformStorageNode::MaximumNumberOfTransformsInFile))
  {
    throw std::runtime_error("the file holds more than " +
      std::to_string(vtkMRMLTransformStorageNode::MaximumNumberOfTransformsInFile) + " transforms");
  }
  std::vector<DeclaredTransform> out;
  for (hsize_t i = 0; i < info.nlinks; ++i)
  {
    DeclaredTransform t;
    t.Where = "/TransformGroup/" + std::to_string(i);
    if (!HDF5LinkExists(file.Id, t.Where))
    {
      throw std::runtime_error(t.Where + ": missing (transforms must be numbered from 0)");
    }
    t.Type = ReadHDF5TypeString(file.Id, t.Where + "/TransformType");
    std::string fixedPath;
    std::string parametersPath;
    t.HasFixed =
      HDF5ParameterLength(file.Id, t.Where, "/TransformFixedParameters", "/TranformFixedParameters", t.FixedCount, fixedPath);
    t.HasParameters =
      HDF5ParameterLength(file.Id, t.Where, "/TransformParameters", "/TranformParameters", t.ParameterCount, parametersPath);
    if (t.FixedCount > static_cast<double>(MaximumFixedParameters))
    {
      throw std::runtime_error(fixedPath + ": declares " + FormatCount(t.FixedCount) + " fixed parameters (too many)");
    }
    if (t.ParameterCount > MaximumParameters)
    {
      throw std::runtime_error(parametersPath + ": declares " + FormatCount(t.ParameterCount) + " parameters (too many)");
    }
    if (t.HasFixed)
    {
      t.Fixed = ReadHDF5Doubles(file.Id, fixedPath, static_cast<size_t>(t.FixedCount));
    }
    out.push_back(t);
  }
  return out;
}

bool StartsWithITKHeader(const std::string& path)
{
  std::ifstream in(path, std::ios::binary);
  std::string line;
  while (std::getline(in, line))
  {
    line = Trim(line.substr(0, 256));
    if (!line.empty())
    {
      return line.rfind("#Insight Transform File", 0) == 0;
    }
  }
  return false;
}

// numpy.savetxt of a 4x4 matrix: four rows of four numbers, '#' comments.
void ReadPlainMatrix(const std::string& path, vtkMatrix4x4* matrix)
{
  std::error_code ec;
  auto size = std::filesystem::file_size(path, ec);
  if (ec)
  {
    throw std::runtime_error("cannot read the file size");
  }
  if (size > MaximumPlainMatrixFileSize)
  {
    throw std::runtime_error("file is too large for a plain 4x4 matrix (" + std::to_string(size) + " bytes)");
  }
  std::ifstream in(path, std::ios::binary);
  if (!in)
  {
    throw std::runtime_error("cannot open the file");
  }
  std::string line;
  int row = 0;
  int lineNumber = 0;
  while (std::getline(in, line))
  {
    ++lineNumber;
    std::string trimmed = Trim(line);
    if (trimmed.empty() || trimmed[0] == '#')
    {
      continue;
    }
    if (row == 4)
    {
      throw std::runtime_error("line " + std::to_string(lineNumber) +
        ": not a plain 4x4 matrix: expected 4 rows of 4 numbers, found a fifth row");
    }
    std::vector<double> values;
    std::string token;
    auto flush = [&]() {
      if (token.empty())
      {
        return;
      }
      double v = 0;
      if (!ParseNumber(token, v))
      {
        throw std::runtime_error("line " + std::to_string(lineNumber) + ": '" + token.substr(0, 40) +
          "' is not a number (neither an ITK transform file nor a plain 4x4 matrix)");
      }
      if (!std::isfinite(v))
      {
        throw std::runtime_error("line " + std::to_string(lineNumber) + ": '" + token.substr(0, 40) +
          "' is not a finite number");
      }
      values.push_back(v);
      token.clear();
    };
    for (char ch : trimmed)
    {
      if (ch == ' ' || ch == '\t' || ch == ',' || ch == '\r')
      {
        flush();
      }
      else
      {
        token += ch;
      }
    }
    flush();
    if (values.size() != 4)
    {
      throw std::runtime_error("line " + std::to_string(lineNumber) + ": not a plain 4x4 matrix: expected 4 rows of 4 numbers, row " +
        std::to_string(row + 1) + " has " + std::to_string(values.size()));
    }
    for (int c = 0; c < 4; ++c)
    {
      matrix->SetElement(row, c, values[static_cast<size_t>(c)]);
    }
    ++row;
  }
  if (row != 4)
  {
    throw std::runtime_error("not a plain 4x4 matrix: expected 4 rows of 4 numbers, found " + std::to_string(row));
  }
  if (!IsAffine(matrix))
  {
    throw std::runtime_error("plain 4x4 matrix: the last row must be 0 0 0 1");
  }
  if (IsSingular3x3(matrix))
  {
    throw std::runtime_error("plain 4x4 matrix: the matrix is singular");
  }
}

void WritePlainMatrix(const std::string& path, vtkMatrix4x4* matrix)
{
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out)
  {
    throw std::runtime_error("cannot open the file for writing");
  }
  for (int r = 0; r < 4; ++r)
  {
    for (int c = 0; c < 4; ++c)
    {
      out << (c ? " " : "") << mrmlxml::FormatDouble(matrix->GetElement(r, c));
    }
    out << "\n";
  }
  out.close();
  if (!out)
  {
    throw std::runtime_error("cannot write the file");
  }
}

std::string FirstLine(const std::string& text)
{
  std::string s = Trim(text);
  size_t nl = s.find('\n');
  return nl == std::string::npos ? s : s.substr(0, nl);
}

// ITK's own reasons, without its file/line preamble.
std::string ITKReason(const itk::ExceptionObject& e)
{
  std::string d = e.GetDescription() ? e.GetDescription() : "";
  return FirstLine(d.empty() ? e.what() : d);
}

// ITK text and HDF5 IO choose by a lower-case extension only.
void RequireLowerCaseExtension(const std::string& path, const std::string& extension)
{
  if (path.size() < extension.size() || path.compare(path.size() - extension.size(), extension.size(), extension) != 0)
  {
    throw std::runtime_error("ITK transform files need a lower-case extension ('" + extension + "')");
  }
}

// The single non-composite transform of what ITK read.
const ITKTransformType* SingleTransform(itk::TransformFileReaderTemplate<double>* reader)
{
  std::vector<const ITKTransformType*> transforms;
  std::function<void(const ITKTransformType*)> collect = [&](const ITKTransformType* t) {
    if (!t)
    {
      return;
    }
    std::string type = t->GetTransformTypeAsString();
    if (type.find("CompositeTransform") != std::string::npos)
    {
      itk::CompositeTransformIOHelperTemplate<double> helper;
      auto& list = helper.GetTransformList(t);
      bool first = true;
      for (auto& component : list)
      {
        if (!first || component.GetPointer() != t)
        {
          collect(component.GetPointer());
        }
        first = false;
      }
      return;
    }
    transforms.push_back(t);
  };
  for (auto& t : *reader->GetTransformList())
  {
    collect(t.GetPointer());
  }
  if (transforms.size() != 1)
  {
    throw std::runtime_error("ITK read " + std::to_string(transforms.size()) + " transforms; expected exactly one");
  }
  return transforms.front();
}

// ITK's FromParent transform in LPS as a 4x4 matrix.
void LinearMatrixFromITK(const ITKTransformType* t, vtkMatrix4x4* lps)
{
  lps->Identity();
  const std::string className = t->GetNameOfClass();
  if (className == "IdentityTransform")
  {
    return;
  }
  if (className == "TranslationTransform")
  {
    auto* translation = dynamic_cast<const itk::TranslationTransform<double, 3>*>(t);
    if (!translation)
    {
      throw std::runtime_error("cannot interpret the " + t->GetTransformTypeAsString());
    }
    for (int r = 0; r < 3; ++r)
    {
      lps->SetElement(r, 3, translation->GetOffset()[r]);
    }
    return;
  }
  auto* linear = dynamic_cast<const LinearBaseType*>(t);
  if (!linear)
  {
    throw std::runtime_error("cannot interpret the " + t->GetTransformTypeAsString() + " as a matrix and an offset");
  }
  for (int r = 0; r < 3; ++r)
  {
    for (int c = 0; c < 3; ++c)
    {
      lps->SetElement(r, c, linear->GetMatrix()[r][c]);
    }
    lps->SetElement(r, 3, linear->GetOffset()[r]);
  }
}
} // namespace

vtkMRMLTransformStorageNode::vtkMRMLTransformStorageNode() = default;

vtkMRMLNode* vtkMRMLTransformStorageNode::CreateNodeInstance()
{
  return vtkMRMLTransformStorageNode::New();
}

bool vtkMRMLTransformStorageNode::CanReadInReferenceNode(vtkMRMLNode* node)
{
  return node && (node->IsA("vtkMRMLLinearTransformNode") || node->IsA("vtkMRMLBSplineTransformNode"));
}

std::vector<std::string> vtkMRMLTransformStorageNode::GetSupportedReadFileExtensions() const
{
  return { ".h5", ".hdf5", ".tfm", ".txt", ".4x4" };
}

std::vector<std::string> vtkMRMLTransformStorageNode::GetSupportedWriteFileExtensions() const
{
  return { ".h5", ".hdf5", ".tfm", ".txt", ".4x4" };
}

void vtkMRMLTransformStorageNode::SetPlainMatrixCoordinateSystem(int system)
{
  if (system != CoordinateSystemRAS && system != CoordinateSystemLPS)
  {
    vtkErrorMacro("SetPlainMatrixCoordinateSystem: " << system << " is neither RAS nor LPS");
    return;
  }
  if (this->PlainMatrixCoordinateSystem != system)
  {
    this->PlainMatrixCoordinateSystem = system;
    this->Modified();
  }
}

bool vtkMRMLTransformStorageNode::ReadDataInternal(vtkMRMLNode* node, const std::string& path)
{
  auto* linearNode = vtkMRMLLinearTransformNode::SafeDownCast(node);
  auto* bsplineNode = vtkMRMLBSplineTransformNode::SafeDownCast(node);
  const std::string extension = MatchExtension(path, this->GetSupportedReadFileExtensions());
  const bool plain = extension == ".4x4" || (extension == ".txt" && !StartsWithITKHeader(path));

  if (plain)
  {
    if (!linearNode)
    {
      throw std::runtime_error("a plain 4x4 matrix file holds a linear transform; it cannot be read into a B-spline transform node");
    }
    vtkNew<vtkMatrix4x4> toParent;
    ReadPlainMatrix(path, toParent);
    if (this->PlainMatrixCoordinateSystem == CoordinateSystemLPS)
    {
      ConjugateLPSRAS(toParent);
    }
    linearNode->SetMatrixTransformToParent(toParent);
    this->PlainMatrixText = extension == ".txt";
    return true;
  }

  RequireLowerCaseExtension(path, extension);
  RegisterITKTransformIO();
  const bool hdf5 = extension == ".h5" || extension == ".hdf5";
  HDF5Quiet quiet;
  std::vector<DeclaredTransform> declared = hdf5 ? ScanHDF5(path) : TextScanner(path).Scan();
  if (!hdf5 && declared.empty())
  {
    throw std::runtime_error("not an ITK transform file (no 'Transform:' line)");
  }
  CheckDeclaredTransforms(declared, bsplineNode != nullptr);

  auto reader = itk::TransformFileReaderTemplate<double>::New();
  reader->SetFileName(path);
  try
  {
    reader->Update();
  }
  catch (const itk::ExceptionObject& e)
  {
    throw std::runtime_error("ITK could not read the transform: " + ITKReason(e));
  }
  const ITKTransformType* transform = SingleTransform(reader);
  std::string reason;
  const TransformKind kind = ClassifyType(transform->GetTransformTypeAsString(), reason);

  if (kind == TransformKind::Linear && linearNode)
  {
    vtkNew<vtkMatrix4x4> fromParent;
    LinearMatrixFromITK(transform, fromParent);
    if (!IsFiniteMatrix(fromParent))
    {
      throw std::runtime_error(transform->GetTransformTypeAsString() + ": a matrix value is not a finite number");
    }
    if (IsSingular3x3(fromParent))
    {
      throw std::runtime_error(transform->GetTransformTypeAsString() + ": the matrix is singular");
    }
    ConjugateLPSRAS(fromParent);
    linearNode->SetMatrixTransformFromParent(fromParent);
    return true;
  }
  if ((kind == TransformKind::BSpline || kind == TransformKind::InverseBSpline) && bsplineNode)
  {
    const auto& fixed = transform->GetFixedParameters();
    const auto& parameters = transform->GetParameters();
    if (fixed.Size() != 18)
    {
      throw std::runtime_error("B-spline: ITK gave " + std::to_string(fixed.Size()) + " fixed parameters");
    }
    double origin[3], spacing[3], sizes[3], direction[3][3];
    int size[3];
    for (int a = 0; a < 3; ++a)
    {
      sizes[a] = fixed[a];
      origin[a] = fixed[3 + a];
      spacing[a] = fixed[6 + a];
      for (int b = 0; b < 3; ++b)
      {
        direction[a][b] = fixed[9 + 3 * a + b];
      }
    }
    std::string why = vtkLapNavBSplineTransform::CheckGrid(origin, spacing, direction, sizes);
    if (!why.empty())
    {
      throw std::runtime_error("B-spline " + why);
    }
    for (int a = 0; a < 3; ++a)
    {
      size[a] = static_cast<int>(sizes[a]);
    }
    std::vector<double> coefficients(parameters.Size());
    for (size_t i = 0; i < coefficients.size(); ++i)
    {
      coefficients[i] = parameters[static_cast<unsigned int>(i)];
      if (!std::isfinite(coefficients[i]))
      {
        throw std::runtime_error("B-spline parameter " + std::to_string(i + 1) + " is not a finite number");
      }
    }
    vtkNew<vtkLapNavBSplineTransform> grid;
    grid->SetGrid(origin, spacing, direction, size);
    if (!grid->SetCoefficients(coefficients))
    {
      throw std::runtime_error("B-spline: " + std::to_string(coefficients.size()) + " parameters do not fit the grid");
    }
    vtkNew<vtkMatrix4x4> lpsToRas;
    LPSRASMatrix(lpsToRas);
    if (!grid->Conjugate(lpsToRas))
    {
      throw std::runtime_error("B-spline: the grid cannot be converted from LPS to RAS");
    }
    // A forward ITK grid is the resampling (from parent) transform; Slicer's
    // Inverse... class marks a grid that is the transform to parent.
    bsplineNode->SetGridTransform(grid, kind == TransformKind::BSpline);
    return true;
  }
  throw std::runtime_error("ITK read a " + transform->GetTransformTypeAsString() + ", which does not fit a " +
    node->GetClassName());
}

bool vtkMRMLTransformStorageNode::WriteDataInternal(vtkMRMLNode* node, const std::string& path)
{
  auto* linearNode = vtkMRMLLinearTransformNode::SafeDownCast(node);
  auto* bsplineNode = vtkMRMLBSplineTransformNode::SafeDownCast(node);
  const std::string extension = MatchExtension(path, this->GetSupportedWriteFileExtensions());
  const bool plain = extension == ".4x4" || (extension == ".txt" && this->PlainMatrixText && linearNode);

  if (plain)
  {
    if (!linearNode)
    {
      throw std::runtime_error("a B-spline transform cannot be written as a plain 4x4 matrix");
    }
    vtkNew<vtkMatrix4x4> toParent;
    linearNode->GetMatrixTransformToParent(toParent);
    if (this->PlainMatrixCoordinateSystem == CoordinateSystemLPS)
    {
      ConjugateLPSRAS(toParent);
    }
    WritePlainMatrix(path, toParent);
    return true;
  }

  RequireLowerCaseExtension(path, extension);
  RegisterITKTransformIO();
  ITKTransformType::Pointer transform;
  if (linearNode)
  {
    vtkNew<vtkMatrix4x4> toParent;
    linearNode->GetMatrixTransformToParent(toParent);
    if (!IsAffine(toParent))
    {
      throw std::runtime_error("the matrix is not affine (last row must be 0 0 0 1)");
    }
    if (!IsFiniteMatrix(toParent) || IsSingular3x3(toParent))
    {
      throw std::runtime_error("the matrix is singular or not finite; ITK files hold its inverse");
    }
    // ITK holds the resampling transform: from parent, in LPS.
    vtkNew<vtkMatrix4x4> fromParent;
    vtkMatrix4x4::Invert(toParent, fromParent);
    ConjugateLPSRAS(fromParent);
    auto affine = itk::AffineTransform<double, 3>::New();
    itk::AffineTransform<double, 3>::MatrixType m;
    itk::AffineTransform<double, 3>::OutputVectorType offset;
    for (unsigned int r = 0; r < 3; ++r)
    {
      for (unsigned int c = 0; c < 3; ++c)
      {
        m[r][c] = fromParent->GetElement(static_cast<int>(r), static_cast<int>(c));
      }
      offset[r] = fromParent->GetElement(static_cast<int>(r), 3);
    }
    affine->SetMatrix(m);
    affine->SetOffset(offset);
    transform = affine;
  }
  else if (bsplineNode)
  {
    if (!bsplineNode->GetGridTransform()->HasGrid())
    {
      throw std::runtime_error("the B-spline transform has no grid");
    }
    vtkNew<vtkLapNavBSplineTransform> grid;
    grid->DeepCopy(bsplineNode->GetGridTransform());
    vtkNew<vtkMatrix4x4> rasToLps;
    LPSRASMatrix(rasToLps);
    if (!grid->Conjugate(rasToLps))
    {
      throw std::runtime_error("the grid cannot be converted from RAS to LPS");
    }
    double origin[3], spacing[3], direction[3][3];
    int size[3];
    grid->GetGridOrigin(origin);
    grid->GetGridSpacing(spacing);
    grid->GetGridDirection(direction);
    grid->GetGridSize(size);
    BSplineType::FixedParametersType fixed(18);
    for (unsigned int a = 0; a < 3; ++a)
    {
      fixed[a] = size[a];
      fixed[3 + a] = origin[a];
      fixed[6 + a] = spacing[a];
      for (unsigned int b = 0; b < 3; ++b)
      {
        fixed[9 + 3 * a + b] = direction[a][b];
      }
    }
    const std::vector<double>& coefficients = grid->GetCoefficients();
    BSplineType::ParametersType parameters(static_cast<unsigned int>(coefficients.size()));
    std::copy(coefficients.begin(), coefficients.end(), parameters.begin());
    // Slicer writes the from-parent transform; a to-parent grid is its inverse.
    BSplineType::Pointer bspline;
    if (bsplineNode->GetGridIsTransformFromParent())
    {
      bspline = BSplineType::New();
    }
    else
    {
      bspline = InverseBSplineTransform::New().GetPointer();
    }
    try
    {
      bspline->SetFixedParameters(fixed);
      bspline->SetParametersByValue(parameters);
    }
    catch (const itk::ExceptionObject& e)
    {
      throw std::runtime_error("ITK refused the B-spline parameters: " + ITKReason(e));
    }
    transform = bspline.GetPointer();
  }
  else
  {
    throw std::runtime_error(std::string("cannot write a ") + node->GetClassName());
  }

  auto writer = itk::TransformFileWriterTemplate<double>::New();
  writer->SetInput(transform);
  writer->SetFileName(path);
  HDF5Quiet quiet;
  try
  {
    writer->Update();
  }
  catch (const itk::ExceptionObject& e)
  {
    throw std::runtime_error("ITK could not write the transform: " + ITKReason(e));
  }
  return true;
}

void vtkMRMLTransformStorageNode::ReadXMLAttributes(const char** atts)
{
  int wasModifying = this->StartModify();
  this->Superclass::ReadXMLAttributes(atts);
  for (const char** a = atts; a && a[0] && a[1]; a += 2)
  {
    if (!std::strcmp(a[0], "plainMatrixCoordinateSystem"))
    {
      if (!std::strcmp(a[1], "RAS"))
      {
        this->PlainMatrixCoordinateSystem = CoordinateSystemRAS;
      }
      else if (!std::strcmp(a[1], "LPS"))
      {
        this->PlainMatrixCoordinateSystem = CoordinateSystemLPS;
      }
      else
      {
        throw std::runtime_error(std::string("attribute 'plainMatrixCoordinateSystem': expected RAS or LPS (value \"") +
          std::string(a[1]).substr(0, 80) + "\")");
      }
    }
    else if (!std::strcmp(a[0], "plainMatrixText"))
    {
      this->PlainMatrixText = mrmlxml::ParseBool(a[0], a[1]);
    }
  }
  this->EndModify(wasModifying);
}

void vtkMRMLTransformStorageNode::WriteXML(ostream& of, int indent)
{
  this->Superclass::WriteXML(of, indent);
  mrmlxml::WriteAttribute(of, indent, "plainMatrixCoordinateSystem",
    this->PlainMatrixCoordinateSystem == CoordinateSystemLPS ? "LPS" : "RAS");
  mrmlxml::WriteAttribute(of, indent, "plainMatrixText", mrmlxml::FormatBool(this->PlainMatrixText));
}

void vtkMRMLTransformStorageNode::Copy(vtkMRMLNode* node)
{
  int wasModifying = this->StartModify();
  this->Superclass::Copy(node);
  if (auto* other = vtkMRMLTransformStorageNode::SafeDownCast(node))
  {
    this->PlainMatrixCoordinateSystem = other->PlainMatrixCoordinateSystem;
    this->PlainMatrixText = other->PlainMatrixText;
  }
  this->EndModify(wasModifying);
}

void vtkMRMLTransformStorageNode::PrintSelf(ostream& os, vtkIndent indent)
{
  this->Superclass::PrintSelf(os, indent);
  os << indent << "PlainMatrixCoordinateSystem: "
     << (this->PlainMatrixCoordinateSystem == CoordinateSystemLPS ? "LPS" : "RAS") << "\n";
  os << indent << "PlainMatrixText: " << this->PlainMatrixText << "\n";
}
