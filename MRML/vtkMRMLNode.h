// vtkMRMLNode: the base of every scene node, after 3D Slicer's class of the
// same name (Libs/MRML/Core/vtkMRMLNode.h): an ID unique in its scene, a name,
// string attributes, references to other nodes by role, and XML read/write of
// its own state as attributes of one element in a `.mrml` scene file.
#ifndef vtkMRMLNode_h
#define vtkMRMLNode_h

#include <vtkObject.h>
#include <vtkWeakPointer.h>

#include <map>
#include <string>
#include <vector>

class vtkMRMLScene;
class vtkCallbackCommand;

class vtkMRMLNode : public vtkObject
{
public:
  vtkTypeMacro(vtkMRMLNode, vtkObject);
  void PrintSelf(ostream& os, vtkIndent indent) override;

  /// Events a node fires besides vtkCommand::ModifiedEvent (values as in Slicer).
  enum
  {
    HierarchyModifiedEvent = 16000,
    IDChangedEvent = 16001,
    ReferenceAddedEvent = 16002,
    ReferenceModifiedEvent = 16003,
    ReferenceRemovedEvent = 16004,
    ReferencedNodeModifiedEvent = 16005,
  };

  /// A new, empty node of the same class (used by the scene's class registry).
  virtual vtkMRMLNode* CreateNodeInstance() = 0;
  /// The XML element name in a `.mrml` file ("Model", "LinearTransform", ...).
  virtual const char* GetNodeTagName() = 0;

  /// Reads this node's attributes from name/value pairs (null terminated, as
  /// expat gives them). Throws std::runtime_error naming the attribute on a
  /// malformed value; the node is then left in an unspecified but valid state.
  virtual void ReadXMLAttributes(const char** atts);
  /// Writes ` name="value"` pairs for this node's state.
  virtual void WriteXML(ostream& of, int indent);

  /// One line on the node's content for listings ("8905 points", "122x101x112
  /// voxels"); empty when there is nothing to say beyond class and name.
  virtual std::string GetContentSummary() { return std::string(); }

  /// Copies the node's state (not its ID or scene) from another node of the
  /// same class; data (poly data, images) are deep copied.
  virtual void Copy(vtkMRMLNode* node);

  /// Called by the scene once all nodes of a loaded file exist, so that a node
  /// can observe what it references.
  virtual void UpdateScene(vtkMRMLScene* scene);
  /// Called when a referenced node was removed from the scene.
  virtual void OnNodeReferenceRemoved(const std::string& role, const std::string& id);

  const char* GetID() const { return this->ID.c_str(); }
  /// The scene sets IDs; SetID on a node in a scene fires IDChangedEvent.
  void SetID(const std::string& id);

  vtkGetStringMacro(Name);
  vtkSetStringMacro(Name);
  vtkGetStringMacro(Description);
  vtkSetStringMacro(Description);
  vtkGetMacro(HideFromEditors, bool);
  vtkSetMacro(HideFromEditors, bool);
  vtkBooleanMacro(HideFromEditors, bool);
  vtkGetMacro(Selectable, bool);
  vtkSetMacro(Selectable, bool);

  /// Free-form string attributes (Slicer writes them as `attributes="k:v;..."`).
  void SetAttribute(const std::string& name, const std::string& value);
  void RemoveAttribute(const std::string& name);
  /// nullptr when the attribute is not set.
  const char* GetAttribute(const std::string& name) const;
  std::vector<std::string> GetAttributeNames() const;

  // Node references by role ("transform", "display", "storage",
  // "spatialRegistrationMoving", ...). A role holds an ordered list of IDs.
  void SetNodeReferenceID(const std::string& role, const std::string& id);
  void AddNodeReferenceID(const std::string& role, const std::string& id);
  void RemoveNodeReferenceIDs(const std::string& role);
  void RemoveNodeReferenceID(const std::string& role, const std::string& id);
  int GetNumberOfNodeReferences(const std::string& role) const;
  /// The n-th ID for a role, or nullptr.
  const char* GetNodeReferenceID(const std::string& role, int n = 0) const;
  /// The n-th referenced node looked up in this node's scene, or nullptr.
  vtkMRMLNode* GetNodeReference(const std::string& role, int n = 0) const;
  std::vector<std::string> GetNodeReferenceRoles() const;
  bool HasNodeReferenceTo(const std::string& id) const;
  /// Replaces every reference to oldID (used when a scene import renames IDs).
  void UpdateReferenceID(const std::string& oldID, const std::string& newID);

  vtkMRMLScene* GetScene() const { return this->Scene; }
  /// Called by vtkMRMLScene::AddNode / RemoveNode.
  virtual void SetScene(vtkMRMLScene* scene);

  /// Batches modifications: events are held until the outermost EndModify.
  int StartModify();
  void EndModify(int previousState);
  void Modified() override;

protected:
  vtkMRMLNode();
  ~vtkMRMLNode() override;
  vtkMRMLNode(const vtkMRMLNode&) = delete;
  void operator=(const vtkMRMLNode&) = delete;

  /// Roles whose referenced node's ModifiedEvent this node follows; the node
  /// then fires `eventToInvoke` (for example TransformModifiedEvent).
  void ObserveReferenceRole(const std::string& role, unsigned long eventToInvoke);
  void UpdateReferenceObservers();
  static void ReferencedNodeCallback(vtkObject* caller, unsigned long event, void* clientData, void* callData);
  virtual void OnReferencedNodeModified(const std::string& role, vtkMRMLNode* node);

  std::string ID;
  char* Name = nullptr;
  char* Description = nullptr;
  bool HideFromEditors = false;
  bool Selectable = true;
  std::map<std::string, std::string> Attributes;
  std::map<std::string, std::vector<std::string>> References;
  vtkMRMLScene* Scene = nullptr; // not owned: the scene owns its nodes

private:
  int DisableModified = 0;
  bool ModifiedWhileDisabled = false;
  std::map<std::string, unsigned long> ObservedRoles;
  struct Observation
  {
    std::string Role;
    vtkWeakPointer<vtkMRMLNode> Node;
    unsigned long Tag;
  };
  std::vector<Observation> Observations;
  vtkCallbackCommand* ReferenceCallback = nullptr;
};

#endif
