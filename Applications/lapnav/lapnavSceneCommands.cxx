// `lapnav scene info` and `lapnav convert`: the scene library seen from the
// command line. Convert goes through the storage nodes, so it reads and
// writes exactly what a saved scene would.
#include "lapnavCLI.h"
#include "lapnavSceneIO.h"

#include "vtkMRMLNode.h"
#include "vtkMRMLScene.h"
#include "vtkMRMLStorableNode.h"
#include "vtkMRMLStorageNode.h"
#include "vtkMRMLTransformNode.h"
#include "vtkMRMLTransformableNode.h"

#include <vtkNew.h>
#include <vtkSmartPointer.h>

#include <algorithm>
#include <filesystem>
#include <functional>
#include <iomanip>
#include <map>
#include <sstream>

namespace fs = std::filesystem;

namespace lapnav
{
namespace cli
{
namespace
{
std::string NameOf(vtkMRMLNode* n)
{
  return n->GetName() ? n->GetName() : "";
}

std::string HumanSize(std::uintmax_t bytes)
{
  std::ostringstream s;
  if (bytes < 1024)
  {
    s << bytes << " B";
  }
  else if (bytes < 1024 * 1024)
  {
    s << std::fixed << std::setprecision(1) << bytes / 1024.0 << " KiB";
  }
  else
  {
    s << std::fixed << std::setprecision(1) << bytes / (1024.0 * 1024.0) << " MiB";
  }
  return s.str();
}

nlohmann::json NodeJson(vtkMRMLNode* n)
{
  nlohmann::json j;
  j["id"] = n->GetID();
  j["class"] = n->GetClassName();
  j["tag"] = n->GetNodeTagName();
  j["name"] = NameOf(n);
  std::string summary = n->GetContentSummary();
  if (!summary.empty())
  {
    j["content"] = summary;
  }
  nlohmann::json refs = nlohmann::json::object();
  for (const std::string& role : n->GetNodeReferenceRoles())
  {
    for (int i = 0; i < n->GetNumberOfNodeReferences(role); ++i)
    {
      refs[role].push_back(n->GetNodeReferenceID(role, i));
    }
  }
  j["references"] = refs;
  if (auto* t = vtkMRMLTransformableNode::SafeDownCast(n))
  {
    const char* parent = t->GetNodeReferenceID(vtkMRMLTransformableNode::TransformReferenceRole());
    j["parentTransform"] = parent ? nlohmann::json(parent) : nlohmann::json(nullptr);
  }
  if (auto* s = vtkMRMLStorageNode::SafeDownCast(n))
  {
    j["fileName"] = s->GetFileName();
  }
  return j;
}

// The transform hierarchy as an indented tree below World.
void PrintTree(const Output& out, vtkMRMLScene* scene, vtkMRMLTransformNode* parent, const std::string& indent,
  nlohmann::json& jsonChildren)
{
  std::vector<vtkMRMLTransformableNode*> children;
  for (vtkMRMLNode* n : scene->GetNodesByClass("vtkMRMLTransformableNode"))
  {
    auto* t = vtkMRMLTransformableNode::SafeDownCast(n);
    if (t->GetParentTransformNode() == parent)
    {
      children.push_back(t);
    }
  }
  for (size_t i = 0; i < children.size(); ++i)
  {
    vtkMRMLTransformableNode* c = children[i];
    bool last = i + 1 == children.size();
    out.Line(indent + (last ? "`-- " : "|-- ") + NameOf(c) + " (" + c->GetNodeTagName() + ", " + c->GetID() + ")");
    nlohmann::json entry = { { "id", c->GetID() }, { "name", NameOf(c) }, { "children", nlohmann::json::array() } };
    if (auto* tn = vtkMRMLTransformNode::SafeDownCast(c))
    {
      PrintTree(out, scene, tn, indent + (last ? "    " : "|   "), entry["children"]);
    }
    jsonChildren.push_back(entry);
  }
}

int SceneInfo(const std::vector<std::string>& argv)
{
  Arguments args(argv, {}, { "json" });
  if (args.Positionals().size() != 1)
  {
    throw UsageError("expected one scene file");
  }
  std::string file = args.Positionals()[0];
  Output out(args.Flag("json"));
  vtkNew<vtkMRMLScene> scene;
  if (!scene->Connect(file))
  {
    throw Failure(scene->GetErrorMessage());
  }
  auto& doc = out.Document();
  doc["scene"] = file;
  doc["numberOfNodes"] = scene->GetNumberOfNodes();
  out.Line("Scene: " + file);
  out.Line("Nodes: " + std::to_string(scene->GetNumberOfNodes()));
  doc["nodes"] = nlohmann::json::array();
  size_t idWidth = 2;
  size_t tagWidth = 4;
  size_t nameWidth = 4;
  for (int i = 0; i < scene->GetNumberOfNodes(); ++i)
  {
    vtkMRMLNode* n = scene->GetNthNode(i);
    idWidth = std::max(idWidth, std::string(n->GetID()).size());
    tagWidth = std::max(tagWidth, std::string(n->GetNodeTagName()).size());
    nameWidth = std::max(nameWidth, NameOf(n).size());
  }
  auto row = [&](const std::string& id, const std::string& tag, const std::string& name, const std::string& content) {
    std::ostringstream line;
    line << "  " << std::left << std::setw(static_cast<int>(idWidth + 2)) << id << std::setw(static_cast<int>(tagWidth + 2))
         << tag << std::setw(static_cast<int>(nameWidth + 2)) << name << content;
    std::string text = line.str();
    text.erase(text.find_last_not_of(' ') + 1);
    out.Line(text);
  };
  row("ID", "Type", "Name", "Content");
  for (int i = 0; i < scene->GetNumberOfNodes(); ++i)
  {
    vtkMRMLNode* n = scene->GetNthNode(i);
    doc["nodes"].push_back(NodeJson(n));
    row(n->GetID(), n->GetNodeTagName(), NameOf(n), n->GetContentSummary());
  }
  if (!scene->GetLoadWarnings().empty())
  {
    out.Line("Skipped while loading:");
    for (const std::string& w : scene->GetLoadWarnings())
    {
      out.Line("  " + w);
    }
  }
  doc["loadWarnings"] = scene->GetLoadWarnings();

  out.Line("Transform hierarchy:");
  out.Line("  World");
  doc["hierarchy"] = nlohmann::json::array();
  PrintTree(out, scene, nullptr, "  ", doc["hierarchy"]);

  out.Line("References:");
  bool any = false;
  for (int i = 0; i < scene->GetNumberOfNodes(); ++i)
  {
    vtkMRMLNode* n = scene->GetNthNode(i);
    for (const std::string& role : n->GetNodeReferenceRoles())
    {
      if (role == "storage" || role == "display" || role == "transform")
      {
        continue; // shown as data files, node list and hierarchy
      }
      for (int k = 0; k < n->GetNumberOfNodeReferences(role); ++k)
      {
        vtkMRMLNode* target = n->GetNodeReference(role, k);
        out.Line("  " + NameOf(n) + " --" + role + "--> " + (target ? NameOf(target) : std::string("?")) + " (" +
          n->GetNodeReferenceID(role, k) + ")");
        any = true;
      }
    }
  }
  if (!any)
  {
    out.Line("  (none besides display, storage and transform)");
  }

  out.Line("Data files:");
  doc["dataFiles"] = nlohmann::json::array();
  for (vtkMRMLNode* n : scene->GetNodesByClass("vtkMRMLStorableNode"))
  {
    auto* storable = vtkMRMLStorableNode::SafeDownCast(n);
    vtkMRMLStorageNode* storage = storable->GetStorageNode();
    if (!storage)
    {
      continue;
    }
    std::string path = storage->GetAbsoluteFilePath();
    std::error_code ec;
    std::uintmax_t size = fs::is_regular_file(path, ec) ? fs::file_size(path, ec) : 0;
    out.Line("  " + storage->GetFileName() + "  (" + HumanSize(size) + ", " + NameOf(n) + ")");
    doc["dataFiles"].push_back(
      { { "node", n->GetID() }, { "fileName", storage->GetFileName() }, { "bytes", size } });
  }
  out.Finish();
  return ExitSuccess;
}

int Convert(const std::vector<std::string>& argv)
{
  Arguments args(argv, {}, { "json" });
  if (args.Positionals().size() != 2)
  {
    throw UsageError("expected an input and an output file");
  }
  const std::string& in = args.Positionals()[0];
  const std::string& outFile = args.Positionals()[1];
  Output out(args.Flag("json"));
  // Read the input as the first kind of node the output format can hold
  // (a mesh becomes a point cloud for .xyz), else as whatever reads it.
  vtkSmartPointer<vtkMRMLStorableNode> node;
  std::string firstError;
  for (const std::string& nodeClass : NodeClassesWritingTo(outFile))
  {
    try
    {
      node = ReadDataFile(in, nodeClass);
      break;
    }
    catch (const Failure& e)
    {
      if (firstError.empty())
      {
        firstError = e.what();
      }
    }
  }
  if (!node)
  {
    node = ReadDataFile(in);
  }
  WriteDataFile(node, outFile);
  auto& doc = out.Document();
  doc["input"] = in;
  doc["output"] = outFile;
  doc["node"] = NodeJson(node);
  std::string summary = node->GetContentSummary();
  out.Line("Read " + in + " as " + node->GetNodeTagName() + (summary.empty() ? "" : " [" + summary + "]"));
  out.Line("Wrote " + outFile);
  out.Finish();
  return ExitSuccess;
}
} // namespace

static std::vector<Command> SceneCommands()
{
  return {
    { "scene info", "list a scene's nodes, transform hierarchy, references and data files",
      "Usage: lapnav scene info <scene.mrml> [--json]\n\n"
      "Reads the scene and its data files, then lists every node (ID, type, name, content),\n"
      "the transform hierarchy below World, node references by role, and the data files.\n"
      "A scene that cannot be read completely is an error (exit 1) naming the file and line.",
      SceneInfo },
    { "convert", "convert a model, markups, transform or volume file between formats",
      "Usage: lapnav convert <input> <output> [--json]\n\n"
      "Reads <input> through the scene library's storage nodes and writes <output> in the\n"
      "format its extension names, keeping Slicer's coordinate conventions (RAS in memory,\n"
      "LPS in model, markups and ITK files). Formats:\n" +
        SupportedFormatsText(),
      Convert },
  };
}
LAPNAV_REGISTER_COMMANDS(SceneCommands);
} // namespace cli
} // namespace lapnav
