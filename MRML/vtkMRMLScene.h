// vtkMRMLScene: the container of all nodes, after 3D Slicer's
// (Libs/MRML/Core/vtkMRMLScene.h). It owns its nodes, gives them unique IDs,
// fires NodeAdded/NodeRemoved events, creates nodes by class or XML tag, and
// reads and writes `.mrml` XML scene files with their data files beside them.
//
// Loading never half-happens: a file is parsed into a scratch scene and only
// moved into this one when every node and data file has been read. Saving
// stages every file under a temporary name and commits them through a
// journal (vtkMRMLAtomicFileSet), so a failed or interrupted save leaves the
// previous scene on disk intact.
#ifndef vtkMRMLScene_h
#define vtkMRMLScene_h

#include <vtkObject.h>
#include <vtkSmartPointer.h>

#include <map>
#include <string>
#include <vector>

class vtkMRMLNode;

class vtkMRMLScene : public vtkObject
{
public:
  static vtkMRMLScene* New();
  vtkTypeMacro(vtkMRMLScene, vtkObject);
  void PrintSelf(ostream& os, vtkIndent indent) override;

  /// Scene events (call data: the node for node events).
  enum
  {
    NodeAboutToBeAddedEvent = 0x2000,
    NodeAddedEvent,
    NodeAboutToBeRemovedEvent,
    NodeRemovedEvent,
    StartCloseEvent,
    EndCloseEvent,
    StartImportEvent,
    EndImportEvent,
    StartSaveEvent,
    EndSaveEvent,
  };

  // --- node class registry (shared by all scenes) ---
  /// Registers a node class by a prototype instance; its class name and tag
  /// become known for creation. Replaces an earlier class with the same tag.
  static void RegisterNodeClass(vtkMRMLNode* prototype);
  /// A new node of `className` (caller owns it), or nullptr if unknown.
  static vtkMRMLNode* CreateNodeByClassStatic(const std::string& className);
  /// The class name registered for an XML tag, or "".
  static std::string GetClassNameByTag(const std::string& tag);
  static std::vector<std::string> GetRegisteredNodeClassNames();
  vtkMRMLNode* CreateNodeByClass(const std::string& className) { return CreateNodeByClassStatic(className); }

  // --- nodes ---
  /// Adds the node (the scene keeps a reference), giving it a unique ID when it
  /// has none or its ID is taken. Returns the node.
  vtkMRMLNode* AddNode(vtkMRMLNode* node);
  /// Creates a node by class name, names it and adds it; nullptr if unknown.
  vtkMRMLNode* AddNewNodeByClass(const std::string& className, const std::string& name = std::string());
  /// Removes the node and every reference other nodes hold to it.
  void RemoveNode(vtkMRMLNode* node);
  /// Removes every node.
  void Clear();

  vtkMRMLNode* GetNodeByID(const std::string& id) const;
  std::vector<vtkMRMLNode*> GetNodesByName(const std::string& name) const;
  vtkMRMLNode* GetFirstNodeByName(const std::string& name) const;
  /// Nodes that are of `className` or derive from it, in the order added.
  std::vector<vtkMRMLNode*> GetNodesByClass(const std::string& className) const;
  vtkMRMLNode* GetFirstNodeByClass(const std::string& className) const;
  int GetNumberOfNodes() const { return static_cast<int>(this->Nodes.size()); }
  vtkMRMLNode* GetNthNode(int n) const;
  bool IsNodePresent(vtkMRMLNode* node) const;
  /// `base`, or `base_1`, `base_2`... whichever no node is named yet.
  std::string GenerateUniqueName(const std::string& base) const;

  // --- files ---
  /// The scene file last loaded or saved.
  const std::string& GetURL() const { return this->URL; }
  void SetURL(const std::string& url);
  /// The folder against which relative data file names resolve.
  const std::string& GetRootDirectory() const { return this->RootDirectory; }
  void SetRootDirectory(const std::string& dir) { this->RootDirectory = dir; }

  /// Replaces the scene's content by the scene file (`.mrml`, or a `.mrb`
  /// bundle). On failure the scene is unchanged and GetErrorMessage() names
  /// the file, the line and what was wrong.
  bool Connect(const std::string& fileName);
  /// Adds the scene file's nodes to this scene (IDs renamed on conflict).
  bool Import(const std::string& fileName);
  /// Saves the scene to `fileName` (`.mrml` with data files in the same
  /// folder, or a `.mrb` bundle). Every storable node with data gets a file
  /// named after the node unless it has one. On failure nothing on disk has
  /// changed and GetErrorMessage() says why.
  bool Commit(const std::string& fileName);
  /// The scene as `.mrml` XML text, data file names relative to `rootDirectory`.
  std::string WriteToXMLString(const std::string& rootDirectory = std::string());

  const std::string& GetErrorMessage() const { return this->ErrorMessage; }
  /// What the last Connect/Import skipped (Slicer node types LapNav does not use).
  const std::vector<std::string>& GetLoadWarnings() const { return this->LoadWarnings; }

  /// Called by vtkMRMLNode::SetID so that lookups and references follow.
  void NodeIDChanged(vtkMRMLNode* node, const std::string& oldID);

protected:
  vtkMRMLScene();
  ~vtkMRMLScene() override;
  vtkMRMLScene(const vtkMRMLScene&) = delete;
  void operator=(const vtkMRMLScene&) = delete;

  /// Parses and reads `fileName` into this (empty) scene; throws on error.
  void ReadSceneFile(const std::string& fileName);
  /// Moves every node of `source` into this scene, renaming conflicting IDs.
  void MoveNodesFrom(vtkMRMLScene* source);
  bool CommitMRML(const std::string& fileName);
  bool CommitBundle(const std::string& fileName);
  bool ConnectBundle(const std::string& fileName, bool replace);
  std::string GenerateUniqueID(const std::string& className);

  std::vector<vtkSmartPointer<vtkMRMLNode>> Nodes;
  std::map<std::string, vtkMRMLNode*> NodesByID;
  std::map<std::string, int> IDCounters;
  std::string URL;
  std::string RootDirectory;
  std::string ErrorMessage;
  std::vector<std::string> LoadWarnings;
};

#endif
