#include "vtkMRMLScene.h"

#include "vtkMRMLAtomicFile.h"
#include "vtkMRMLNode.h"
#include "vtkMRMLNodeRegistry.h"
#include "vtkMRMLStorableNode.h"
#include "vtkMRMLStorageNode.h"
#include "vtkMRMLTransformNode.h"
#include "vtkMRMLTransformableNode.h"
#include "vtkMRMLXMLHelpers.h"

#include <vtkObjectFactory.h>

#include <expat.h>

#include <algorithm>
#include <cctype>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <set>
#include <sstream>
#include <stdexcept>

namespace fs = std::filesystem;

vtkStandardNewMacro(vtkMRMLScene);

namespace
{
struct Registry
{
  std::mutex Mutex;
  std::map<std::string, vtkSmartPointer<vtkMRMLNode>> ByClass;
  std::map<std::string, std::string> ClassByTag;
};

Registry& RegistryStorage()
{
  static Registry registry;
  return registry;
}

// The default classes are registered on first use of the registry.
// RegisterNodeClass goes to the storage directly, so registration may run
// inside the call_once.
Registry& GetRegistry()
{
  static std::once_flag once;
  std::call_once(once, [] { vtkMRMLNodeRegistry::RegisterDefaultNodeClasses(); });
  return RegistryStorage();
}

// Elements of a `.mrml` file as expat reports them, with their line numbers.
struct XMLElement
{
  std::string Tag;
  std::vector<std::string> Attributes; // name, value, name, value...
  long Line = 0;
  int Depth = 0;
};

struct ParseState
{
  std::vector<XMLElement> Elements;
  int Depth = 0;
  XML_Parser Parser = nullptr;
};

void XMLCALL StartElementHandler(void* userData, const XML_Char* name, const XML_Char** atts)
{
  auto* state = static_cast<ParseState*>(userData);
  XMLElement e;
  e.Tag = name;
  e.Line = static_cast<long>(XML_GetCurrentLineNumber(state->Parser));
  e.Depth = state->Depth++;
  for (const XML_Char** a = atts; a && a[0] && a[1]; a += 2)
  {
    e.Attributes.emplace_back(a[0]);
    e.Attributes.emplace_back(a[1]);
  }
  state->Elements.push_back(std::move(e));
}

void XMLCALL EndElementHandler(void* userData, const XML_Char*)
{
  --static_cast<ParseState*>(userData)->Depth;
}

// The scene-view and GUI-state nodes of Slicer scenes: LapNav has no views of
// that kind, so they are skipped rather than refused.
const std::set<std::string>& IgnoredSlicerTags()
{
  static const std::set<std::string> tags = { "Selection", "Interaction", "View", "Camera", "Slice", "SliceComposite",
    "Layout", "Crosshair", "ClipModels", "SubjectHierarchy", "SliceDisplay", "ColorTable", "ColorTableStorage",
    "ProceduralColor", "PETProceduralColor", "dGEMRICProceduralColor", "Plot", "PlotChart", "PlotSeries", "PlotView",
    "TableView", "Abstract3DView", "SceneView", "SceneViewStorage", "VolumeProperty", "VolumePropertyStorage",
    "VolumeRendering", "GPURayCastVolumeRendering", "CPURayCastVolumeRendering", "MultiVolumeRendering",
    "LabelMapVolumeDisplay", "TransformDisplay", "FolderDisplay", "Text", "TextStorage", "Sequence",
    "SequenceBrowser", "SequenceStorage", "ScalarVolumeDisplay", "DiffusionTensorVolumeDisplay", "ShaderProperty",
    "MarkupsLine", "MarkupsAngle", "MarkupsCurve", "MarkupsClosedCurve", "MarkupsPlane", "MarkupsROI",
    "MarkupsLineDisplay", "MarkupsAngleDisplay", "MarkupsCurveDisplay", "MarkupsPlaneDisplay", "MarkupsROIDisplay",
    "MarkupsFiducialDisplay", "Annotation", "AnnotationHierarchy", "IGTLConnector", "IGTLQueryNode" };
  return tags;
}

[[noreturn]] void ThrowAt(const std::string& file, long line, const std::string& what)
{
  throw std::runtime_error(file + ":" + std::to_string(line) + ": " + what);
}

std::string SanitizeFileBase(const std::string& name)
{
  std::string out;
  for (char c : name)
  {
    out += (std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '_' || c == '.') ? c : '_';
  }
  while (!out.empty() && out.front() == '.')
  {
    out.erase(out.begin());
  }
  return out.empty() ? std::string("node") : out;
}

std::string NodeLabel(vtkMRMLNode* node)
{
  return std::string(node->GetNodeTagName()) + " '" + (node->GetName() ? node->GetName() : "") + "' (" + node->GetID() + ")";
}
} // namespace

