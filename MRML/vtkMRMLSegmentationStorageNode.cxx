#include "vtkMRMLSegmentationStorageNode.h"

#include "vtkMRMLImageIOHelpers.h"
#include "vtkMRMLScalarVolumeNode.h"
#include "vtkMRMLSegmentationNode.h"
#include "vtkMRMLXMLHelpers.h"

#include <vtkDataArray.h>
#include <vtkImageData.h>
#include <vtkMatrix4x4.h>
#include <vtkNew.h>
#include <vtkObjectFactory.h>
#include <vtkPointData.h>

#include <cerrno>
#include <climits>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <set>
#include <sstream>
#include <stdexcept>

vtkStandardNewMacro(vtkMRMLSegmentationStorageNode);

namespace
{
// Field names as Slicer writes them (vtkMRMLSegmentationStorageNode.cxx).
const char* const BinaryLabelmap = "Binary labelmap";
const char* const ReferenceImageGeometry = "Reference image geometry";

std::string SegmentKey(int index, const char* field)
{
  return "Segment" + std::to_string(index) + "_" + field;
}

const std::string* Find(const std::map<std::string, std::string>& meta, const std::string& key)
{
  auto it = meta.find(key);
  return it == meta.end() ? nullptr : &it->second;
}

std::vector<long long> ParseIntegers(const std::string& key, const std::string& value, size_t count)
{
  std::vector<long long> out;
  const char* p = value.c_str();
  while (true)
  {
    while (*p == ' ' || *p == '\t')
    {
      ++p;
    }
    if (!*p)
    {
      break;
    }
    char* end = nullptr;
    errno = 0;
    long long v = std::strtoll(p, &end, 10);
    if (end == p || errno == ERANGE || v < INT_MIN || v > INT_MAX)
    {
      throw std::runtime_error(key + ": \"" + value + "\" is not a list of integers");
    }
    out.push_back(v);
    p = end;
  }
  if (out.size() != count)
  {
    throw std::runtime_error(key + ": \"" + value + "\": expected " + std::to_string(count) + " integers");
  }
  return out;
}

void ParseColor(const std::string& key, const std::string& value, double color[3])
{
  std::istringstream in(value);
  for (int i = 0; i < 3; ++i)
  {
    if (!(in >> color[i]) || !std::isfinite(color[i]) || color[i] < 0 || color[i] > 1)
    {
      throw std::runtime_error(key + ": \"" + value + "\": expected three colour components in [0, 1]");
    }
  }
  std::string rest;
  if (in >> rest)
  {
    throw std::runtime_error(key + ": \"" + value + "\": expected three colour components in [0, 1]");
  }
}

// "key:value|key:value|", as Slicer's GetSegmentTagsAsString.
std::map<std::string, std::string> ParseTags(const std::string& value)
{
  std::map<std::string, std::string> tags;
  std::stringstream ss(value);
  std::string item;
  while (std::getline(ss, item, '|'))
  {
    size_t colon = item.find(':');
    if (item.empty() || colon == std::string::npos || colon == 0)
    {
      continue; // Slicer skips such items too
    }
    tags[item.substr(0, colon)] = item.substr(colon + 1);
  }
  return tags;
}

std::string FormatExtent(const int e[6])
{
  std::string s;
  for (int i = 0; i < 6; ++i)
  {
    s += (i ? " " : "") + std::to_string(e[i]);
  }
  return s;
}
} // namespace

vtkMRMLNode* vtkMRMLSegmentationStorageNode::CreateNodeInstance()
{
  return vtkMRMLSegmentationStorageNode::New();
}

bool vtkMRMLSegmentationStorageNode::CanReadInReferenceNode(vtkMRMLNode* node)
{
  return node && node->IsA("vtkMRMLSegmentationNode");
}

std::vector<std::string> vtkMRMLSegmentationStorageNode::GetSupportedReadFileExtensions() const
{
  return { ".seg.nrrd", ".seg.nhdr", ".nrrd", ".nhdr", ".nii", ".nii.gz" };
}

