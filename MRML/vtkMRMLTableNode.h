// vtkMRMLTableNode: a table of named, typed columns (a vtkTable), after 3D
// Slicer's class of the same name (Libs/MRML/Core/vtkMRMLTableNode.h): TRE per
// target, task completion times, registration results. Saved as `.tsv` or
// `.csv` by vtkMRMLTableStorageNode. Numeric columns are vtkDoubleArray,
// text columns vtkStringArray.
#ifndef vtkMRMLTableNode_h
#define vtkMRMLTableNode_h

#include "vtkMRMLStorableNode.h"

#include <vtkSmartPointer.h>

#include <string>

class vtkAbstractArray;
class vtkCallbackCommand;
class vtkTable;

class vtkMRMLTableNode : public vtkMRMLStorableNode
{
public:
  static vtkMRMLTableNode* New();
  vtkTypeMacro(vtkMRMLTableNode, vtkMRMLStorableNode);
  void PrintSelf(ostream& os, vtkIndent indent) override;

  vtkMRMLNode* CreateNodeInstance() override;
  const char* GetNodeTagName() override { return "Table"; }
  void ReadXMLAttributes(const char** atts) override;
  void WriteXML(ostream& of, int indent) override;
  /// Deep copies the table.
  void Copy(vtkMRMLNode* node) override;
  /// "5 rows x 4 columns".
  std::string GetContentSummary() override;

  std::string GetDefaultStorageNodeClassName() const override { return "vtkMRMLTableStorageNode"; }
  /// A table with no columns needs no file.
  bool HasDataToStore() const override;

  /// Never nullptr. Changing the table through vtkTable calls that modify it
  /// fires this node's ModifiedEvent.
  vtkTable* GetTable() const;
  /// Observes `table` (not copied); nullptr stands for a new empty table.
  void SetAndObserveTable(vtkTable* table);

  vtkIdType GetNumberOfRows() const;
  int GetNumberOfColumns() const;
  /// Appends a column, resized to the number of rows (new cells empty / NaN).
  /// nullptr adds an unnamed string column. Returns the column, or nullptr if
  /// it has more than one component.
  vtkAbstractArray* AddColumn(vtkAbstractArray* column = nullptr);
  /// Appends a named numeric (vtkDoubleArray) or text (vtkStringArray) column.
  vtkAbstractArray* AddColumn(const std::string& name, bool numeric);
  bool RemoveColumn(int column);
  /// Appends a row of empty strings and NaNs; returns its index.
  vtkIdType AddEmptyRow();
  /// -1 when no column has that name.
  int GetColumnIndex(const std::string& name) const;
  std::string GetColumnName(int column) const;
  /// Numbers in full precision; "" out of range.
  std::string GetCellText(vtkIdType row, int column) const;
  /// Numeric cells must receive a number (or "" for NaN); false otherwise.
  bool SetCellText(vtkIdType row, int column, const std::string& text);

  // Slicer's table view properties (kept so that scenes move between the two).
  vtkGetMacro(Locked, bool);
  vtkSetMacro(Locked, bool);
  vtkGetMacro(UseColumnNameAsColumnHeader, bool);
  vtkSetMacro(UseColumnNameAsColumnHeader, bool);
  vtkGetMacro(UseFirstColumnAsRowHeader, bool);
  vtkSetMacro(UseFirstColumnAsRowHeader, bool);

protected:
  vtkMRMLTableNode();
  ~vtkMRMLTableNode() override;
  vtkMRMLTableNode(const vtkMRMLTableNode&) = delete;
  void operator=(const vtkMRMLTableNode&) = delete;

  static void OnTableModified(vtkObject* caller, unsigned long event, void* clientData, void* callData);

  vtkSmartPointer<vtkTable> Table;
  vtkCallbackCommand* TableCallback = nullptr;
  unsigned long TableObserverTag = 0;
  bool Locked = false;
  bool UseColumnNameAsColumnHeader = true;
  bool UseFirstColumnAsRowHeader = false;
};

#endif