void vtkMRMLScene::RegisterNodeClass(vtkMRMLNode* prototype)
{
  if (!prototype)
  {
    return;
  }
  Registry& r = RegistryStorage();
  std::lock_guard<std::mutex> lock(r.Mutex);
  r.ByClass[prototype->GetClassName()] = prototype;
  r.ClassByTag[prototype->GetNodeTagName()] = prototype->GetClassName();
}

vtkMRMLNode* vtkMRMLScene::CreateNodeByClassStatic(const std::string& className)
{
  Registry& r = GetRegistry();
  std::lock_guard<std::mutex> lock(r.Mutex);
  auto it = r.ByClass.find(className);
  return it == r.ByClass.end() ? nullptr : it->second->CreateNodeInstance();
}

std::string vtkMRMLScene::GetClassNameByTag(const std::string& tag)
{
  Registry& r = GetRegistry();
  std::lock_guard<std::mutex> lock(r.Mutex);
  auto it = r.ClassByTag.find(tag);
  return it == r.ClassByTag.end() ? std::string() : it->second;
}

std::vector<std::string> vtkMRMLScene::GetRegisteredNodeClassNames()
{
  Registry& r = GetRegistry();
  std::lock_guard<std::mutex> lock(r.Mutex);
  std::vector<std::string> names;
  for (const auto& kv : r.ByClass)
  {
    names.push_back(kv.first);
  }
  return names;
}

vtkMRMLScene::vtkMRMLScene()
{
  GetRegistry();
}

vtkMRMLScene::~vtkMRMLScene()
{
  for (auto& n : this->Nodes)
  {
    n->SetScene(nullptr);
  }
}

std::string vtkMRMLScene::GenerateUniqueID(const std::string& className)
{
  int& counter = this->IDCounters[className];
  std::string id;
  do
  {
    id = className + std::to_string(++counter);
  } while (this->NodesByID.count(id));
  return id;
}

vtkMRMLNode* vtkMRMLScene::AddNode(vtkMRMLNode* node)
{
  if (!node || this->IsNodePresent(node))
  {
    return node;
  }
  this->InvokeEvent(NodeAboutToBeAddedEvent, node);
  std::string id = node->GetID();
  if (id.empty() || this->NodesByID.count(id))
  {
    node->SetID(this->GenerateUniqueID(node->GetClassName()));
  }
  if (!node->GetName() || !*node->GetName())
  {
    std::string base = node->GetNodeTagName();
    node->SetName(this->GenerateUniqueName(base).c_str());
  }
  this->Nodes.emplace_back(node);
  this->NodesByID[node->GetID()] = node;
  node->SetScene(this);
  // Nodes added earlier may reference this one by ID: let them observe it now.
  for (auto& other : this->Nodes)
  {
    if (other != node && other->HasNodeReferenceTo(node->GetID()))
    {
      other->UpdateScene(this);
    }
  }
  this->InvokeEvent(NodeAddedEvent, node);
  this->Modified();
  return node;
}

vtkMRMLNode* vtkMRMLScene::AddNewNodeByClass(const std::string& className, const std::string& name)
{
  vtkSmartPointer<vtkMRMLNode> node;
  node.TakeReference(CreateNodeByClassStatic(className));
  if (!node)
  {
    vtkErrorMacro("AddNewNodeByClass: unknown node class '" << className << "'");
    return nullptr;
  }
  if (!name.empty())
  {
    node->SetName(this->GenerateUniqueName(name).c_str());
  }
  return this->AddNode(node);
}

