// Reading and writing single data files (a model, markups, a transform, a
// volume) through the scene library's storage nodes, choosing the node and
// storage classes from the registry by what they accept.
#ifndef lapnavSceneIO_h
#define lapnavSceneIO_h

#include <vtkSmartPointer.h>

#include <string>
#include <vector>

class vtkMRMLNode;
class vtkMRMLScene;
class vtkMRMLStorableNode;

namespace lapnav
{
namespace cli
{
/// Reads `path` into a new node of the first class whose storage node reads
/// it; throws Failure naming the file and every reader's complaint.
/// `preferredNodeClass` ("vtkMRMLPointCloudNode", ...) narrows the choice.
vtkSmartPointer<vtkMRMLStorableNode> ReadDataFile(const std::string& path, const std::string& preferredNodeClass = "");
/// Writes `node` to `path` (atomically) with a storage node that writes
/// that extension for this node class; throws Failure otherwise.
void WriteDataFile(vtkMRMLStorableNode* node, const std::string& path);

/// Reads `path` as the first of `classes` whose storage node accepts it and
/// adds the node to `scene`. A missing file fails at once; otherwise the
/// Failure lists why each class refused the file.
vtkMRMLNode* ReadIntoScene(vtkMRMLScene* scene, const std::string& path, const std::vector<std::string>& classes);
/// Node classes (base classes first) that some storage node writes as `path`.
std::vector<std::string> NodeClassesWritingTo(const std::string& path);
/// The extensions each storage node reads and writes, one line each.
std::string SupportedFormatsText();
} // namespace cli
} // namespace lapnav

#endif
