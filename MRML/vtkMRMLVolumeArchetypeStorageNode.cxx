#include "vtkMRMLVolumeArchetypeStorageNode.h"

#include "vtkMRMLImageIOHelpers.h"
#include "vtkMRMLScalarVolumeNode.h"
#include "vtkMRMLXMLHelpers.h"

#include <vtkImageData.h>
#include <vtkObjectFactory.h>

#include <cstring>
#include <filesystem>
#include <stdexcept>

vtkStandardNewMacro(vtkMRMLVolumeArchetypeStorageNode);

vtkMRMLNode* vtkMRMLVolumeArchetypeStorageNode::CreateNodeInstance()
{
  return vtkMRMLVolumeArchetypeStorageNode::New();
}

bool vtkMRMLVolumeArchetypeStorageNode::CanReadInReferenceNode(vtkMRMLNode* node)
{
  return node && node->IsA("vtkMRMLScalarVolumeNode");
}

std::vector<std::string> vtkMRMLVolumeArchetypeStorageNode::GetSupportedReadFileExtensions() const
{
  return { ".nrrd", ".nhdr", ".nii", ".nii.gz", ".mha", ".mhd", ".dcm", ".ima" };
}

std::vector<std::string> vtkMRMLVolumeArchetypeStorageNode::GetSupportedWriteFileExtensions() const
{
  return { ".nrrd", ".nii.gz", ".nii", ".mha", ".mhd" };
}

bool vtkMRMLVolumeArchetypeStorageNode::ReadDataInternal(vtkMRMLNode* node, const std::string& path)
{
  auto* volume = vtkMRMLScalarVolumeNode::SafeDownCast(node);
  mrmlimageio::Image image =
    mrmlimageio::IsDICOMPath(path) ? mrmlimageio::ReadDICOMSeries(path) : mrmlimageio::ReadImageFile(path);
  if (volume->IsLabelMap())
  {
    image.Data = mrmlimageio::ToIntegerLabels(image.Data);
  }
  vtkMRMLImageGeometry geometry = image.Geometry;
  if (!this->UseOrientationFromFile)
  {
    // Axes along L, P, S: the identity in the file's LPS space.
    const double lps[3][3] = { { -1, 0, 0 }, { 0, -1, 0 }, { 0, 0, 1 } };
    geometry.SetIJKToRASDirections(lps);
  }
  if (this->CenterImage)
  {
    int dims[3];
    image.Data->GetDimensions(dims);
    double dirs[3][3];
    geometry.GetIJKToRASDirections(dirs);
    double origin[3];
    for (int r = 0; r < 3; ++r)
    {
      origin[r] = 0;
      for (int c = 0; c < 3; ++c)
      {
        origin[r] -= dirs[r][c] * geometry.GetSpacing()[c] * (dims[c] - 1) / 2.0;
      }
    }
    geometry.SetOrigin(origin);
  }
  std::string problem = geometry.Validate();
  if (!problem.empty())
  {
    throw std::runtime_error("invalid image geometry: " + problem);
  }
  // Everything was read and checked: only now does the node change.
  int wasModifying = volume->StartModify();
  volume->SetAndObserveImageData(image.Data);
  volume->SetGeometry(geometry);
  volume->EndModify(wasModifying);
  return true;
}

bool vtkMRMLVolumeArchetypeStorageNode::WriteDataInternal(vtkMRMLNode* node, const std::string& path)
{
  auto* volume = vtkMRMLScalarVolumeNode::SafeDownCast(node);
  if (!volume->GetImageData())
  {
    this->SetErrorMessage("the volume has no image data to write");
    return false;
  }
  if (GetLowercaseExtension(path) != ".mhd")
  {
    mrmlimageio::WriteImageFile(volume->GetImageData(), volume->GetGeometry(), {}, path, this->UseCompression);
    return true;
  }
  // A detached .raw beside a staged .mhd would keep the temporary name the
  // header points to; with the voxels inline (ElementDataFile = LOCAL, as
  // ITK writes .mha) the header is the whole volume and is saved atomically.
  std::string inlinePath = path.substr(0, path.size() - 4) + ".inline.mha";
  try
  {
    mrmlimageio::WriteImageFile(volume->GetImageData(), volume->GetGeometry(), {}, inlinePath, this->UseCompression);
  }
  catch (...)
  {
    std::error_code ec;
    std::filesystem::remove(inlinePath, ec);
    throw;
  }
  std::error_code ec;
  std::filesystem::rename(inlinePath, path, ec);
  if (ec)
  {
    std::string why = ec.message();
    std::filesystem::remove(inlinePath, ec);
    this->SetErrorMessage("cannot rename the MetaImage file: " + why);
    return false;
  }
  return true;
}

void vtkMRMLVolumeArchetypeStorageNode::ReadXMLAttributes(const char** atts)
{
  int wasModifying = this->StartModify();
  this->Superclass::ReadXMLAttributes(atts);
  for (const char** a = atts; a && a[0] && a[1]; a += 2)
  {
    if (!std::strcmp(a[0], "centerImage"))
    {
      this->SetCenterImage(mrmlxml::ParseBool(a[0], a[1]));
    }
    else if (!std::strcmp(a[0], "UseOrientationFromFile"))
    {
      this->SetUseOrientationFromFile(mrmlxml::ParseBool(a[0], a[1]));
    }
    else if (!std::strcmp(a[0], "useCompression"))
    {
      this->SetUseCompression(mrmlxml::ParseBool(a[0], a[1]));
    }
  }
  this->EndModify(wasModifying);
}

void vtkMRMLVolumeArchetypeStorageNode::WriteXML(ostream& of, int indent)
{
  this->Superclass::WriteXML(of, indent);
  // Slicer writes these flags as 0/1.
  mrmlxml::WriteAttribute(of, indent, "useCompression", this->UseCompression ? "1" : "0");
  mrmlxml::WriteAttribute(of, indent, "centerImage", this->CenterImage ? "1" : "0");
  mrmlxml::WriteAttribute(of, indent, "UseOrientationFromFile", this->UseOrientationFromFile ? "1" : "0");
}

void vtkMRMLVolumeArchetypeStorageNode::Copy(vtkMRMLNode* node)
{
  int wasModifying = this->StartModify();
  this->Superclass::Copy(node);
  if (auto* other = vtkMRMLVolumeArchetypeStorageNode::SafeDownCast(node))
  {
    this->SetCenterImage(other->CenterImage);
    this->SetUseOrientationFromFile(other->UseOrientationFromFile);
    this->SetUseCompression(other->UseCompression);
  }
  this->EndModify(wasModifying);
}

void vtkMRMLVolumeArchetypeStorageNode::PrintSelf(ostream& os, vtkIndent indent)
{
  this->Superclass::PrintSelf(os, indent);
  os << indent << "CenterImage: " << this->CenterImage << "\n";
  os << indent << "UseOrientationFromFile: " << this->UseOrientationFromFile << "\n";
  os << indent << "UseCompression: " << this->UseCompression << "\n";
}
