#include "vtkMRMLTableNode.h"

#include "vtkMRMLDelimitedTextHelpers.h"
#include "vtkMRMLXMLHelpers.h"

#include <vtkAbstractArray.h>
#include <vtkCallbackCommand.h>
#include <vtkCommand.h>
#include <vtkDataArray.h>
#include <vtkDoubleArray.h>
#include <vtkNew.h>
#include <vtkObjectFactory.h>
#include <vtkStringArray.h>
#include <vtkTable.h>
#include <vtkVariant.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>

vtkStandardNewMacro(vtkMRMLTableNode);

namespace
{
// Cells added to a numeric column are NaN ("no value"), never a made-up 0.
void FillNewCells(vtkAbstractArray* column, vtkIdType from)
{
  if (auto* data = vtkDataArray::SafeDownCast(column))
  {
    for (vtkIdType i = from; i < data->GetNumberOfTuples(); ++i)
    {
      data->SetComponent(i, 0, std::numeric_limits<double>::quiet_NaN());
    }
  }
  else if (auto* strings = vtkStringArray::SafeDownCast(column))
  {
    for (vtkIdType i = from; i < strings->GetNumberOfValues(); ++i)
    {
      strings->SetValue(i, "");
    }
  }
}
} // namespace

vtkMRMLTableNode::vtkMRMLTableNode()
{
  this->TableCallback = vtkCallbackCommand::New();
  this->TableCallback->SetClientData(this);
  this->TableCallback->SetCallback(&vtkMRMLTableNode::OnTableModified);
  this->SetAndObserveTable(nullptr);
}

vtkMRMLTableNode::~vtkMRMLTableNode()
{
  if (this->Table)
  {
    this->Table->RemoveObserver(this->TableObserverTag);
  }
  this->TableCallback->Delete();
}

vtkMRMLNode* vtkMRMLTableNode::CreateNodeInstance()
{
  return vtkMRMLTableNode::New();
}

void vtkMRMLTableNode::OnTableModified(vtkObject*, unsigned long, void* clientData, void*)
{
  static_cast<vtkMRMLTableNode*>(clientData)->Modified();
}

void vtkMRMLTableNode::SetAndObserveTable(vtkTable* table)
{
  vtkSmartPointer<vtkTable> newTable = table ? vtkSmartPointer<vtkTable>(table) : vtkSmartPointer<vtkTable>::New();
  if (newTable == this->Table)
  {
    return;
  }
  if (this->Table)
  {
    this->Table->RemoveObserver(this->TableObserverTag);
  }
  this->Table = newTable;
  this->TableObserverTag = this->Table->AddObserver(vtkCommand::ModifiedEvent, this->TableCallback);
  this->Modified();
}

vtkTable* vtkMRMLTableNode::GetTable() const
{
  return this->Table;
}

bool vtkMRMLTableNode::HasDataToStore() const
{
  return this->Table->GetNumberOfColumns() > 0;
}

vtkIdType vtkMRMLTableNode::GetNumberOfRows() const
{
  return this->Table->GetNumberOfRows();
}

int vtkMRMLTableNode::GetNumberOfColumns() const
{
  return static_cast<int>(this->Table->GetNumberOfColumns());
}

vtkAbstractArray* vtkMRMLTableNode::AddColumn(vtkAbstractArray* column)
{
  vtkSmartPointer<vtkAbstractArray> added = column;
  if (!added)
  {
    added = vtkSmartPointer<vtkStringArray>::New();
  }
  if (added->GetNumberOfComponents() != 1)
  {
    vtkErrorMacro("AddColumn: only single-component columns are supported (got " << added->GetNumberOfComponents()
                                                                                 << ")");
    return nullptr;
  }
  vtkIdType rows = this->GetNumberOfColumns() > 0 ? this->GetNumberOfRows() : added->GetNumberOfTuples();
  vtkIdType had = added->GetNumberOfTuples();
  if (had != rows)
  {
    added->Resize(rows);
    added->SetNumberOfTuples(rows);
    FillNewCells(added, std::min(had, rows));
  }
  this->Table->AddColumn(added);
  this->Table->Modified();
  return added;
}

vtkAbstractArray* vtkMRMLTableNode::AddColumn(const std::string& name, bool numeric)
{
  vtkSmartPointer<vtkAbstractArray> column;
  if (numeric)
  {
    column = vtkSmartPointer<vtkDoubleArray>::New();
  }
  else
  {
    column = vtkSmartPointer<vtkStringArray>::New();
  }
  column->SetName(name.c_str());
  return this->AddColumn(column);
}

bool vtkMRMLTableNode::RemoveColumn(int column)
{
  if (column < 0 || column >= this->GetNumberOfColumns())
  {
    return false;
  }
  this->Table->RemoveColumn(column);
  this->Table->Modified();
  return true;
}

vtkIdType vtkMRMLTableNode::AddEmptyRow()
{
  vtkIdType row = this->GetNumberOfRows();
  for (int c = 0; c < this->GetNumberOfColumns(); ++c)
  {
    vtkAbstractArray* column = this->Table->GetColumn(c);
    column->Resize(row + 1);
    column->SetNumberOfTuples(row + 1);
    FillNewCells(column, row);
  }
  this->Table->Modified();
  return row;
}