void vtkMRMLScene::RemoveNode(vtkMRMLNode* node)
{
  if (!node || !this->IsNodePresent(node))
  {
    return;
  }
  vtkSmartPointer<vtkMRMLNode> keepAlive = node;
  this->InvokeEvent(NodeAboutToBeRemovedEvent, node);
  std::string id = node->GetID();
  this->Nodes.erase(std::remove(this->Nodes.begin(), this->Nodes.end(), keepAlive), this->Nodes.end());
  this->NodesByID.erase(id);
  node->SetScene(nullptr);
  for (auto& other : this->Nodes)
  {
    for (const std::string& role : other->GetNodeReferenceRoles())
    {
      for (int i = other->GetNumberOfNodeReferences(role) - 1; i >= 0; --i)
      {
        const char* refID = other->GetNodeReferenceID(role, i);
        if (refID && id == refID)
        {
          other->OnNodeReferenceRemoved(role, id);
          break;
        }
      }
    }
  }
  this->InvokeEvent(NodeRemovedEvent, node);
  this->Modified();
}

void vtkMRMLScene::Clear()
{
  this->InvokeEvent(StartCloseEvent);
  while (!this->Nodes.empty())
  {
    this->RemoveNode(this->Nodes.back());
  }
  this->IDCounters.clear();
  this->InvokeEvent(EndCloseEvent);
}

vtkMRMLNode* vtkMRMLScene::GetNodeByID(const std::string& id) const
{
  auto it = this->NodesByID.find(id);
  return it == this->NodesByID.end() ? nullptr : it->second;
}

std::vector<vtkMRMLNode*> vtkMRMLScene::GetNodesByName(const std::string& name) const
{
  std::vector<vtkMRMLNode*> out;
  for (const auto& n : this->Nodes)
  {
    if (n->GetName() && name == n->GetName())
    {
      out.push_back(n);
    }
  }
  return out;
}

vtkMRMLNode* vtkMRMLScene::GetFirstNodeByName(const std::string& name) const
{
  std::vector<vtkMRMLNode*> nodes = this->GetNodesByName(name);
  return nodes.empty() ? nullptr : nodes.front();
}

std::vector<vtkMRMLNode*> vtkMRMLScene::GetNodesByClass(const std::string& className) const
{
  std::vector<vtkMRMLNode*> out;
  for (const auto& n : this->Nodes)
  {
    if (n->IsA(className.c_str()))
    {
      out.push_back(n);
    }
  }
  return out;
}

vtkMRMLNode* vtkMRMLScene::GetFirstNodeByClass(const std::string& className) const
{
  for (const auto& n : this->Nodes)
  {
    if (n->IsA(className.c_str()))
    {
      return n;
    }
  }
  return nullptr;
}

vtkMRMLNode* vtkMRMLScene::GetNthNode(int n) const
{
  if (n < 0 || n >= static_cast<int>(this->Nodes.size()))
  {
    return nullptr;
  }
  return this->Nodes[static_cast<size_t>(n)];
}

bool vtkMRMLScene::IsNodePresent(vtkMRMLNode* node) const
{
  if (!node || !*node->GetID())
  {
    return false;
  }
  auto it = this->NodesByID.find(node->GetID());
  return it != this->NodesByID.end() && it->second == node;
}

std::string vtkMRMLScene::GenerateUniqueName(const std::string& base) const
{
  if (this->GetNodesByName(base).empty())
  {
    return base;
  }
  for (int i = 1;; ++i)
  {
    std::string candidate = base + "_" + std::to_string(i);
    if (this->GetNodesByName(candidate).empty())
    {
      return candidate;
    }
  }
}

void vtkMRMLScene::NodeIDChanged(vtkMRMLNode* node, const std::string& oldID)
{
  auto it = this->NodesByID.find(oldID);
  if (it != this->NodesByID.end() && it->second == node)
  {
    this->NodesByID.erase(it);
  }
  this->NodesByID[node->GetID()] = node;
  for (auto& other : this->Nodes)
  {
    other->UpdateReferenceID(oldID, node->GetID());
  }
}

void vtkMRMLScene::SetURL(const std::string& url)
{
  this->URL = url;
  this->RootDirectory = fs::path(url).parent_path().string();
}

// --- loading ---

