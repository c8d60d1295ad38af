#include "vtkMRMLTableStorageNode.h"

#include "vtkMRMLDelimitedTextHelpers.h"
#include "vtkMRMLTableNode.h"
#include "vtkMRMLXMLHelpers.h"

#include <vtkAbstractArray.h>
#include <vtkDataArray.h>
#include <vtkDoubleArray.h>
#include <vtkNew.h>
#include <vtkObjectFactory.h>
#include <vtkSmartPointer.h>
#include <vtkStringArray.h>
#include <vtkTable.h>
#include <vtkVariant.h>

#include <cmath>
#include <filesystem>
#include <limits>
#include <map>
#include <set>
#include <sstream>
#include <stdexcept>

namespace fs = std::filesystem;

vtkStandardNewMacro(vtkMRMLTableStorageNode);

namespace
{
const std::uintmax_t MaxFileBytes = std::uintmax_t(512) << 20;

[[noreturn]] void Fail(const std::string& what)
{
  throw std::runtime_error(what);
}

char DelimiterFor(const std::string& path)
{
  return vtkMRMLStorageNode::GetLowercaseExtension(path) == ".csv" ? ',' : '\t';
}

std::vector<mrmltext::Record> ReadRecords(const std::string& path)
{
  std::string text = mrmltext::ReadTextFile(path, MaxFileBytes);
  // Spreadsheet programs start UTF-8 CSV files with a byte order mark.
  if (text.compare(0, 3, "\xEF\xBB\xBF") == 0)
  {
    text.erase(0, 3);
  }
  return mrmltext::SplitRecords(text, DelimiterFor(path));
}

std::string Shorten(const std::string& s)
{
  return s.size() > 40 ? s.substr(0, 40) + "..." : s;
}

// Slicer's vtkMRMLTableNode value type names; all numeric ones are read as double.
bool IsNumericTypeName(const std::string& type)
{
  static const std::set<std::string> numeric = { "double", "float", "int", "unsignedint", "short", "unsignedshort",
    "long", "unsignedlong", "longlong", "unsignedlonglong", "char", "signedchar", "unsignedchar", "bit", "idtype" };
  return numeric.count(type) > 0;
}

// Column name -> type name, from the schema file beside the table (if any).
std::map<std::string, std::string> ReadSchema(const std::string& schemaPath)
{
  std::map<std::string, std::string> types;
  std::error_code ec;
  if (!fs::exists(schemaPath, ec))
  {
    return types;
  }
  std::string where = "schema file '" + fs::path(schemaPath).filename().string() + "': ";
  std::vector<mrmltext::Record> records;
  try
  {
    records = ReadRecords(schemaPath);
  }
  catch (const std::exception& e)
  {
    Fail(where + e.what());
  }
  if (records.empty())
  {
    Fail(where + "empty");
  }
  const auto& header = records[0].Fields;
  int nameColumn = -1;
  int typeColumn = -1;
  for (size_t i = 0; i < header.size(); ++i)
  {
    if (header[i] == "columnName")
    {
      nameColumn = static_cast<int>(i);
    }
    else if (header[i] == "type")
    {
      typeColumn = static_cast<int>(i);
    }
  }
  if (nameColumn < 0)
  {
    Fail(where + "no 'columnName' column");
  }
  for (size_t r = 1; r < records.size(); ++r)
  {
    const auto& f = records[r].Fields;
    if (f.size() != header.size())
    {
      Fail(where + "line " + std::to_string(records[r].Line) + ": " + std::to_string(f.size()) +
        " fields, but the header has " + std::to_string(header.size()));
    }
    types[f[static_cast<size_t>(nameColumn)]] = typeColumn >= 0 ? f[static_cast<size_t>(typeColumn)] : "";
  }
  return types;
}

bool LooksNumeric(const std::vector<mrmltext::Record>& records, size_t column)
{
  bool any = false;
  for (size_t r = 1; r < records.size(); ++r)
  {
    const std::string& cell = records[r].Fields[column];
    bool quoted = records[r].Quoted[column];
    if (mrmltext::Trim(cell).empty())
    {
      continue; // empty cells (quoted or not) say nothing about the type
    }
    double v;
    if (quoted || mrmltext::ParseDouble(cell, v) == mrmltext::NumberStatus::NotANumber)
    {
      return false;
    }
    any = true;
  }
  return any;
}
} // namespace

vtkMRMLNode* vtkMRMLTableStorageNode::CreateNodeInstance()
{
  return vtkMRMLTableStorageNode::New();
}

bool vtkMRMLTableStorageNode::CanReadInReferenceNode(vtkMRMLNode* node)
{
  return node && node->IsA("vtkMRMLTableNode");
}

std::vector<std::string> vtkMRMLTableStorageNode::GetSupportedReadFileExtensions() const
{
  return { ".tsv", ".csv", ".txt" };
}

std::vector<std::string> vtkMRMLTableStorageNode::GetSupportedWriteFileExtensions() const
{
  return { ".tsv", ".csv", ".txt" };
}

std::string vtkMRMLTableStorageNode::GetSchemaFileName(const std::string& tablePath)
{
  std::string ext = fs::path(tablePath).extension().string();
  return tablePath.substr(0, tablePath.size() - ext.size()) + ".schema" + ext;
}

