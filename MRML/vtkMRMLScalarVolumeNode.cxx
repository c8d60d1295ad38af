#include "vtkMRMLScalarVolumeNode.h"

#include "vtkMRMLImageIOHelpers.h"

#include <iomanip>
#include <sstream>
#include <vtkCallbackCommand.h>
#include <vtkImageData.h>
#include <vtkMatrix4x4.h>
#include <vtkObjectFactory.h>

vtkStandardNewMacro(vtkMRMLScalarVolumeNode);

vtkMRMLScalarVolumeNode::vtkMRMLScalarVolumeNode()
{
  this->ImageDataObserver = vtkCallbackCommand::New();
  this->ImageDataObserver->SetClientData(this);
  this->ImageDataObserver->SetCallback(&vtkMRMLScalarVolumeNode::ImageDataCallback);
}

vtkMRMLScalarVolumeNode::~vtkMRMLScalarVolumeNode()
{
  if (this->ImageData)
  {
    this->ImageData->RemoveObserver(this->ImageDataObserverTag);
  }
  this->ImageDataObserver->Delete();
}

vtkImageData* vtkMRMLScalarVolumeNode::GetImageData() const
{
  return this->ImageData;
}

bool vtkMRMLScalarVolumeNode::HasDataToStore() const
{
  return this->ImageData != nullptr;
}

vtkMRMLNode* vtkMRMLScalarVolumeNode::CreateNodeInstance()
{
  return vtkMRMLScalarVolumeNode::New();
}

void vtkMRMLScalarVolumeNode::ImageDataCallback(vtkObject*, unsigned long, void* clientData, void*)
{
  auto* self = static_cast<vtkMRMLScalarVolumeNode*>(clientData);
  self->InvokeEvent(ImageDataModifiedEvent);
  self->Modified();
}

bool vtkMRMLScalarVolumeNode::SetAndObserveImageData(vtkImageData* image)
{
  if (image == this->ImageData)
  {
    return true;
  }
  if (image &&
    (image->GetNumberOfScalarComponents() != 1 ||
      (this->IsLabelMap() && !mrmlimageio::IsIntegerScalarType(image->GetScalarType()))))
  {
    return false;
  }
  if (this->ImageData)
  {
    this->ImageData->RemoveObserver(this->ImageDataObserverTag);
    this->ImageDataObserverTag = 0;
  }
  this->ImageData = image;
  if (image)
  {
    // Where voxels lie is the node's geometry alone.
    image->SetOrigin(0, 0, 0);
    image->SetSpacing(1, 1, 1);
    this->ImageDataObserverTag = image->AddObserver(vtkCommand::ModifiedEvent, this->ImageDataObserver);
  }
  this->InvokeEvent(ImageDataModifiedEvent);
  this->Modified();
  return true;
}

void vtkMRMLScalarVolumeNode::SetGeometry(const vtkMRMLImageGeometry& geometry)
{
  if (geometry == this->Geometry)
  {
    return;
  }
  this->Geometry = geometry;
  this->Modified();
}

void vtkMRMLScalarVolumeNode::SetOrigin(double x, double y, double z)
{
  vtkMRMLImageGeometry g = this->Geometry;
  double o[3] = { x, y, z };
  g.SetOrigin(o);
  this->SetGeometry(g);
}

void vtkMRMLScalarVolumeNode::SetSpacing(double x, double y, double z)
{
  vtkMRMLImageGeometry g = this->Geometry;
  double s[3] = { x, y, z };
  g.SetSpacing(s);
  this->SetGeometry(g);
}

void vtkMRMLScalarVolumeNode::SetIJKToRASDirections(const double dirs[3][3])
{
  vtkMRMLImageGeometry g = this->Geometry;
  g.SetIJKToRASDirections(dirs);
  this->SetGeometry(g);
}

void vtkMRMLScalarVolumeNode::GetIJKToRASDirectionMatrix(vtkMatrix4x4* matrix) const
{
  double dirs[3][3];
  this->Geometry.GetIJKToRASDirections(dirs);
  matrix->Identity();
  for (int i = 0; i < 3; ++i)
  {
    for (int j = 0; j < 3; ++j)
    {
      matrix->SetElement(i, j, dirs[i][j]);
    }
  }
}

void vtkMRMLScalarVolumeNode::SetIJKToRASDirectionMatrix(vtkMatrix4x4* matrix)
{
  double dirs[3][3];
  for (int i = 0; i < 3; ++i)
  {
    for (int j = 0; j < 3; ++j)
    {
      dirs[i][j] = matrix->GetElement(i, j);
    }
  }
  this->SetIJKToRASDirections(dirs);
}