void vtkMRMLScene::ReadSceneFile(const std::string& fileName)
{
  std::string journalError;
  if (!vtkMRMLAtomicFileSet::RecoverJournal(fileName + ".lapnav-journal", journalError))
  {
    throw std::runtime_error(journalError);
  }
  std::ifstream in(fileName, std::ios::binary);
  if (!in)
  {
    throw std::runtime_error(fileName + ": cannot open the scene file");
  }
  std::stringstream buffer;
  buffer << in.rdbuf();
  std::string text = buffer.str();
  if (text.size() > (size_t(1) << 31))
  {
    throw std::runtime_error(fileName + ": scene file too large");
  }

  ParseState state;
  XML_Parser parser = XML_ParserCreate(nullptr);
  state.Parser = parser;
  XML_SetUserData(parser, &state);
  XML_SetElementHandler(parser, StartElementHandler, EndElementHandler);
  if (XML_Parse(parser, text.data(), static_cast<int>(text.size()), 1) == XML_STATUS_ERROR)
  {
    long line = static_cast<long>(XML_GetCurrentLineNumber(parser));
    long column = static_cast<long>(XML_GetCurrentColumnNumber(parser));
    std::string what = XML_ErrorString(XML_GetErrorCode(parser));
    XML_ParserFree(parser);
    ThrowAt(fileName, line, "column " + std::to_string(column) + ": XML error: " + what);
  }
  XML_ParserFree(parser);

  if (state.Elements.empty() || state.Elements.front().Tag != "MRML")
  {
    ThrowAt(fileName, state.Elements.empty() ? 1 : state.Elements.front().Line, "the root element must be <MRML>");
  }
  this->SetURL(fs::absolute(fileName).lexically_normal().string());

  std::set<std::string> skippedIDs;
  std::map<vtkMRMLNode*, long> lineOf;
  for (size_t i = 1; i < state.Elements.size(); ++i)
  {
    const XMLElement& e = state.Elements[i];
    if (e.Depth != 1)
    {
      continue; // nested elements belong to their parent (Slicer scene views)
    }
    std::vector<const char*> atts;
    std::string id;
    for (size_t k = 0; k + 1 < e.Attributes.size(); k += 2)
    {
      atts.push_back(e.Attributes[k].c_str());
      atts.push_back(e.Attributes[k + 1].c_str());
      if (e.Attributes[k] == "id")
      {
        id = e.Attributes[k + 1];
      }
    }
    atts.push_back(nullptr);
    atts.push_back(nullptr);
    std::string className = GetClassNameByTag(e.Tag);
    if (className.empty())
    {
      if (IgnoredSlicerTags().count(e.Tag))
      {
        // Slicer view and GUI state, or node types LapNav does not model: kept
        // out of the scene, and said so.
        skippedIDs.insert(id);
        this->LoadWarnings.push_back(fileName + ":" + std::to_string(e.Line) + ": skipped <" + e.Tag + " id=\"" + id +
          "\"> (a Slicer node type LapNav does not use)");
        continue;
      }
      ThrowAt(fileName, e.Line, "unknown node type <" + e.Tag + ">");
    }
    if (id.empty())
    {
      ThrowAt(fileName, e.Line, "<" + e.Tag + "> has no id attribute");
    }
    if (this->NodesByID.count(id))
    {
      ThrowAt(fileName, e.Line, "<" + e.Tag + "> id \"" + id + "\" is used twice");
    }
    vtkSmartPointer<vtkMRMLNode> node;
    node.TakeReference(CreateNodeByClassStatic(className));
    try
    {
      node->ReadXMLAttributes(atts.data());
    }
    catch (const std::exception& ex)
    {
      ThrowAt(fileName, e.Line, "<" + e.Tag + " id=\"" + id + "\">: " + ex.what());
    }
    node->SetID(id);
    this->AddNode(node);
    lineOf[node] = e.Line;
  }

  // Every reference must resolve, but those to skipped GUI-state nodes.
  for (auto& node : this->Nodes)
  {
    for (const std::string& role : node->GetNodeReferenceRoles())
    {
      for (int k = node->GetNumberOfNodeReferences(role) - 1; k >= 0; --k)
      {
        std::string refID = node->GetNodeReferenceID(role, k);
        if (this->GetNodeByID(refID))
        {
          continue;
        }
        if (skippedIDs.count(refID))
        {
          node->RemoveNodeReferenceID(role, refID);
          continue;
        }
        // Slicer does not write its built-in nodes (colour tables, views) into
        // scene files; references to them may dangle. Only references that
        // change geometry or data must resolve.
        if (role != vtkMRMLTransformableNode::TransformReferenceRole() && role != vtkMRMLStorableNode::StorageReferenceRole() &&
          role != "display")
        {
          this->LoadWarnings.push_back(fileName + ":" + std::to_string(lineOf[node]) + ": " + NodeLabel(node) +
            ": dropped reference '" + role + "' to \"" + refID + "\", which is not in the file");
          node->RemoveNodeReferenceID(role, refID);
          continue;
        }
        ThrowAt(fileName, lineOf[node], NodeLabel(node) + ": reference '" + role + "' names \"" + refID +
            "\", which is not in the scene");
      }
    }
  }

  // The transform hierarchy must be a tree.
  for (auto& node : this->Nodes)
  {
    auto* transformable = vtkMRMLTransformableNode::SafeDownCast(node);
    if (!transformable)
    {
      continue;
    }
    const char* parentID = transformable->GetNodeReferenceID(vtkMRMLTransformableNode::TransformReferenceRole());
    if (parentID && !vtkMRMLTransformNode::SafeDownCast(this->GetNodeByID(parentID)))
    {
      ThrowAt(fileName, lineOf[node], NodeLabel(node) + ": parent transform \"" + parentID + "\" is not a transform node");
    }
    std::set<vtkMRMLNode*> seen{ node };
    for (vtkMRMLTransformNode* t = transformable->GetParentTransformNode(); t; t = t->GetParentTransformNode())
    {
      if (!seen.insert(t).second)
      {
        ThrowAt(fileName, lineOf[node], NodeLabel(node) + ": the transform hierarchy has a cycle");
      }
    }
  }

  for (auto& node : this->Nodes)
  {
    node->UpdateScene(this);
  }

  // Data files, through each node's storage node.
  for (auto& node : this->Nodes)
  {
    auto* storable = vtkMRMLStorableNode::SafeDownCast(node);
    if (!storable)
    {
      continue;
    }
    const char* storageID = storable->GetNodeReferenceID(vtkMRMLStorableNode::StorageReferenceRole());
    if (!storageID)
    {
      continue;
    }
    auto* storage = vtkMRMLStorageNode::SafeDownCast(this->GetNodeByID(storageID));
    if (!storage)
    {
      ThrowAt(fileName, lineOf[node], NodeLabel(node) + ": \"" + storageID + "\" is not a storage node");
    }
    if (!storage->ReadData(node))
    {
      ThrowAt(fileName, lineOf[node], NodeLabel(node) + ": " + storage->GetErrorMessage());
    }
  }
}

