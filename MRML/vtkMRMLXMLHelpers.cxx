#include "vtkMRMLXMLHelpers.h"

#include <vtkMatrix4x4.h>

#include <cctype>
#include <charconv>
#include <system_error>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <iomanip>
#include <limits>
#include <ostream>
#include <sstream>
#include <stdexcept>

namespace mrmlxml
{
namespace
{
[[noreturn]] void Fail(const char* name, const char* value, const char* what)
{
  std::string v = value ? value : "(null)";
  if (v.size() > 80)
  {
    v = v.substr(0, 80) + "...";
  }
  throw std::runtime_error(std::string("attribute '") + name + "': " + what + " (value \"" + v + "\")");
}
} // namespace

std::string Escape(const std::string& value)
{
  std::string out;
  out.reserve(value.size());
  for (unsigned char c : value)
  {
    switch (c)
    {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '"': out += "&quot;"; break;
      default:
        if (c < 0x20)
        {
          char buf[8];
          std::snprintf(buf, sizeof(buf), "&#%d;", c);
          out += buf;
        }
        else
        {
          out += static_cast<char>(c);
        }
    }
  }
  return out;
}

void WriteAttribute(std::ostream& of, int indent, const char* name, const std::string& value)
{
  of << "\n" << std::string(static_cast<size_t>(indent), ' ') << name << "=\"" << Escape(value) << "\"";
}

bool ParseBool(const char* name, const char* value)
{
  if (!value)
  {
    Fail(name, value, "missing value");
  }
  if (!std::strcmp(value, "true") || !std::strcmp(value, "1"))
  {
    return true;
  }
  if (!std::strcmp(value, "false") || !std::strcmp(value, "0"))
  {
    return false;
  }
  Fail(name, value, "expected true or false");
}

int ParseInt(const char* name, const char* value)
{
  std::vector<int> v = ParseInts(name, value, 1);
  return v[0];
}

double ParseDouble(const char* name, const char* value)
{
  std::vector<double> v = ParseDoubles(name, value, 1);
  return v[0];
}

std::vector<double> ParseDoubles(const char* name, const char* value, int expectedCount)
{
  if (!value)
  {
    Fail(name, value, "missing value");
  }
  std::vector<double> out;
  const char* p = value;
  while (true)
  {
    while (*p == ' ' || *p == '\t' || *p == '\n' || *p == '\r' || *p == ',')
    {
      ++p;
    }
    if (!*p)
    {
      break;
    }
    // from_chars ignores the C locale, which a GUI may have set to a decimal comma.
    const char* stop = p;
    while (*stop && *stop != ' ' && *stop != '\t' && *stop != '\n' && *stop != '\r' && *stop != ',')
    {
      ++stop;
    }
    const char* start = (*p == '+') ? p + 1 : p;
    double d = 0;
    auto result = std::from_chars(start, stop, d);
    if (result.ec == std::errc::invalid_argument || result.ptr != stop)
    {
      std::string token(p, stop);
      if (token == "nan" || token == "-nan" || token == "inf" || token == "-inf" || token == "NaN" || token == "Inf")
      {
        Fail(name, value, "number is not finite");
      }
      Fail(name, value, "not a number");
    }
    if (result.ec == std::errc::result_out_of_range)
    {
      // Underflow below the smallest denormal reads as zero; overflow is refused.
      std::string token(p, stop);
      bool underflow = token.find("e-") != std::string::npos || token.find("E-") != std::string::npos;
      if (!underflow)
      {
        Fail(name, value, "number is not finite");
      }
      d = 0.0;
    }
    if (!std::isfinite(d))
    {
      Fail(name, value, "number is not finite");
    }
    const char* end = stop;
    out.push_back(d);
    p = end;
    if (expectedCount >= 0 && static_cast<int>(out.size()) > expectedCount)
    {
      break;
    }
  }
  if (expectedCount >= 0 && static_cast<int>(out.size()) != expectedCount)
  {
    Fail(name, value, ("expected " + std::to_string(expectedCount) + " numbers").c_str());
  }
  return out;
}

std::vector<int> ParseInts(const char* name, const char* value, int expectedCount)
{
  if (!value)
  {
    Fail(name, value, "missing value");
  }
  std::vector<int> out;
  const char* p = value;
  while (true)
  {
    while (*p == ' ' || *p == '\t' || *p == '\n' || *p == '\r' || *p == ',')
    {
      ++p;
    }
    if (!*p)
    {
      break;
    }
    char* end = nullptr;
    errno = 0;
    long v = std::strtol(p, &end, 10);
    if (end == p || (*end && *end != ' ' && *end != '\t' && *end != '\n' && *end != '\r' && *end != ','))
    {
      Fail(name, value, "not an integer");
    }
    if (errno == ERANGE || v > std::numeric_limits<int>::max() || v < std::numeric_limits<int>::min())
    {
      Fail(name, value, "integer out of range");
    }
    out.push_back(static_cast<int>(v));
    p = end;
    if (expectedCount >= 0 && static_cast<int>(out.size()) > expectedCount)
    {
      break;
    }
  }
  if (expectedCount >= 0 && static_cast<int>(out.size()) != expectedCount)
  {
    Fail(name, value, ("expected " + std::to_string(expectedCount) + " integers").c_str());
  }
  return out;
}

void ParseMatrix(const char* name, const char* value, vtkMatrix4x4* matrix)
{
  std::vector<double> v = ParseDoubles(name, value, 16);
  for (int i = 0; i < 4; ++i)
  {
    for (int j = 0; j < 4; ++j)
    {
      matrix->SetElement(i, j, v[static_cast<size_t>(4 * i + j)]);
    }
  }
}

std::string FormatDouble(double v)
{
  // The shortest text that reads back to the same double, locale independent.
  char buf[64];
  auto result = std::to_chars(buf, buf + sizeof(buf), v);
  return std::string(buf, result.ptr);
}

std::string FormatDoubles(const double* v, int n)
{
  std::string out;
  for (int i = 0; i < n; ++i)
  {
    if (i)
    {
      out += ' ';
    }
    out += FormatDouble(v[i]);
  }
  return out;
}

std::string FormatMatrix(vtkMatrix4x4* matrix)
{
  double v[16];
  for (int i = 0; i < 4; ++i)
  {
    for (int j = 0; j < 4; ++j)
    {
      v[4 * i + j] = matrix->GetElement(i, j);
    }
  }
  return FormatDoubles(v, 16);
}

std::string FormatBool(bool b)
{
  return b ? "true" : "false";
}

std::string EscapeListItem(const std::string& s)
{
  std::string out;
  for (char c : s)
  {
    if (c == ':' || c == ';' || c == '%' || c == '|')
    {
      char buf[4];
      std::snprintf(buf, sizeof(buf), "%%%02X", static_cast<unsigned char>(c));
      out += buf;
    }
    else
    {
      out += c;
    }
  }
  return out;
}

std::string UnescapeListItem(const std::string& s)
{
  std::string out;
  for (size_t i = 0; i < s.size(); ++i)
  {
    if (s[i] == '%' && i + 2 < s.size() && std::isxdigit(static_cast<unsigned char>(s[i + 1])) &&
      std::isxdigit(static_cast<unsigned char>(s[i + 2])))
    {
      out += static_cast<char>(std::strtol(s.substr(i + 1, 2).c_str(), nullptr, 16));
      i += 2;
    }
    else
    {
      out += s[i];
    }
  }
  return out;
}
} // namespace mrmlxml