std::vector<std::string> vtkMRMLSegmentationStorageNode::GetSupportedWriteFileExtensions() const
{
  return { ".seg.nrrd", ".nrrd" };
}

bool vtkMRMLSegmentationStorageNode::ReadDataInternal(vtkMRMLNode* node, const std::string& path)
{
  auto* segmentation = vtkMRMLSegmentationNode::SafeDownCast(node);
  mrmlimageio::ImageInformation info = mrmlimageio::ReadImageInformation(path);
  if (info.NumberOfComponents > 1)
  {
    throw std::runtime_error("multi-layer segmentations (" + std::to_string(info.NumberOfComponents) +
      " layers of overlapping segments) are not supported");
  }
  const std::map<std::string, std::string>& meta = info.MetaData;
  if (Find(meta, "Segmentation_Extent"))
  {
    throw std::runtime_error("the legacy segmentation format (Segmentation_Extent, Slicer 4.10 and before) is not supported");
  }
  for (const char* key : { "Segmentation_MasterRepresentation", "Segmentation_SourceRepresentation" })
  {
    const std::string* source = Find(meta, key);
    if (source && *source != BinaryLabelmap)
    {
      throw std::runtime_error(std::string(key) + " is '" + *source + "'; only '" + BinaryLabelmap + "' is supported");
    }
  }

  mrmlimageio::Image image = mrmlimageio::ReadImageFile(path);
  vtkSmartPointer<vtkImageData> labels = mrmlimageio::ToIntegerLabels(image.Data);
  vtkMRMLImageGeometry geometry = image.Geometry;

  // NRRD cannot store where an extent starts: Slicer keeps it in this field
  // and moves the file's origin to the first stored voxel.
  if (const std::string* offsetText = Find(meta, "Segmentation_ReferenceImageExtentOffset"))
  {
    std::vector<long long> offset = ParseIntegers("Segmentation_ReferenceImageExtentOffset", *offsetText, 3);
    int dims[3];
    labels->GetDimensions(dims);
    int extent[6];
    double origin[3];
    double dirs[3][3];
    geometry.GetIJKToRASDirections(dirs);
    for (int i = 0; i < 3; ++i)
    {
      extent[2 * i] = static_cast<int>(offset[static_cast<size_t>(i)]);
      extent[2 * i + 1] = extent[2 * i] + dims[i] - 1;
      origin[i] = geometry.GetOrigin()[i];
    }
    for (int r = 0; r < 3; ++r)
    {
      for (int c = 0; c < 3; ++c)
      {
        origin[r] -= dirs[r][c] * geometry.GetSpacing()[c] * static_cast<double>(offset[static_cast<size_t>(c)]);
      }
    }
    geometry.SetOrigin(origin);
    labels->SetExtent(extent);
  }

  std::vector<vtkMRMLSegmentationNode::Segment> segments;
  std::set<std::string> ids;
  std::set<int> labelValues;
  double maxLabel = labels->GetScalarTypeMax();
  for (int n = 0; Find(meta, SegmentKey(n, "ID")); ++n)
  {
    vtkMRMLSegmentationNode::Segment s;
    s.ID = *Find(meta, SegmentKey(n, "ID"));
    if (s.ID.empty() || !ids.insert(s.ID).second)
    {
      throw std::runtime_error(SegmentKey(n, "ID") + ": segment ID '" + s.ID + "' is empty or used twice");
    }
    const std::string* name = Find(meta, SegmentKey(n, "Name"));
    s.Name = name ? *name : s.ID;
    if (const std::string* layer = Find(meta, SegmentKey(n, "Layer")))
    {
      if (ParseIntegers(SegmentKey(n, "Layer"), *layer, 1)[0] != 0)
      {
        throw std::runtime_error(SegmentKey(n, "Layer") + " is " + *layer +
          ": multi-layer segmentations (overlapping segments) are not supported");
      }
    }
    if (const std::string* label = Find(meta, SegmentKey(n, "LabelValue")))
    {
      s.LabelValue = static_cast<int>(ParseIntegers(SegmentKey(n, "LabelValue"), *label, 1)[0]);
    }
    if (s.LabelValue <= 0 || s.LabelValue > maxLabel)
    {
      throw std::runtime_error(SegmentKey(n, "LabelValue") + " " + std::to_string(s.LabelValue) +
        " is not a positive value of the label map's voxel type");
    }
    if (!labelValues.insert(s.LabelValue).second)
    {
      throw std::runtime_error(SegmentKey(n, "LabelValue") + " " + std::to_string(s.LabelValue) + " is used by two segments");
    }
    const std::string* color = Find(meta, SegmentKey(n, "Color"));
    if (!color)
    {
      color = Find(meta, SegmentKey(n, "DefaultColor")); // Slicer's older name
    }
    if (color)
    {
      ParseColor(SegmentKey(n, "Color"), *color, s.Color);
    }
    if (const std::string* tags = Find(meta, SegmentKey(n, "Tags")))
    {
      s.Tags = ParseTags(*tags);
    }
    const std::string* nameAuto = Find(meta, SegmentKey(n, "NameAutoGenerated"));
    s.NameAutoGenerated = nameAuto && *nameAuto == "1";
    const std::string* colorAuto = Find(meta, SegmentKey(n, "ColorAutoGenerated"));
    s.ColorAutoGenerated = colorAuto && *colorAuto == "1";
    segments.push_back(s);
  }

  int dims[3];
  labels->GetDimensions(dims);
  bool placeholder = dims[0] == 1 && dims[1] == 1 && dims[2] == 1 && labels->GetPointData()->GetScalars()->GetTuple1(0) == 0;
  if (placeholder)
  {
    // Slicer's way of saving a segmentation without voxels: one empty voxel.
    labels = nullptr;
    geometry = vtkMRMLImageGeometry();
  }
  else if (segments.empty())
  {
    // A plain label map: one segment per label, named as Slicer names them.
    vtkNew<vtkMRMLSegmentationNode> scratch;
    vtkNew<vtkMRMLScalarVolumeNode> volume;
    volume->SetAndObserveImageData(labels);
    volume->SetGeometry(geometry);
    if (scratch->CreateFromLabelMapVolume(volume) < 0)
    {
      throw std::runtime_error("the label map cannot be split into segments");
    }
    for (int i = 0; i < scratch->GetNumberOfSegments(); ++i)
    {
      segments.push_back(*scratch->GetNthSegment(i));
    }
  }
  if (!segmentation->SetContent(labels, geometry, segments))
  {
    throw std::runtime_error("the segments are inconsistent (names with line breaks or tags that cannot be stored)");
  }
  return true;
}