bool vtkMRMLTableStorageNode::ReadDataInternal(vtkMRMLNode* refNode, const std::string& path)
{
  auto* node = vtkMRMLTableNode::SafeDownCast(refNode);
  std::vector<mrmltext::Record> records = ReadRecords(path);
  if (records.empty())
  {
    Fail("the file is empty: no header line naming the columns");
  }
  const std::vector<std::string>& names = records[0].Fields;
  std::set<std::string> seen;
  for (size_t c = 0; c < names.size(); ++c)
  {
    if (names[c].empty())
    {
      Fail("line " + std::to_string(records[0].Line) + ": column " + std::to_string(c + 1) + " has no name");
    }
    if (!seen.insert(names[c]).second)
    {
      Fail("line " + std::to_string(records[0].Line) + ": column name '" + Shorten(names[c]) + "' is used twice");
    }
  }
  for (size_t r = 1; r < records.size(); ++r)
  {
    if (records[r].Fields.size() != names.size())
    {
      Fail("line " + std::to_string(records[r].Line) + ": " + std::to_string(records[r].Fields.size()) +
        " fields, but the header has " + std::to_string(names.size()));
    }
  }
  std::map<std::string, std::string> schema = ReadSchema(GetSchemaFileName(path));

  const vtkIdType rows = static_cast<vtkIdType>(records.size() - 1);
  vtkNew<vtkTable> table;
  for (size_t c = 0; c < names.size(); ++c)
  {
    auto typeIt = schema.find(names[c]);
    bool typed = typeIt != schema.end() && !typeIt->second.empty();
    bool numeric = typed ? IsNumericTypeName(typeIt->second) : LooksNumeric(records, c);
    if (numeric)
    {
      vtkNew<vtkDoubleArray> column;
      column->SetName(names[c].c_str());
      column->SetNumberOfValues(rows);
      for (vtkIdType r = 0; r < rows; ++r)
      {
        const mrmltext::Record& rec = records[static_cast<size_t>(r + 1)];
        const std::string& cell = rec.Fields[c];
        double v = std::numeric_limits<double>::quiet_NaN();
        if (!mrmltext::Trim(cell).empty() && mrmltext::ParseDouble(cell, v) == mrmltext::NumberStatus::NotANumber)
        {
          Fail("line " + std::to_string(rec.Line) + ", column '" + Shorten(names[c]) + "': '" + Shorten(cell) +
            "' is not a number (the schema says " + (typed ? typeIt->second : std::string("?")) + ")");
        }
        column->SetValue(r, v);
      }
      table->AddColumn(column);
    }
    else
    {
      vtkNew<vtkStringArray> column;
      column->SetName(names[c].c_str());
      column->SetNumberOfValues(rows);
      for (vtkIdType r = 0; r < rows; ++r)
      {
        column->SetValue(r, records[static_cast<size_t>(r + 1)].Fields[c]);
      }
      table->AddColumn(column);
    }
  }
  node->SetAndObserveTable(table);
  return true;
}

bool vtkMRMLTableStorageNode::WriteDataInternal(vtkMRMLNode* refNode, const std::string& path)
{
  auto* node = vtkMRMLTableNode::SafeDownCast(refNode);
  vtkTable* table = node->GetTable();
  const char delimiter = DelimiterFor(path);
  const bool csv = delimiter == ',';
  const int columns = static_cast<int>(table->GetNumberOfColumns());
  const vtkIdType rows = table->GetNumberOfRows();
  for (int c = 0; c < columns; ++c)
  {
    vtkAbstractArray* a = table->GetColumn(c);
    if (a->GetNumberOfComponents() != 1)
    {
      Fail("column '" + node->GetColumnName(c) + "' has " + std::to_string(a->GetNumberOfComponents()) +
        " components; only single-component columns can be written");
    }
    if (a->GetNumberOfTuples() != rows)
    {
      Fail("column '" + node->GetColumnName(c) + "' has " + std::to_string(a->GetNumberOfTuples()) +
        " values, but the table has " + std::to_string(rows) + " rows");
    }
  }
  std::ostringstream out;
  for (int c = 0; c < columns; ++c)
  {
    out << (c ? std::string(1, delimiter) : "") << mrmltext::QuoteField(node->GetColumnName(c), delimiter, false);
  }
  out << "\n";
  for (vtkIdType r = 0; r < rows; ++r)
  {
    for (int c = 0; c < columns; ++c)
    {
      vtkAbstractArray* a = table->GetColumn(c);
      std::string cell;
      if (auto* data = vtkDataArray::SafeDownCast(a))
      {
        double v = data->GetComponent(r, 0);
        cell = std::isnan(v) ? std::string() : mrmlxml::FormatDouble(v);
        // A lone empty cell would be a blank line, which readers skip.
        if (cell.empty() && columns == 1)
        {
          cell = "\"\"";
        }
      }
      else
      {
        std::string value = vtkStringArray::SafeDownCast(a) ? vtkStringArray::SafeDownCast(a)->GetValue(r)
                                                              : a->GetVariantValue(r).ToString();
        // Slicer quotes every text cell of a .csv; that also keeps the type.
        cell = mrmltext::QuoteField(value, delimiter, csv || (value.empty() && columns == 1));
      }
      out << (c ? std::string(1, delimiter) : "") << cell;
    }
    out << "\n";
  }
  mrmltext::WriteTextFile(path, out.str());
  return true;
}

void vtkMRMLTableStorageNode::PrintSelf(ostream& os, vtkIndent indent)
{
  this->Superclass::PrintSelf(os, indent);
}