void vtkMRMLScene::MoveNodesFrom(vtkMRMLScene* source)
{
  std::vector<vtkSmartPointer<vtkMRMLNode>> nodes = source->Nodes;
  source->Nodes.clear();
  source->NodesByID.clear();
  // New IDs for those that clash with ours, then references follow.
  std::map<std::string, std::string> renamed;
  std::set<std::string> incoming;
  for (auto& n : nodes)
  {
    incoming.insert(n->GetID());
  }
  for (auto& n : nodes)
  {
    n->SetScene(nullptr);
    std::string id = n->GetID();
    if (this->NodesByID.count(id))
    {
      std::string newID;
      int& counter = this->IDCounters[n->GetClassName()];
      do
      {
        newID = std::string(n->GetClassName()) + std::to_string(++counter);
      } while (this->NodesByID.count(newID) || incoming.count(newID));
      renamed[id] = newID;
      n->SetID(newID);
    }
  }
  for (auto& n : nodes)
  {
    for (const auto& kv : renamed)
    {
      n->UpdateReferenceID(kv.first, kv.second);
    }
  }
  for (auto& n : nodes)
  {
    this->Nodes.push_back(n);
    this->NodesByID[n->GetID()] = n;
  }
  for (auto& n : nodes)
  {
    n->UpdateScene(this);
  }
  for (auto& n : nodes)
  {
    this->InvokeEvent(NodeAddedEvent, n.GetPointer());
  }
  this->Modified();
}

