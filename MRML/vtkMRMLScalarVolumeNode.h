// vtkMRMLScalarVolumeNode: a 3D scalar image (CT, MR, ...) placed in RAS, as
// 3D Slicer's vtkMRMLScalarVolumeNode / vtkMRMLVolumeNode
// (Libs/MRML/Core/vtkMRMLVolumeNode.h). The vtkImageData holds the voxels in
// the file's own scalar type with origin 0 and spacing 1; where they lie is
// the node's geometry (Origin, Spacing, IJKToRASDirections), written to the
// scene as Slicer's `origin`, `spacing` and `ijkToRASDirections` attributes.
#ifndef vtkMRMLScalarVolumeNode_h
#define vtkMRMLScalarVolumeNode_h

#include "vtkMRMLDisplayableNode.h"
#include "vtkMRMLImageGeometry.h"

#include <vtkSmartPointer.h>

class vtkCallbackCommand;
class vtkImageData;
class vtkMatrix4x4;

class vtkMRMLScalarVolumeNode : public vtkMRMLDisplayableNode
{
public:
  static vtkMRMLScalarVolumeNode* New();
  vtkTypeMacro(vtkMRMLScalarVolumeNode, vtkMRMLDisplayableNode);
  void PrintSelf(ostream& os, vtkIndent indent) override;

  /// Fired (besides ModifiedEvent) when the voxels change; value as in Slicer.
  enum
  {
    ImageDataModifiedEvent = 18001
  };

  vtkMRMLNode* CreateNodeInstance() override;
  const char* GetNodeTagName() override { return "Volume"; }
  void ReadXMLAttributes(const char** atts) override;
  void WriteXML(ostream& of, int indent) override;
  /// Deep copies voxels and geometry.
  void Copy(vtkMRMLNode* node) override;

  vtkImageData* GetImageData() const;
  /// Keeps (and observes) `image`. Its own origin and spacing are reset to
  /// 0 and 1: the node's geometry says where the voxels are. Only
  /// single-component images are accepted, and only integer ones in a label
  /// map (false otherwise, nothing changed).
  bool SetAndObserveImageData(vtkImageData* image);

  // Geometry, as in Slicer's vtkMRMLVolumeNode.
  const double* GetOrigin() const { return this->Geometry.GetOrigin(); }
  void SetOrigin(double x, double y, double z);
  void SetOrigin(const double origin[3]) { this->SetOrigin(origin[0], origin[1], origin[2]); }
  const double* GetSpacing() const { return this->Geometry.GetSpacing(); }
  void SetSpacing(double x, double y, double z);
  void SetSpacing(const double spacing[3]) { this->SetSpacing(spacing[0], spacing[1], spacing[2]); }
  void GetIJKToRASDirections(double dirs[3][3]) const { this->Geometry.GetIJKToRASDirections(dirs); }
  void SetIJKToRASDirections(const double dirs[3][3]);
  void GetIJKToRASDirectionMatrix(vtkMatrix4x4* matrix) const;
  void SetIJKToRASDirectionMatrix(vtkMatrix4x4* matrix);
  void GetIJKToRASMatrix(vtkMatrix4x4* matrix) const { this->Geometry.GetIJKToRASMatrix(matrix); }
  /// False (geometry unchanged) for a singular or non-finite matrix.
  bool SetIJKToRASMatrix(vtkMatrix4x4* matrix);
  void GetRASToIJKMatrix(vtkMatrix4x4* matrix) const { this->Geometry.GetRASToIJKMatrix(matrix); }
  bool SetRASToIJKMatrix(vtkMatrix4x4* matrix);
  const vtkMRMLImageGeometry& GetGeometry() const { return this->Geometry; }
  void SetGeometry(const vtkMRMLImageGeometry& geometry);
  /// RAS box around the voxels (their corners, not centres); all zero when empty.
  void GetRASBounds(double bounds[6]) const;

  /// Linear transforms move the grid (IJKToRAS) and keep the voxels;
  /// non-linear ones resample the voxels onto the same grid (trilinear here,
  /// nearest neighbour for label maps).
  bool CanApplyNonLinearTransforms() const override { return true; }
  bool ApplyTransform(vtkAbstractTransform* transform) override;

  std::string GetDefaultStorageNodeClassName() const override { return "vtkMRMLVolumeArchetypeStorageNode"; }
  std::string GetDefaultDisplayNodeClassName() const override { return "vtkMRMLScalarVolumeDisplayNode"; }
  bool HasDataToStore() const override;
  /// "122x101x112 voxels, 3x3x3 mm, short".
  std::string GetContentSummary() override;

  /// Whether voxels are labels (nearest-neighbour resampling, integer type).
  virtual bool IsLabelMap() const { return false; }

protected:
  vtkMRMLScalarVolumeNode();
  ~vtkMRMLScalarVolumeNode() override;

  static void ImageDataCallback(vtkObject* caller, unsigned long event, void* clientData, void* callData);

  vtkSmartPointer<vtkImageData> ImageData;
  vtkMRMLImageGeometry Geometry;
  vtkCallbackCommand* ImageDataObserver = nullptr;
  unsigned long ImageDataObserverTag = 0;
};

#endif
