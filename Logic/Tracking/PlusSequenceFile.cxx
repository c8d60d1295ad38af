// PLUS sequence files: MetaImage (.mha) "Key = Value" and NRRD "key:=value"
// headers with Seq_FrameNNNN_<Field> entries (PLUS Toolkit, "Sequence
// metafile format"; PlusLib vtkPlusMetaImageSequenceIO / vtkPlusNrrdSequenceIO).
#include "PlusSequenceFile.h"

#include <Eigen/Dense>

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cctype>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iomanip>
#include <limits>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <unistd.h>

namespace lapnav
{
namespace tracking
{
namespace
{
/// A PLUS recording at 1 kHz for three hours has about 10 million frames; more
/// than that in a header is a corrupt or hostile file, refused before any
/// allocation sized by it.
constexpr long long MaximumFrameCount = 10000000;
/// PLUS writes header lines of a few hundred characters; one far longer is
/// image data reached without an ElementDataFile line.
constexpr std::size_t MaximumLineLength = 64 * 1024;

std::string Trim(const std::string& text)
{
  const auto first = text.find_first_not_of(" \t\r\n");
  if (first == std::string::npos)
  {
    return std::string();
  }
  const auto last = text.find_last_not_of(" \t\r\n");
  return text.substr(first, last - first + 1);
}

bool EndsWith(const std::string& text, const std::string& suffix)
{
  return text.size() >= suffix.size() &&
    text.compare(text.size() - suffix.size(), suffix.size(), suffix) == 0;
}

std::string Lower(std::string text)
{
  std::transform(text.begin(), text.end(), text.begin(),
    [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return text;
}

/// Locale-independent, so a German-locale process reads "0.5" as a half.
bool ParseDouble(const std::string& token, double& value)
{
  const char* begin = token.data();
  const char* end = begin + token.size();
  if (begin != end && *begin == '+')
  {
    ++begin;
  }
  const auto result = std::from_chars(begin, end, value);
  return result.ec == std::errc() && result.ptr == end;
}

std::vector<std::string> SplitWhitespace(const std::string& text)
{
  std::vector<std::string> tokens;
  std::istringstream stream(text);
  std::string token;
  while (stream >> token)
  {
    tokens.push_back(token);
  }
  return tokens;
}

struct FrameField
{
  std::string Value;
  int Line = 0;
};

struct FrameRecord
{
  std::optional<FrameField> Timestamp;
  std::map<std::string, FrameField> Matrices; ///< by transform name without "Transform"
  std::map<std::string, FrameField> Statuses;
  std::map<std::string, std::string> Others;
};

[[noreturn]] void Fail(const std::string& path, int line, const std::string& what)
{
  std::ostringstream message;
  message << path;
  if (line > 0)
  {
    message << ":" << line;
  }
  message << ": " << what;
  throw std::runtime_error(message.str());
}

Eigen::Matrix4d ParseMatrix(const std::string& path, const std::string& field, const FrameField& value)
{
  const auto tokens = SplitWhitespace(value.Value);
  if (tokens.size() != 16)
  {
    Fail(path, value.Line,
      field + " has " + std::to_string(tokens.size()) + " numbers, expected 16 (a row-major 4x4 matrix)");
  }
  Eigen::Matrix4d matrix;
  for (int i = 0; i < 16; ++i)
  {
    double number = 0.0;
    if (!ParseDouble(tokens[i], number) || !std::isfinite(number))
    {
      Fail(path, value.Line, field + " element " + std::to_string(i) + " is not a finite number: '" + tokens[i] + "'");
    }
    matrix(i / 4, i % 4) = number;
  }
  return matrix;
}

/// Rigid within what PLUS's own float round trips leave (about 1e-6), with room
/// for trackers that orthonormalise in single precision.
void CheckRigid(const std::string& path, const std::string& field, int line, const Eigen::Matrix4d& m)
{
  const Eigen::Matrix3d r = m.topLeftCorner<3, 3>();
  const double orthogonality = (r.transpose() * r - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
  const double lastRow = (m.row(3) - Eigen::RowVector4d(0, 0, 0, 1)).cwiseAbs().maxCoeff();
  if (orthogonality > 1e-3 || r.determinant() < 0.0 || lastRow > 1e-9)
  {
    std::ostringstream what;
    what << field << " is not a rigid transform (|R^T R - I| = " << orthogonality
         << ", det R = " << r.determinant() << ", last row off by " << lastRow << ")";
    Fail(path, line, what.str());
  }
}

std::string FormatNumber(double value)
{
  char buffer[64];
  const auto result = std::to_chars(buffer, buffer + sizeof(buffer), value);
  std::string text(buffer, result.ptr);
  return text == "-0" ? std::string("0") : text;
}
} // namespace

PlusSequence ReadPlusSequence(const std::string& path)
{
  std::ifstream file(path, std::ios::binary);
  if (!file)
  {
    throw std::runtime_error(path + ": cannot open the file for reading");
  }

  // The format comes from the first line: NRRD files start with their magic.
  std::string line;
  if (!std::getline(file, line))
  {
    Fail(path, 0, "the file is empty, not a PLUS sequence file");
  }
  const bool nrrd = line.rfind("NRRD", 0) == 0;
  int lineNumber = 1;
  if (!nrrd)
  {
    file.clear();
    file.seekg(0);
    lineNumber = 0;
  }

  PlusSequence sequence;
  std::map<long long, FrameRecord> frames;
  long long declaredFrames = -1;
  bool headerEnded = false;
  bool sawObjectType = false;

  while (true)
  {
    line.clear();
    // Bounded line read: a binary blob without newlines must not become one
    // giant string.
    char c = 0;
    bool gotAny = false;
    while (file.get(c))
    {
      gotAny = true;
      if (c == '\n')
      {
        break;
      }
      line.push_back(c);
      if (line.size() > MaximumLineLength)
      {
        Fail(path, lineNumber + 1,
          "header line longer than " + std::to_string(MaximumLineLength) +
            " characters (binary data before the end of the header?)");
      }
    }
    if (!gotAny)
    {
      break;
    }
    ++lineNumber;
    if (!line.empty() && line.back() == '\r')
    {
      line.pop_back();
    }

    std::string key;
    std::string value;
    if (nrrd)
    {
      if (Trim(line).empty())
      {
        headerEnded = true; // NRRD: the header ends at the first blank line
        break;
      }
      if (line[0] == '#')
      {
        continue;
      }
      const auto keyValue = line.find(":=");
      const auto field = line.find(": ");
      if (keyValue != std::string::npos && (field == std::string::npos || keyValue < field))
      {
        key = Trim(line.substr(0, keyValue));
        value = Trim(line.substr(keyValue + 2));
      }
      else if (field != std::string::npos)
      {
        key = Trim(line.substr(0, field));
        value = Trim(line.substr(field + 2));
      }
      else
      {
        Fail(path, lineNumber, "not a NRRD header line: '" + line.substr(0, 80) + "'");
      }
    }
    else
    {
      if (Trim(line).empty())
      {
        continue;
      }
      const auto equals = line.find('=');
      if (equals == std::string::npos)
      {
        Fail(path, lineNumber,
          "not a MetaImage header line (no '='): '" + line.substr(0, 80) + "'; not a PLUS sequence file?");
      }
      key = Trim(line.substr(0, equals));
      value = Trim(line.substr(equals + 1));
    }

    if (key.rfind("Seq_Frame", 0) == 0)
    {
      // Seq_Frame<digits>_<Field>
      std::size_t position = 9;
      while (position < key.size() && std::isdigit(static_cast<unsigned char>(key[position])))
      {
        ++position;
      }
      if (position == 9 || position >= key.size() || key[position] != '_' || position - 9 > 12)
      {
        Fail(path, lineNumber, "malformed frame field name '" + key + "' (expected Seq_FrameNNNN_Name)");
      }
      const long long index = std::stoll(key.substr(9, position - 9));
      if (declaredFrames >= 0 && index >= declaredFrames)
      {
        Fail(path, lineNumber,
          "frame index " + std::to_string(index) + " is out of DimSize (" + std::to_string(declaredFrames) +
            " frames)");
      }
      if (index >= MaximumFrameCount)
      {
        Fail(path, lineNumber, "frame index " + std::to_string(index) + " exceeds the limit of " +
            std::to_string(MaximumFrameCount) + " frames");
      }
      const std::string name = key.substr(position + 1);
      FrameRecord& record = frames[index];
      if (name == "Timestamp")
      {
        record.Timestamp = FrameField{ value, lineNumber };
      }
      else if (EndsWith(name, "TransformStatus"))
      {
        record.Statuses[name.substr(0, name.size() - 15)] = FrameField{ value, lineNumber };
      }
      else if (EndsWith(name, "Transform") && name.size() > 9)
      {
        record.Matrices[name.substr(0, name.size() - 9)] = FrameField{ value, lineNumber };
      }
      else
      {
        record.Others[name] = value;
      }
      continue;
    }

    const std::string lowerKey = Lower(key);
    if (lowerKey == "objecttype")
    {
      sawObjectType = true;
    }
    if (lowerKey == "dimsize" || (nrrd && lowerKey == "sizes"))
    {
      const auto tokens = SplitWhitespace(value);
      double count = 0.0;
      if (tokens.empty() || !ParseDouble(tokens.back(), count) || count < 0 || count != std::floor(count))
      {
        Fail(path, lineNumber, key + " has no frame count as its last value: '" + value + "'");
      }
      if (count > static_cast<double>(MaximumFrameCount))
      {
        Fail(path, lineNumber, key + " declares " + tokens.back() + " frames, more than the limit of " +
            std::to_string(MaximumFrameCount));
      }
      declaredFrames = static_cast<long long>(count);
      if (!frames.empty() && frames.rbegin()->first >= declaredFrames)
      {
        Fail(path, lineNumber, "frame index " + std::to_string(frames.rbegin()->first) +
            " is out of DimSize (" + std::to_string(declaredFrames) + " frames)");
      }
    }
    sequence.Header[key] = value;
    if (!nrrd && lowerKey == "elementdatafile")
    {
      headerEnded = true; // MetaImage: the last header field
      break;
    }
    if (nrrd && (lowerKey == "data file" || lowerKey == "datafile"))
    {
      // A detached NRRD header may end here without a blank line.
      headerEnded = true;
    }
  }

  if (!nrrd && !sawObjectType && frames.empty())
  {
    Fail(path, 0, "not a PLUS sequence file (no ObjectType and no Seq_Frame fields)");
  }
  if (!headerEnded)
  {
    Fail(path, lineNumber,
      nrrd ? "the NRRD header does not end (no blank line): truncated file?"
           : "the header has no ElementDataFile line: truncated file?");
  }
  if (declaredFrames < 0)
  {
    Fail(path, 0, nrrd ? "no 'sizes' field, so the frame count is unknown" : "no DimSize field, so the frame count is unknown");
  }
  if (static_cast<long long>(frames.size()) != declaredFrames)
  {
    // Every key is below declaredFrames, so the first gap is the missing frame.
    long long missing = 0;
    for (const auto& entry : frames)
    {
      if (entry.first != missing)
      {
        break;
      }
      ++missing;
    }
    Fail(path, 0, "frame " + std::to_string(missing) + " of " + std::to_string(declaredFrames) +
        " has no fields (missing Timestamp): truncated file?");
  }

  const std::size_t frameCount = static_cast<std::size_t>(declaredFrames);
  // Every transform name seen in any frame gets one pose per frame.
  std::vector<std::string> names;
  for (const auto& entry : frames)
  {
    for (const auto& matrix : entry.second.Matrices)
    {
      names.push_back(matrix.first);
    }
    for (const auto& status : entry.second.Statuses)
    {
      names.push_back(status.first);
    }
  }
  std::sort(names.begin(), names.end());
  names.erase(std::unique(names.begin(), names.end()), names.end());

  sequence.Timestamps.resize(frameCount);
  for (const auto& name : names)
  {
    sequence.Transforms[name].resize(frameCount);
  }
  for (const auto& entry : frames)
  {
    const std::size_t index = static_cast<std::size_t>(entry.first);
    const FrameRecord& record = entry.second;
    if (!record.Timestamp)
    {
      Fail(path, 0, "frame " + std::to_string(index) + " has no Timestamp");
    }
    double timestamp = 0.0;
    if (!ParseDouble(record.Timestamp->Value, timestamp) || !std::isfinite(timestamp))
    {
      Fail(path, record.Timestamp->Line, "Timestamp of frame " + std::to_string(index) +
          " is not a finite number: '" + record.Timestamp->Value + "'");
    }
    sequence.Timestamps[index] = timestamp;
    for (const auto& name : names)
    {
      ToolPose& pose = sequence.Transforms[name][index];
      pose.Name = name;
      pose.Timestamp = timestamp;
      const auto status = record.Statuses.find(name);
      const auto matrix = record.Matrices.find(name);
      // PLUS leaves out the status of a tool it always saw; no matrix means
      // the tool was not in this frame.
      const bool statusOk = status == record.Statuses.end() || Trim(status->second.Value) == "OK";
      if (matrix != record.Matrices.end())
      {
        pose.Matrix = ParseMatrix(path, name + "Transform", matrix->second);
        pose.Valid = statusOk;
        if (pose.Valid)
        {
          CheckRigid(path, name + "Transform", matrix->second.Line, pose.Matrix);
        }
      }
      else
      {
        pose.Valid = false;
      }
    }
    if (!record.Others.empty())
    {
      for (const auto& other : record.Others)
      {
        auto& column = sequence.FrameFields[other.first];
        column.resize(frameCount);
        column[index] = other.second;
      }
    }
  }
  return sequence;
}

void WritePlusSequence(const PlusSequence& sequence, const std::string& path)
{
  const std::size_t frameCount = sequence.Timestamps.size();
  if (EndsWith(Lower(path), ".nrrd"))
  {
    throw std::invalid_argument(path + ": writing .igs.nrrd is not supported; write .igs.mha");
  }
  for (const auto& transform : sequence.Transforms)
  {
    if (transform.second.size() != frameCount)
    {
      throw std::invalid_argument("transform " + transform.first + " has " +
        std::to_string(transform.second.size()) + " poses but the sequence has " + std::to_string(frameCount) +
        " timestamps");
    }
    if (transform.first.empty() || transform.first.find_first_of(" \t\r\n=:") != std::string::npos)
    {
      throw std::invalid_argument("transform name '" + transform.first + "' is empty or has spaces, '=' or ':'");
    }
  }
  for (const auto& field : sequence.FrameFields)
  {
    if (field.second.size() != frameCount)
    {
      throw std::invalid_argument("frame field " + field.first + " has " + std::to_string(field.second.size()) +
        " values but the sequence has " + std::to_string(frameCount) + " timestamps");
    }
  }
  for (std::size_t i = 0; i < frameCount; ++i)
  {
    if (!std::isfinite(sequence.Timestamps[i]))
    {
      throw std::invalid_argument("timestamp of frame " + std::to_string(i) + " is not finite");
    }
  }
  const int digits = std::max<int>(4, static_cast<int>(std::to_string(frameCount > 0 ? frameCount - 1 : 0).size()));

  std::ostringstream out;
  // The fixed MetaImage fields in the order PLUS writes them; a tracking-only
  // sequence is a 0x0 image with one "list" axis of frames.
  out << "ObjectType = Image\n"
      << "NDims = 3\n"
      << "AnatomicalOrientation = RAI\n"
      << "BinaryData = True\n"
      << "BinaryDataByteOrderMSB = False\n"
      << "CenterOfRotation = 0 0 0\n"
      << "CompressedData = False\n"
      << "DimSize = 0 0 " << frameCount << "\n"
      << "Kinds = domain domain list\n"
      << "ElementNumberOfChannels = 1\n"
      << "ElementSpacing = 1 1 1\n"
      << "ElementType = MET_OTHER\n"
      << "Offset = 0 0 0\n"
      << "TransformMatrix = 1 0 0 0 1 0 0 0 1\n";
  static const char* const fixed[] = { "objecttype", "ndims", "anatomicalorientation", "binarydata",
    "binarydatabyteordermsb", "centerofrotation", "compresseddata", "dimsize", "kinds",
    "elementnumberofchannels", "elementspacing", "elementtype", "offset", "transformmatrix",
    "elementdatafile" };
  for (const auto& field : sequence.Header)
  {
    const std::string lowerKey = Lower(field.first);
    if (std::find(std::begin(fixed), std::end(fixed), lowerKey) != std::end(fixed) ||
      field.first.rfind("Seq_Frame", 0) == 0)
    {
      continue;
    }
    if (field.first.find_first_of("=\r\n") != std::string::npos ||
      field.second.find_first_of("\r\n") != std::string::npos)
    {
      throw std::invalid_argument("header field '" + field.first + "' has '=' or a line break");
    }
    out << field.first << " = " << field.second << "\n";
  }
  for (std::size_t i = 0; i < frameCount; ++i)
  {
    std::ostringstream prefixStream;
    prefixStream << "Seq_Frame" << std::setw(digits) << std::setfill('0') << i << "_";
    const std::string prefix = prefixStream.str();
    for (const auto& transform : sequence.Transforms)
    {
      const ToolPose& pose = transform.second[i];
      out << prefix << transform.first << "Transform =";
      for (int r = 0; r < 4; ++r)
      {
        for (int c = 0; c < 4; ++c)
        {
          const double value = pose.Matrix(r, c);
          if (!std::isfinite(value))
          {
            throw std::invalid_argument("transform " + transform.first + " of frame " + std::to_string(i) +
              " has a non-finite element");
          }
          out << " " << FormatNumber(value);
        }
      }
      out << "\n" << prefix << transform.first << "TransformStatus = " << (pose.Valid ? "OK" : "INVALID") << "\n";
    }
    for (const auto& field : sequence.FrameFields)
    {
      if (field.second[i].find_first_of("\r\n") != std::string::npos)
      {
        throw std::invalid_argument("frame field " + field.first + " has a line break");
      }
      if (!field.second[i].empty())
      {
        out << prefix << field.first << " = " << field.second[i] << "\n";
      }
    }
    out << prefix << "Timestamp = " << FormatNumber(sequence.Timestamps[i]) << "\n";
  }
  out << "ElementDataFile = LOCAL\n";

  const std::string temporary = path + ".tmp" + std::to_string(::getpid());
  {
    std::ofstream file(temporary, std::ios::binary | std::ios::trunc);
    if (!file)
    {
      throw std::runtime_error(path + ": cannot write (" + temporary + " cannot be created)");
    }
    const std::string text = out.str();
    file.write(text.data(), static_cast<std::streamsize>(text.size()));
    file.flush();
    if (!file)
    {
      file.close();
      std::remove(temporary.c_str());
      throw std::runtime_error(path + ": writing failed (disk full?)");
    }
  }
  if (std::rename(temporary.c_str(), path.c_str()) != 0)
  {
    const int error = errno;
    std::remove(temporary.c_str());
    throw std::runtime_error(path + ": cannot replace the file (" + std::string(std::strerror(error)) + ")");
  }
}
} // namespace tracking
} // namespace lapnav
