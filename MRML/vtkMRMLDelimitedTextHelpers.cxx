#include "vtkMRMLDelimitedTextHelpers.h"

#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <system_error>

namespace fs = std::filesystem;

namespace mrmltext
{
std::string ReadTextFile(const std::string& path, std::uintmax_t maxBytes)
{
  std::error_code ec;
  if (!fs::exists(path, ec))
  {
    throw std::runtime_error("file does not exist");
  }
  if (!fs::is_regular_file(path, ec))
  {
    throw std::runtime_error("not a regular file");
  }
  std::uintmax_t size = fs::file_size(path, ec);
  if (ec)
  {
    throw std::runtime_error("cannot determine the file size: " + ec.message());
  }
  if (size > maxBytes)
  {
    throw std::runtime_error("file is too large (" + std::to_string(size) + " bytes; the limit is " +
      std::to_string(maxBytes) + ")");
  }
  std::ifstream in(path, std::ios::binary);
  if (!in)
  {
    throw std::runtime_error("cannot open the file for reading");
  }
  std::string text(static_cast<size_t>(size), '\0');
  in.read(&text[0], static_cast<std::streamsize>(size));
  if (static_cast<std::uintmax_t>(in.gcount()) != size)
  {
    throw std::runtime_error("cannot read the whole file");
  }
  return text;
}

void WriteTextFile(const std::string& path, const std::string& content)
{
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out)
  {
    throw std::runtime_error("cannot open the file for writing");
  }
  out.write(content.data(), static_cast<std::streamsize>(content.size()));
  out.flush();
  if (!out)
  {
    throw std::runtime_error("cannot write the file (disk full?)");
  }
}

namespace
{
// The quoting state machine of Slicer's CSV reader: a quote only opens a
// quoted field as the field's first character; a quote followed by anything
// but a quote or the delimiter closes the quoted part and the rest is kept,
// so that no character of a malformed field is lost.
enum class State
{
  Unquoted,
  Quoted,
  QuotedQuote
};
} // namespace

Record SplitLine(const std::string& line, char delimiter, long lineNumber)
{
  Record r;
  r.Line = lineNumber;
  std::string field;
  bool quoted = false;
  State state = State::Unquoted;
  for (char c : line)
  {
    switch (state)
    {
      case State::Unquoted:
        if (c == delimiter)
        {
          r.Fields.push_back(field);
          r.Quoted.push_back(quoted);
          field.clear();
          quoted = false;
        }
        else if (c == '"' && field.empty() && !quoted)
        {
          state = State::Quoted;
          quoted = true;
        }
        else
        {
          field.push_back(c);
        }
        break;
      case State::Quoted:
        if (c == '"')
        {
          state = State::QuotedQuote;
        }
        else
        {
          field.push_back(c);
        }
        break;
      case State::QuotedQuote:
        if (c == delimiter)
        {
          r.Fields.push_back(field);
          r.Quoted.push_back(quoted);
          field.clear();
          quoted = false;
          state = State::Unquoted;
        }
        else if (c == '"')
        {
          field.push_back('"');
          state = State::Quoted;
        }
        else
        {
          field.push_back(c);
          state = State::Unquoted;
        }
        break;
    }
  }
  r.Fields.push_back(field);
  r.Quoted.push_back(quoted);
  return r;
}

