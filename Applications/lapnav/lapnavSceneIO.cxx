#include "lapnavSceneIO.h"

#include "lapnavCLI.h"

#include "vtkMRMLScene.h"
#include "vtkMRMLStorableNode.h"
#include "vtkMRMLStorageNode.h"

#include <algorithm>
#include <filesystem>
#include <map>
#include <sstream>
#include <vector>

namespace lapnav
{
namespace cli
{
namespace
{
template <class T>
vtkSmartPointer<T> Create(const std::string& className)
{
  vtkSmartPointer<vtkMRMLNode> node;
  node.TakeReference(vtkMRMLScene::CreateNodeByClassStatic(className));
  return vtkSmartPointer<T>(T::SafeDownCast(node));
}

std::vector<vtkSmartPointer<vtkMRMLStorageNode>> AllStorageNodes()
{
  std::vector<vtkSmartPointer<vtkMRMLStorageNode>> out;
  for (const std::string& c : vtkMRMLScene::GetRegisteredNodeClassNames())
  {
    if (auto s = Create<vtkMRMLStorageNode>(c))
    {
      out.push_back(s);
    }
  }
  return out;
}

// Base classes before their subclasses: a CT file reads as a scalar volume,
// not a label map, and a mesh as a model, not a point cloud.
std::vector<vtkSmartPointer<vtkMRMLStorableNode>> AllStorableNodes()
{
  std::vector<vtkSmartPointer<vtkMRMLStorableNode>> out;
  for (const std::string& c : vtkMRMLScene::GetRegisteredNodeClassNames())
  {
    if (auto n = Create<vtkMRMLStorableNode>(c))
    {
      out.push_back(n);
    }
  }
  std::map<vtkMRMLStorableNode*, int> depth;
  for (auto& n : out)
  {
    for (auto& other : out)
    {
      depth[n] += other != n && n->IsA(other->GetClassName());
    }
  }
  std::stable_sort(out.begin(), out.end(),
    [&](const vtkSmartPointer<vtkMRMLStorableNode>& a, const vtkSmartPointer<vtkMRMLStorableNode>& b) {
      return depth[a] < depth[b];
    });
  return out;
}

std::string Join(const std::vector<std::string>& v, const std::string& sep)
{
  std::string out;
  for (size_t i = 0; i < v.size(); ++i)
  {
    out += (i ? sep : "") + v[i];
  }
  return out;
}
} // namespace

size_t WriteMatch(vtkMRMLStorageNode* storage, const std::string& path);

vtkSmartPointer<vtkMRMLStorableNode> ReadDataFile(const std::string& path, const std::string& preferredNodeClass)
{
  std::error_code ec;
  if (!std::filesystem::exists(path, ec))
  {
    throw Failure("'" + path + "': file does not exist");
  }
  std::vector<std::string> complaints;
  // Each node class paired with each storage class that reads this file: the
  // first pair that succeeds wins (registry order, so the result is stable).
  for (auto& node : AllStorableNodes())
  {
    if (!preferredNodeClass.empty() && !node->IsA(preferredNodeClass.c_str()))
    {
      continue;
    }
    if (node->GetDefaultStorageNodeClassName().empty())
    {
      continue;
    }
    // The node's own default storage class first, then any other that accepts it.
    std::vector<vtkSmartPointer<vtkMRMLStorageNode>> storages;
    if (auto d = Create<vtkMRMLStorageNode>(node->GetDefaultStorageNodeClassName()))
    {
      storages.push_back(d);
    }
    for (auto& s : AllStorageNodes())
    {
      if (s->GetClassName() != node->GetDefaultStorageNodeClassName())
      {
        storages.push_back(s);
      }
    }
    for (auto& storage : storages)
    {
      if (!storage->CanReadInReferenceNode(node) || !storage->SupportsReadingFile(path))
      {
        continue;
      }
      if (storage->ReadDataFromPath(node, path))
      {
        std::string name = std::filesystem::path(path).filename().string();
        std::string ext = vtkMRMLStorageNode::GetLowercaseExtension(path);
        node->SetName(name.substr(0, name.size() - ext.size()).c_str());
        return node;
      }
      complaints.push_back(std::string(storage->GetClassName()) + ": " + storage->GetErrorMessage());
      break; // the same storage class would say the same for other node classes
    }
  }
  if (complaints.empty())
  {
    throw Failure("'" + path + "': no storage node reads files of type '" +
      vtkMRMLStorageNode::GetLowercaseExtension(path) + "'");
  }
  throw Failure(Join(complaints, "; "));
}

void WriteDataFile(vtkMRMLStorableNode* node, const std::string& path)
{
  // The storage node with the most specific extension, the node's default first among equals.
  std::vector<vtkSmartPointer<vtkMRMLStorageNode>> storages;
  if (auto d = Create<vtkMRMLStorageNode>(node->GetDefaultStorageNodeClassName()))
  {
    storages.push_back(d);
  }
  for (auto& s : AllStorageNodes())
  {
    storages.push_back(s);
  }
  vtkMRMLStorageNode* best = nullptr;
  for (auto& storage : storages)
  {
    if (storage->CanReadInReferenceNode(node) && WriteMatch(storage, path) > (best ? WriteMatch(best, path) : 0))
    {
      best = storage;
    }
  }
  if (!best)
  {
    throw Failure("'" + path + "': no storage node writes a " + node->GetNodeTagName() + " as '" +
      vtkMRMLStorageNode::GetLowercaseExtension(path) + "'");
  }
  best->SetFileName(path);
  if (!best->WriteData(node))
  {
    throw Failure(best->GetErrorMessage());
  }
}

// The length of the longest write extension of `storage` that `path` ends with.
size_t WriteMatch(vtkMRMLStorageNode* storage, const std::string& path)
{
  return vtkMRMLStorageNode::MatchExtension(path, storage->GetSupportedWriteFileExtensions()).size();
}

std::vector<std::string> NodeClassesWritingTo(const std::string& path)
{
  // ".seg.nrrd" is a segmentation before it is a ".nrrd" volume.
  std::vector<std::pair<size_t, std::string>> found;
  for (auto& node : AllStorableNodes())
  {
    size_t best = 0;
    for (auto& storage : AllStorageNodes())
    {
      if (storage->CanReadInReferenceNode(node))
      {
        best = std::max(best, WriteMatch(storage, path));
      }
    }
    if (best > 0)
    {
      found.emplace_back(best, node->GetClassName());
    }
  }
  std::stable_sort(found.begin(), found.end(), [](const auto& a, const auto& b) { return a.first > b.first; });
  std::vector<std::string> classes;
  for (auto& f : found)
  {
    classes.push_back(f.second);
  }
  return classes;
}

std::string SupportedFormatsText()
{
  std::ostringstream s;
  for (auto& storage : AllStorageNodes())
  {
    s << "  " << storage->GetNodeTagName() << ": read " << Join(storage->GetSupportedReadFileExtensions(), " ")
      << "; write " << Join(storage->GetSupportedWriteFileExtensions(), " ") << "\n";
  }
  return s.str();
}
vtkMRMLNode* ReadIntoScene(vtkMRMLScene* scene, const std::string& path, const std::vector<std::string>& classes)
{
  std::string complaints;
  for (const std::string& c : classes)
  {
    try
    {
      vtkSmartPointer<vtkMRMLStorableNode> node = ReadDataFile(path, c);
      return scene->AddNode(node);
    }
    catch (const Failure& e)
    {
      if (std::string(e.what()).find("file does not exist") != std::string::npos)
      {
        throw;
      }
      complaints += (complaints.empty() ? "" : "; ") + std::string(e.what());
    }
  }
  throw Failure(complaints);
}
} // namespace cli
} // namespace lapnav
