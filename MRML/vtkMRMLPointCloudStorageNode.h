// vtkMRMLPointCloudStorageNode: reads and writes a point cloud as VTK XML
// (.vtp: points, vertex cells, normals, RGB, Timestamp), PLY (vertices with
// nx ny nz, red green blue and a `timestamp` property) or plain text
// (.xyz/.txt: "x y z" or "x y z nx ny nz" per line, '#' comments, as
// SciKit-Surgery's numpy.savetxt point files). Tag "PointCloudStorage".
//
// Coordinate systems follow vtkMRMLModelStorageNode, text files included:
// LPS on disk by default (coordinateSystem="RAS" to change), the file's
// `SPACE=` marker honoured when present (a '#' comment in text files), x and
// y negated between disk and memory. Reading keeps the points and their
// point data and gives each point one vertex cell; polygons in a file are
// dropped. Format details: Documentation/FileFormats/Models.md.
#ifndef vtkMRMLPointCloudStorageNode_h
#define vtkMRMLPointCloudStorageNode_h

#include "vtkMRMLModelStorageNode.h"

class vtkMRMLPointCloudStorageNode : public vtkMRMLModelStorageNode
{
public:
  static vtkMRMLPointCloudStorageNode* New();
  vtkTypeMacro(vtkMRMLPointCloudStorageNode, vtkMRMLModelStorageNode);

  vtkMRMLNode* CreateNodeInstance() override;
  const char* GetNodeTagName() override { return "PointCloudStorage"; }

  bool CanReadInReferenceNode(vtkMRMLNode* node) override;
  std::vector<std::string> GetSupportedReadFileExtensions() const override;
  /// ".vtp" first: the only format keeping normals, colours and timestamps
  /// that VTK and Slicer read as they are.
  std::vector<std::string> GetSupportedWriteFileExtensions() const override;

protected:
  vtkMRMLPointCloudStorageNode() = default;
  ~vtkMRMLPointCloudStorageNode() override = default;

  vtkSmartPointer<vtkPolyData> ReadFileData(const std::string& path, int& markedSystem) override;
  void WriteFileData(vtkPolyData* fileData, const std::string& path) override;
  /// No Slicer scene ever held this element: LPS, the default, there too.
  int GetCoordinateSystemOfLegacyScenes() const override { return CoordinateSystemLPS; }
};

#endif
