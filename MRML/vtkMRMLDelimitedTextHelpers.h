// Reading of the small text formats the markups and table storage nodes use:
// whole-file reads with a size limit, comma/tab separated fields with
// Slicer's quoting (a field that starts with '"' is quoted, "" inside it is
// one quote; RFC 4180 for CSV), and strict number parsing. Every function
// reports a problem by throwing std::runtime_error with what was wrong.
#ifndef vtkMRMLDelimitedTextHelpers_h
#define vtkMRMLDelimitedTextHelpers_h

#include <cstdint>
#include <string>
#include <vector>

namespace mrmltext
{
/// The whole file; throws when it is missing, not a regular file, unreadable,
/// or larger than `maxBytes` (so a hostile file never causes a huge allocation).
std::string ReadTextFile(const std::string& path, std::uintmax_t maxBytes);
/// Writes `content` to `path`; throws when the file cannot be written completely.
void WriteTextFile(const std::string& path, const std::string& content);

/// One record of a delimited file: its fields and whether each was quoted.
struct Record
{
  long Line = 0; // 1-based line where the record starts
  std::vector<std::string> Fields;
  std::vector<bool> Quoted;
};

/// Splits one line (no line break inside quotes, as Slicer's .fcsv reader).
Record SplitLine(const std::string& line, char delimiter, long lineNumber);
/// Splits a whole file into records; quoted fields may span lines (RFC 4180).
/// Blank lines are skipped. Throws naming the line of an unclosed quote.
std::vector<Record> SplitRecords(const std::string& text, char delimiter);

/// Quotes `value` when it holds the delimiter, a quote, a line break, or when
/// `always` is set; inner quotes are doubled.
std::string QuoteField(const std::string& value, char delimiter, bool always);

enum class NumberStatus
{
  Ok,
  NotANumber,
  NotFinite
};
/// Parses the whole of `text` (surrounding blanks allowed) as a double,
/// independently of the C locale. NotFinite (NaN, infinity, overflow) still
/// sets `value` to what was read.
NumberStatus ParseDouble(const std::string& text, double& value);
/// Parses the whole of `text` (surrounding blanks allowed) as an integer.
bool ParseInteger(const std::string& text, long long& value);
std::string Trim(const std::string& text);
} // namespace mrmltext

#endif