bool vtkMRMLScene::Connect(const std::string& fileName)
{
  this->ErrorMessage.clear();
  if (vtkMRMLStorageNode::GetLowercaseExtension(fileName) == ".mrb")
  {
    return this->ConnectBundle(fileName, true);
  }
  vtkNew<vtkMRMLScene> scratch;
  try
  {
    scratch->ReadSceneFile(fileName);
  }
  catch (const std::exception& e)
  {
    this->ErrorMessage = e.what();
    return false;
  }
  this->Clear();
  this->LoadWarnings = scratch->LoadWarnings;
  this->InvokeEvent(StartImportEvent);
  this->MoveNodesFrom(scratch);
  this->URL = scratch->URL;
  this->RootDirectory = scratch->RootDirectory;
  this->InvokeEvent(EndImportEvent);
  return true;
}

bool vtkMRMLScene::Import(const std::string& fileName)
{
  this->ErrorMessage.clear();
  if (vtkMRMLStorageNode::GetLowercaseExtension(fileName) == ".mrb")
  {
    return this->ConnectBundle(fileName, false);
  }
  vtkNew<vtkMRMLScene> scratch;
  try
  {
    scratch->ReadSceneFile(fileName);
  }
  catch (const std::exception& e)
  {
    this->ErrorMessage = e.what();
    return false;
  }
  this->LoadWarnings = scratch->LoadWarnings;
  // Relative data file names must keep resolving against the imported file's folder.
  for (auto* n : scratch->GetNodesByClass("vtkMRMLStorageNode"))
  {
    auto* storage = vtkMRMLStorageNode::SafeDownCast(n);
    storage->SetFileName(storage->GetAbsoluteFilePath());
  }
  this->InvokeEvent(StartImportEvent);
  this->MoveNodesFrom(scratch);
  if (this->URL.empty())
  {
    this->URL = scratch->URL;
    this->RootDirectory = scratch->RootDirectory;
  }
  this->InvokeEvent(EndImportEvent);
  return true;
}

// --- saving ---

std::string vtkMRMLScene::WriteToXMLString(const std::string& rootDirectory)
{
  std::ostringstream of;
  of << "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n";
  of << "<MRML  version=\"Slicer5.2.0\" generator=\"LapNav\" userTags=\"\">\n";
  for (auto& node : this->Nodes)
  {
    std::string saved;
    auto* storage = vtkMRMLStorageNode::SafeDownCast(node);
    if (storage && !rootDirectory.empty())
    {
      // Data files beside the scene are written by their relative names.
      saved = storage->GetFileName();
      std::string absolute = storage->GetAbsoluteFilePath();
      std::error_code ec;
      fs::path rel = fs::relative(absolute, rootDirectory, ec);
      if (!ec && !rel.empty() && rel.string().rfind("..", 0) != 0)
      {
        storage->SetFileName(rel.string());
      }
    }
    of << " <" << node->GetNodeTagName();
    node->WriteXML(of, 2);
    of << "\n ></" << node->GetNodeTagName() << ">\n";
    if (storage && !rootDirectory.empty())
    {
      storage->SetFileName(saved);
    }
  }
  of << "</MRML>\n";
  return of.str();
}

bool vtkMRMLScene::Commit(const std::string& fileName)
{
  this->ErrorMessage.clear();
  if (vtkMRMLStorageNode::GetLowercaseExtension(fileName) == ".mrb")
  {
    return this->CommitBundle(fileName);
  }
  return this->CommitMRML(fileName);
}