bool vtkMRMLSegmentationStorageNode::WriteDataInternal(vtkMRMLNode* node, const std::string& path)
{
  auto* segmentation = vtkMRMLSegmentationNode::SafeDownCast(node);
  vtkSmartPointer<vtkImageData> labels = segmentation->GetLabelMap();
  vtkMRMLImageGeometry geometry = segmentation->GetGeometry();
  if (!labels)
  {
    // NRRD needs at least one voxel; Slicer reads a single empty one as "no voxels".
    labels = vtkSmartPointer<vtkImageData>::New();
    labels->SetDimensions(1, 1, 1);
    labels->AllocateScalars(VTK_UNSIGNED_CHAR, 1);
    labels->GetPointData()->GetScalars()->SetTuple1(0, 0);
    geometry = vtkMRMLImageGeometry();
  }
  int extent[6];
  labels->GetExtent(extent);
  const int offset[3] = { extent[0], extent[2], extent[4] };

  std::map<std::string, std::string> meta;
  meta["Segmentation_MasterRepresentation"] = BinaryLabelmap;
  meta["Segmentation_ContainedRepresentationNames"] = std::string(BinaryLabelmap) + "|";
  meta["Segmentation_ReferenceImageExtentOffset"] =
    std::to_string(offset[0]) + " " + std::to_string(offset[1]) + " " + std::to_string(offset[2]);
  // Slicer's serialized image geometry: 16 IJKToRAS values then the extent, ';' after each.
  vtkNew<vtkMatrix4x4> ijkToRAS;
  geometry.GetIJKToRASMatrix(ijkToRAS);
  std::string geometryText;
  for (int i = 0; i < 4; ++i)
  {
    for (int j = 0; j < 4; ++j)
    {
      geometryText += mrmlxml::FormatDouble(ijkToRAS->GetElement(i, j)) + ";";
    }
  }
  for (int e : extent)
  {
    geometryText += std::to_string(e) + ";";
  }
  meta["Segmentation_ConversionParameters"] = std::string(ReferenceImageGeometry) + "|" + geometryText +
    "|Image geometry description string determining the geometry of the labelmap&";

  std::map<int, vtkMRMLSegmentationNode::LabelStatistics> stats = segmentation->ComputeLabelStatistics();
  for (int n = 0; n < segmentation->GetNumberOfSegments(); ++n)
  {
    const vtkMRMLSegmentationNode::Segment* s = segmentation->GetNthSegment(n);
    meta[SegmentKey(n, "ID")] = s->ID;
    meta[SegmentKey(n, "Name")] = s->Name;
    meta[SegmentKey(n, "Color")] = mrmlxml::FormatDoubles(s->Color, 3);
    meta[SegmentKey(n, "NameAutoGenerated")] = s->NameAutoGenerated ? "1" : "0";
    meta[SegmentKey(n, "ColorAutoGenerated")] = s->ColorAutoGenerated ? "1" : "0";
    meta[SegmentKey(n, "LabelValue")] = std::to_string(s->LabelValue);
    meta[SegmentKey(n, "Layer")] = "0";
    int segmentExtent[6] = { 0, -1, 0, -1, 0, -1 };
    auto it = stats.find(s->LabelValue);
    if (it != stats.end())
    {
      // Relative to the first stored voxel, as Slicer writes it.
      for (int i = 0; i < 6; ++i)
      {
        segmentExtent[i] = it->second.Extent[i] - offset[i / 2];
      }
    }
    meta[SegmentKey(n, "Extent")] = FormatExtent(segmentExtent);
    std::string tags;
    for (const auto& kv : s->Tags)
    {
      tags += kv.first + ":" + kv.second + "|";
    }
    meta[SegmentKey(n, "Tags")] = tags;
  }
  mrmlimageio::WriteImageFile(labels, geometry, meta, path, this->UseCompression);
  return true;
}