std::vector<Record> SplitRecords(const std::string& text, char delimiter)
{
  std::vector<Record> records;
  Record current;
  std::string field;
  bool quoted = false;
  bool recordHasContent = false;
  State state = State::Unquoted;
  long line = 1;
  long quoteLine = 0;
  current.Line = 1;

  auto endField = [&]() {
    current.Fields.push_back(field);
    current.Quoted.push_back(quoted);
    field.clear();
    quoted = false;
  };
  auto endRecord = [&]() {
    endField();
    if (recordHasContent)
    {
      records.push_back(std::move(current));
    }
    current = Record();
    current.Line = line + 1;
    recordHasContent = false;
  };

  for (size_t i = 0; i < text.size(); ++i)
  {
    char c = text[i];
    if (state == State::Quoted)
    {
      if (c == '"')
      {
        state = State::QuotedQuote;
      }
      else
      {
        if (c == '\n')
        {
          ++line;
        }
        field.push_back(c);
      }
      continue;
    }
    if (state == State::QuotedQuote)
    {
      if (c == '"')
      {
        field.push_back('"');
        state = State::Quoted;
        continue;
      }
      state = State::Unquoted;
      if (c != delimiter && c != '\n' && c != '\r')
      {
        field.push_back(c);
        continue;
      }
    }
    // Unquoted.
    if (c == '\r' && i + 1 < text.size() && text[i + 1] == '\n')
    {
      continue; // CRLF: the '\n' ends the record
    }
    if (c == '\n' || c == '\r')
    {
      endRecord();
      ++line;
    }
    else if (c == delimiter)
    {
      endField();
      recordHasContent = true;
    }
    else if (c == '"' && field.empty() && !quoted)
    {
      state = State::Quoted;
      quoted = true;
      quoteLine = line;
      recordHasContent = true;
    }
    else
    {
      field.push_back(c);
      recordHasContent = true;
    }
  }
  if (state == State::Quoted)
  {
    throw std::runtime_error("line " + std::to_string(quoteLine) + ": a quoted field is not closed");
  }
  if (recordHasContent || !field.empty())
  {
    endField();
    records.push_back(std::move(current));
  }
  return records;
}

std::string QuoteField(const std::string& value, char delimiter, bool always)
{
  bool needed = always || value.find(delimiter) != std::string::npos || value.find('"') != std::string::npos ||
    value.find('\n') != std::string::npos || value.find('\r') != std::string::npos;
  if (!needed)
  {
    return value;
  }
  std::string out = "\"";
  for (char c : value)
  {
    if (c == '"')
    {
      out += '"';
    }
    out += c;
  }
  out += '"';
  return out;
}

std::string Trim(const std::string& text)
{
  size_t b = text.find_first_not_of(" \t\r\n");
  if (b == std::string::npos)
  {
    return "";
  }
  size_t e = text.find_last_not_of(" \t\r\n");
  return text.substr(b, e - b + 1);
}

NumberStatus ParseDouble(const std::string& text, double& value)
{
  std::string t = Trim(text);
  if (t.empty())
  {
    return NumberStatus::NotANumber;
  }
  // from_chars ignores the C locale, which a GUI may have set to a decimal comma.
  const char* first = t.c_str();
  const char* last = first + t.size();
  if (*first == '+')
  {
    ++first;
  }
  double d = 0;
  auto result = std::from_chars(first, last, d);
  if (result.ec == std::errc::invalid_argument || result.ptr != last)
  {
    return NumberStatus::NotANumber;
  }
  if (result.ec == std::errc::result_out_of_range)
  {
    // Below the smallest denormal reads as zero; overflow is not a value.
    bool underflow = t.find("e-") != std::string::npos || t.find("E-") != std::string::npos;
    if (!underflow)
    {
      return NumberStatus::NotFinite;
    }
    d = 0.0;
  }
  if (!std::isfinite(d))
  {
    value = d; // "nan", "inf": callers that accept them can keep the value
    return NumberStatus::NotFinite;
  }
  value = d;
  return NumberStatus::Ok;
}

bool ParseInteger(const std::string& text, long long& value)
{
  std::string t = Trim(text);
  if (t.empty())
  {
    return false;
  }
  char* end = nullptr;
  errno = 0;
  long long v = std::strtoll(t.c_str(), &end, 10);
  if (end != t.c_str() + t.size() || errno == ERANGE)
  {
    return false;
  }
  value = v;
  return true;
}
} // namespace mrmltext