bool vtkMRMLScene::CommitMRML(const std::string& fileName)
{
  this->InvokeEvent(StartSaveEvent);
  fs::path scenePath = fs::absolute(fileName).lexically_normal();
  fs::path dir = scenePath.parent_path();
  std::error_code ec;
  if (!fs::is_directory(dir, ec))
  {
    fs::create_directories(dir, ec);
    if (ec)
    {
      this->ErrorMessage = "'" + dir.string() + "': cannot create the scene folder: " + ec.message();
      this->InvokeEvent(EndSaveEvent);
      return false;
    }
  }

  // Give every storable node with data a storage node and a file beside the scene.
  struct Planned
  {
    vtkMRMLStorableNode* Node;
    vtkMRMLStorageNode* Storage;
    std::string OldFileName;
    std::string FinalPath;
  };
  std::vector<Planned> plan;
  std::set<std::string> usedNames{ scenePath.filename().string() };
  std::vector<vtkSmartPointer<vtkMRMLNode>> snapshot = this->Nodes;
  std::vector<std::pair<vtkMRMLStorableNode*, vtkSmartPointer<vtkMRMLStorageNode>>> createdStorage;
  for (auto& node : snapshot)
  {
    auto* storable = vtkMRMLStorableNode::SafeDownCast(node);
    if (!storable || !storable->HasDataToStore())
    {
      continue;
    }
    vtkMRMLStorageNode* storage = storable->GetStorageNode();
    // A storage node shared by two nodes (a copied node keeps its source's
    // references) would write both to one file: the second gets its own.
    bool shared = false;
    for (const Planned& p : plan)
    {
      shared = shared || p.Storage == storage;
    }
    if (!storage || shared || !storage->CanReadInReferenceNode(storable))
    {
      vtkSmartPointer<vtkMRMLStorageNode> created;
      created.TakeReference(storable->CreateDefaultStorageNode());
      if (!created)
      {
        continue;
      }
      this->AddNode(created);
      storable->SetAndObserveStorageNodeID(created->GetID());
      createdStorage.emplace_back(storable, created);
      storage = created;
    }
    std::string base = fs::path(storage->GetFileName()).filename().string();
    if (base.empty() || !storage->SupportsWritingFile(base))
    {
      base = SanitizeFileBase(storable->GetName() ? storable->GetName() : "node") + storage->GetDefaultWriteFileExtension();
    }
    // Unique within this save, keeping the compound extension.
    std::string ext = vtkMRMLStorageNode::GetLowercaseExtension(base);
    std::string stem = base.substr(0, base.size() - ext.size());
    std::string candidate = base;
    for (int k = 1; usedNames.count(candidate); ++k)
    {
      candidate = stem + "_" + std::to_string(k) + base.substr(base.size() - ext.size());
    }
    usedNames.insert(candidate);
    plan.push_back(Planned{ storable, storage, storage->GetFileName(), (dir / candidate).string() });
  }

  std::string oldRoot = this->RootDirectory;
  auto restore = [&]() {
    for (auto& p : plan)
    {
      p.Storage->SetFileName(p.OldFileName);
    }
    this->RootDirectory = oldRoot;
    // A failed save leaves the scene as it was: no storage nodes of its own.
    for (auto& c : createdStorage)
    {
      c.first->SetAndObserveStorageNodeID("");
      this->RemoveNode(c.second);
    }
  };

  vtkMRMLAtomicFileSet files;
  for (auto& p : plan)
  {
    std::string tmp = files.Stage(p.FinalPath);
    if (!p.Storage->WriteDataToPath(p.Node, tmp))
    {
      this->ErrorMessage = "saving " + NodeLabel(p.Node) + " failed: " + p.Storage->GetErrorMessage() +
        "; the scene on disk was not changed";
      files.Abort();
      restore();
      this->InvokeEvent(EndSaveEvent);
      return false;
    }
    vtkMRMLAtomicFileSet::CrashPoint();
  }

  for (auto& p : plan)
  {
    p.Storage->SetFileName(fs::path(p.FinalPath).filename().string());
  }
  this->RootDirectory = dir.string();
  std::string xml = this->WriteToXMLString(dir.string());
  std::string tmpScene = files.Stage(scenePath.string());
  std::string error;
  if (!vtkMRMLAtomicFileSet::WriteTextFile(tmpScene, xml, error))
  {
    restore();
    files.Abort();
    this->ErrorMessage = error + "; the scene on disk was not changed";
    this->InvokeEvent(EndSaveEvent);
    return false;
  }
  vtkMRMLAtomicFileSet::CrashPoint();
  if (!files.Commit(error, scenePath.string() + ".lapnav-journal"))
  {
    restore();
    this->ErrorMessage = error;
    this->InvokeEvent(EndSaveEvent);
    return false;
  }
  this->URL = scenePath.string();
  this->InvokeEvent(EndSaveEvent);
  return true;
}

void vtkMRMLScene::PrintSelf(ostream& os, vtkIndent indent)
{
  this->Superclass::PrintSelf(os, indent);
  os << indent << "URL: " << this->URL << "\n";
  os << indent << "RootDirectory: " << this->RootDirectory << "\n";
  os << indent << "NumberOfNodes: " << this->Nodes.size() << "\n";
  for (const auto& n : this->Nodes)
  {
    os << indent.GetNextIndent() << n->GetClassName() << " " << n->GetID() << " '" << (n->GetName() ? n->GetName() : "")
       << "'\n";
  }
}