bool vtkMRMLScalarVolumeNode::SetIJKToRASMatrix(vtkMatrix4x4* matrix)
{
  vtkMRMLImageGeometry g = this->Geometry;
  if (!g.SetIJKToRASMatrix(matrix))
  {
    return false;
  }
  this->SetGeometry(g);
  return true;
}

bool vtkMRMLScalarVolumeNode::SetRASToIJKMatrix(vtkMatrix4x4* matrix)
{
  if (!matrix || matrix->Determinant() == 0)
  {
    return false;
  }
  vtkNew<vtkMatrix4x4> inverse;
  vtkMatrix4x4::Invert(matrix, inverse);
  return this->SetIJKToRASMatrix(inverse);
}

void vtkMRMLScalarVolumeNode::GetRASBounds(double bounds[6]) const
{
  if (!this->ImageData)
  {
    for (int i = 0; i < 6; ++i)
    {
      bounds[i] = 0;
    }
    return;
  }
  this->Geometry.GetRASBounds(this->ImageData->GetExtent(), bounds);
}

bool vtkMRMLScalarVolumeNode::ApplyTransform(vtkAbstractTransform* transform)
{
  vtkMRMLImageGeometry geometry = this->Geometry;
  vtkSmartPointer<vtkImageData> image = this->ImageData;
  if (!vtkMRMLImageGeometry::HardenTransform(transform, this->IsLabelMap(), geometry, image))
  {
    vtkErrorMacro("ApplyTransform: the transform would make the volume '" << (this->Name ? this->Name : "")
                                                                         << "' singular; nothing changed");
    return false;
  }
  int wasModifying = this->StartModify();
  if (image != this->ImageData)
  {
    // Same object, new voxels: whoever holds the image sees the change.
    this->ImageData->DeepCopy(image);
  }
  this->SetGeometry(geometry);
  this->EndModify(wasModifying);
  return true;
}

void vtkMRMLScalarVolumeNode::ReadXMLAttributes(const char** atts)
{
  int wasModifying = this->StartModify();
  this->Superclass::ReadXMLAttributes(atts);
  vtkMRMLImageGeometry g = this->Geometry;
  for (const char** a = atts; a && a[0] && a[1]; a += 2)
  {
    g.ReadXMLAttribute(a[0], a[1]);
  }
  this->SetGeometry(g);
  this->EndModify(wasModifying);
}

void vtkMRMLScalarVolumeNode::WriteXML(ostream& of, int indent)
{
  this->Superclass::WriteXML(of, indent);
  this->Geometry.WriteXML(of, indent);
}

void vtkMRMLScalarVolumeNode::Copy(vtkMRMLNode* node)
{
  int wasModifying = this->StartModify();
  this->Superclass::Copy(node);
  if (auto* other = vtkMRMLScalarVolumeNode::SafeDownCast(node))
  {
    this->SetGeometry(other->Geometry);
    if (other->ImageData)
    {
      vtkSmartPointer<vtkImageData> copy = vtkSmartPointer<vtkImageData>::New();
      copy->DeepCopy(other->ImageData);
      this->SetAndObserveImageData(copy);
    }
    else
    {
      this->SetAndObserveImageData(nullptr);
    }
  }
  this->EndModify(wasModifying);
}

void vtkMRMLScalarVolumeNode::PrintSelf(ostream& os, vtkIndent indent)
{
  this->Superclass::PrintSelf(os, indent);
  this->Geometry.PrintSelf(os, indent);
  if (this->ImageData)
  {
    int dims[3];
    this->ImageData->GetDimensions(dims);
    os << indent << "ImageData: " << dims[0] << " x " << dims[1] << " x " << dims[2] << " "
       << this->ImageData->GetScalarTypeAsString() << "\n";
  }
  else
  {
    os << indent << "ImageData: (none)\n";
  }
}

std::string vtkMRMLScalarVolumeNode::GetContentSummary()
{
  vtkImageData* image = this->GetImageData();
  if (!image)
  {
    return "no data";
  }
  int d[3];
  image->GetDimensions(d);
  const double* s = this->GetSpacing();
  auto fmt = [](double v) {
    std::ostringstream o;
    o << std::setprecision(4) << v;
    return o.str();
  };
  return std::to_string(d[0]) + "x" + std::to_string(d[1]) + "x" + std::to_string(d[2]) + " voxels, " + fmt(s[0]) +
    "x" + fmt(s[1]) + "x" + fmt(s[2]) + " mm, " + image->GetScalarTypeAsString();
}
