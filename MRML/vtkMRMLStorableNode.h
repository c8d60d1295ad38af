// vtkMRMLStorableNode: a node whose data lives in files, read and written by
// a storage node referenced under the role "storage" (as in Slicer).
#ifndef vtkMRMLStorableNode_h
#define vtkMRMLStorableNode_h

#include "vtkMRMLNode.h"

class vtkMRMLStorageNode;

class vtkMRMLStorableNode : public vtkMRMLNode
{
public:
  vtkTypeMacro(vtkMRMLStorableNode, vtkMRMLNode);
  void PrintSelf(ostream& os, vtkIndent indent) override;

  static const char* StorageReferenceRole() { return "storage"; }

  vtkMRMLStorageNode* GetStorageNode() const;
  void SetAndObserveStorageNodeID(const std::string& id);

  /// The storage node class that saves this node by default, or "" when the
  /// node has no data of its own to store.
  virtual std::string GetDefaultStorageNodeClassName() const { return ""; }
  /// A new storage node of the default class (the caller owns it), or nullptr.
  virtual vtkMRMLStorageNode* CreateDefaultStorageNode();
  /// False for nodes that are empty and need no file.
  virtual bool HasDataToStore() const { return !this->GetDefaultStorageNodeClassName().empty(); }

protected:
  vtkMRMLStorableNode() = default;
  ~vtkMRMLStorableNode() override = default;
};

#endif