void vtkMRMLSegmentationStorageNode::ReadXMLAttributes(const char** atts)
{
  int wasModifying = this->StartModify();
  this->Superclass::ReadXMLAttributes(atts);
  for (const char** a = atts; a && a[0] && a[1]; a += 2)
  {
    if (!std::strcmp(a[0], "useCompression"))
    {
      this->SetUseCompression(mrmlxml::ParseBool(a[0], a[1]));
    }
    else if (!std::strcmp(a[0], "CropToMinimumExtent"))
    {
      this->SetCropToMinimumExtent(mrmlxml::ParseBool(a[0], a[1]));
    }
  }
  this->EndModify(wasModifying);
}

void vtkMRMLSegmentationStorageNode::WriteXML(ostream& of, int indent)
{
  this->Superclass::WriteXML(of, indent);
  mrmlxml::WriteAttribute(of, indent, "useCompression", this->UseCompression ? "1" : "0");
  mrmlxml::WriteAttribute(of, indent, "CropToMinimumExtent", mrmlxml::FormatBool(this->CropToMinimumExtent));
}

void vtkMRMLSegmentationStorageNode::Copy(vtkMRMLNode* node)
{
  int wasModifying = this->StartModify();
  this->Superclass::Copy(node);
  if (auto* other = vtkMRMLSegmentationStorageNode::SafeDownCast(node))
  {
    this->SetUseCompression(other->UseCompression);
    this->SetCropToMinimumExtent(other->CropToMinimumExtent);
  }
  this->EndModify(wasModifying);
}

void vtkMRMLSegmentationStorageNode::PrintSelf(ostream& os, vtkIndent indent)
{
  this->Superclass::PrintSelf(os, indent);
  os << indent << "UseCompression: " << this->UseCompression << "\n";
}