int vtkMRMLTableNode::GetColumnIndex(const std::string& name) const
{
  for (int c = 0; c < this->GetNumberOfColumns(); ++c)
  {
    const char* n = this->Table->GetColumn(c)->GetName();
    if (n && name == n)
    {
      return c;
    }
  }
  return -1;
}

std::string vtkMRMLTableNode::GetColumnName(int column) const
{
  if (column < 0 || column >= this->GetNumberOfColumns())
  {
    return "";
  }
  const char* n = this->Table->GetColumn(column)->GetName();
  return n ? n : "";
}

std::string vtkMRMLTableNode::GetCellText(vtkIdType row, int column) const
{
  if (column < 0 || column >= this->GetNumberOfColumns() || row < 0 || row >= this->GetNumberOfRows())
  {
    return "";
  }
  vtkAbstractArray* a = this->Table->GetColumn(column);
  if (auto* data = vtkDataArray::SafeDownCast(a))
  {
    double v = data->GetComponent(row, 0);
    return std::isnan(v) ? std::string() : mrmlxml::FormatDouble(v);
  }
  if (auto* strings = vtkStringArray::SafeDownCast(a))
  {
    return strings->GetValue(row);
  }
  return a->GetVariantValue(row).ToString();
}

bool vtkMRMLTableNode::SetCellText(vtkIdType row, int column, const std::string& text)
{
  if (column < 0 || column >= this->GetNumberOfColumns() || row < 0 || row >= this->GetNumberOfRows())
  {
    return false;
  }
  vtkAbstractArray* a = this->Table->GetColumn(column);
  if (auto* data = vtkDataArray::SafeDownCast(a))
  {
    double v = std::numeric_limits<double>::quiet_NaN();
    if (!mrmltext::Trim(text).empty() && mrmltext::ParseDouble(text, v) != mrmltext::NumberStatus::Ok)
    {
      return false;
    }
    data->SetComponent(row, 0, v);
  }
  else if (auto* strings = vtkStringArray::SafeDownCast(a))
  {
    strings->SetValue(row, text);
  }
  else
  {
    a->SetVariantValue(row, vtkVariant(text));
  }
  a->Modified();
  this->Table->Modified();
  return true;
}

void vtkMRMLTableNode::ReadXMLAttributes(const char** atts)
{
  int wasModifying = this->StartModify();
  this->Superclass::ReadXMLAttributes(atts);
  for (const char** a = atts; a && a[0] && a[1]; a += 2)
  {
    if (!std::strcmp(a[0], "locked"))
    {
      this->SetLocked(mrmlxml::ParseBool(a[0], a[1]));
    }
    else if (!std::strcmp(a[0], "useColumnNameAsColumnHeader"))
    {
      this->SetUseColumnNameAsColumnHeader(mrmlxml::ParseBool(a[0], a[1]));
    }
    else if (!std::strcmp(a[0], "useFirstColumnAsRowHeader"))
    {
      this->SetUseFirstColumnAsRowHeader(mrmlxml::ParseBool(a[0], a[1]));
    }
  }
  this->EndModify(wasModifying);
}

void vtkMRMLTableNode::WriteXML(ostream& of, int indent)
{
  this->Superclass::WriteXML(of, indent);
  mrmlxml::WriteAttribute(of, indent, "locked", mrmlxml::FormatBool(this->Locked));
  mrmlxml::WriteAttribute(of, indent, "useColumnNameAsColumnHeader", mrmlxml::FormatBool(this->UseColumnNameAsColumnHeader));
  mrmlxml::WriteAttribute(of, indent, "useFirstColumnAsRowHeader", mrmlxml::FormatBool(this->UseFirstColumnAsRowHeader));
}

void vtkMRMLTableNode::Copy(vtkMRMLNode* node)
{
  int wasModifying = this->StartModify();
  this->Superclass::Copy(node);
  if (auto* other = vtkMRMLTableNode::SafeDownCast(node))
  {
    vtkNew<vtkTable> copy;
    copy->DeepCopy(other->Table);
    this->SetAndObserveTable(copy);
    this->SetLocked(other->Locked);
    this->SetUseColumnNameAsColumnHeader(other->UseColumnNameAsColumnHeader);
    this->SetUseFirstColumnAsRowHeader(other->UseFirstColumnAsRowHeader);
  }
  this->EndModify(wasModifying);
}

std::string vtkMRMLTableNode::GetContentSummary()
{
  return std::to_string(this->GetNumberOfRows()) + " rows x " + std::to_string(this->GetNumberOfColumns()) + " columns";
}

void vtkMRMLTableNode::PrintSelf(ostream& os, vtkIndent indent)
{
  this->Superclass::PrintSelf(os, indent);
  os << indent << "Columns: " << this->GetNumberOfColumns() << "\n";
  os << indent << "Rows: " << this->GetNumberOfRows() << "\n";
  for (int c = 0; c < this->GetNumberOfColumns(); ++c)
  {
    vtkAbstractArray* a = this->Table->GetColumn(c);
    os << indent.GetNextIndent() << this->GetColumnName(c) << " (" << a->GetDataTypeAsString() << ")\n";
  }
  os << indent << "Locked: " << this->Locked << "\n";
  os << indent << "UseColumnNameAsColumnHeader: " << this->UseColumnNameAsColumnHeader << "\n";
  os << indent << "UseFirstColumnAsRowHeader: " << this->UseFirstColumnAsRowHeader << "\n";
}
