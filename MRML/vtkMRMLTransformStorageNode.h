// vtkMRMLTransformStorageNode: reads and writes linear and B-spline transform
// nodes. ITK transform files (".h5"/".hdf5" HDF5, ".tfm"/".txt" ITK text,
// through itk::TransformFileReader/Writer) follow Slicer's
// vtkMRMLTransformStorageNode and vtkITKTransformConverter: a file holds the
// transform *from parent* (ITK's resampling sense) in LPS, so a linear node
// with RAS matrix M to parent is written as F M^-1 F, F = diag(-1,-1,1); a
// B-spline grid stored as the to-parent transform is written under Slicer's
// class name "InverseBSplineTransform_double_3_3". Plain 4x4 matrix text
// (numpy.savetxt, as SciKit-Surgery and NifTK ".4x4" write it) is read as
// the transform to parent, in RAS unless plainMatrixCoordinateSystem says LPS.
// A ".txt" file is ITK's when its first line is "#Insight Transform File".
// Files are checked (transform type, parameter counts, grid size, finite
// values, HDF5 dataset extents) before ITK allocates anything for them.
// See Documentation/FileFormats/Transforms.md.
#ifndef vtkMRMLTransformStorageNode_h
#define vtkMRMLTransformStorageNode_h

#include "vtkMRMLStorageNode.h"

class vtkMRMLTransformStorageNode : public vtkMRMLStorageNode
{
public:
  static vtkMRMLTransformStorageNode* New();
  vtkTypeMacro(vtkMRMLTransformStorageNode, vtkMRMLStorageNode);
  void PrintSelf(ostream& os, vtkIndent indent) override;

  vtkMRMLNode* CreateNodeInstance() override;
  const char* GetNodeTagName() override { return "TransformStorage"; }
  void ReadXMLAttributes(const char** atts) override;
  void WriteXML(ostream& of, int indent) override;
  void Copy(vtkMRMLNode* node) override;

  /// Linear and B-spline transform nodes.
  bool CanReadInReferenceNode(vtkMRMLNode* node) override;
  std::vector<std::string> GetSupportedReadFileExtensions() const override;
  /// ".h5" first: the default, as in Slicer.
  std::vector<std::string> GetSupportedWriteFileExtensions() const override;

  /// Values as Slicer's storage nodes name them.
  enum
  {
    CoordinateSystemRAS = 0,
    CoordinateSystemLPS = 1
  };
  /// The frame of plain 4x4 matrices (ITK files are always LPS). Default RAS.
  vtkGetMacro(PlainMatrixCoordinateSystem, int);
  void SetPlainMatrixCoordinateSystem(int system);
  /// Whether ".txt" is written as a plain 4x4 matrix rather than ITK text; set
  /// when a plain ".txt" matrix was read, so that saving keeps its format.
  vtkGetMacro(PlainMatrixText, bool);
  vtkSetMacro(PlainMatrixText, bool);

  /// Files holding more transforms (composites included) are refused.
  static constexpr int MaximumNumberOfTransformsInFile = 100;

protected:
  vtkMRMLTransformStorageNode();
  ~vtkMRMLTransformStorageNode() override = default;

  bool ReadDataInternal(vtkMRMLNode* node, const std::string& path) override;
  bool WriteDataInternal(vtkMRMLNode* node, const std::string& path) override;

  int PlainMatrixCoordinateSystem = CoordinateSystemRAS;
  bool PlainMatrixText = false;
};

#endif
