#include "vtkMRMLSegmentationNode.h"

#include "vtkMRMLImageIOHelpers.h"
#include "vtkMRMLLabelMapVolumeNode.h"
#include "vtkMRMLScalarVolumeNode.h"
#include "vtkMRMLXMLHelpers.h"

#include <iomanip>
#include <sstream>
#include <vtkCallbackCommand.h>
#include <vtkImageData.h>
#include <vtkMatrix4x4.h>
#include <vtkObjectFactory.h>
#include <vtkPointData.h>

#include <algorithm>
#include <cmath>

vtkStandardNewMacro(vtkMRMLSegmentationNode);

namespace
{
template <typename T>
void ScanLabels(const T* voxels, const int extent[6], std::map<int, vtkMRMLSegmentationNode::LabelStatistics>& stats)
{
  // Labels come in long runs: remember the last one instead of looking it up.
  long long lastLabel = 0;
  vtkMRMLSegmentationNode::LabelStatistics* last = nullptr;
  const T* p = voxels;
  for (int k = extent[4]; k <= extent[5]; ++k)
  {
    for (int j = extent[2]; j <= extent[3]; ++j)
    {
      for (int i = extent[0]; i <= extent[1]; ++i, ++p)
      {
        long long label = static_cast<long long>(*p);
        if (label == 0)
        {
          continue;
        }
        if (!last || label != lastLabel)
        {
          last = &stats[static_cast<int>(label)];
          lastLabel = label;
        }
        if (last->VoxelCount++ == 0)
        {
          int e[6] = { i, i, j, j, k, k };
          std::copy(e, e + 6, last->Extent);
          continue;
        }
        last->Extent[0] = std::min(last->Extent[0], i);
        last->Extent[1] = std::max(last->Extent[1], i);
        last->Extent[2] = std::min(last->Extent[2], j);
        last->Extent[3] = std::max(last->Extent[3], j);
        last->Extent[4] = std::min(last->Extent[4], k);
        last->Extent[5] = std::max(last->Extent[5], k);
      }
    }
  }
}

template <typename T>
void ClearLabel(T* voxels, vtkIdType n, int label)
{
  for (vtkIdType i = 0; i < n; ++i)
  {
    if (static_cast<long long>(voxels[i]) == label)
    {
      voxels[i] = 0;
    }
  }
}

bool HasLineBreak(const std::string& s)
{
  return s.find_first_of("\r\n") != std::string::npos;
}
} // namespace

vtkMRMLSegmentationNode::vtkMRMLSegmentationNode()
{
  this->LabelMapObserver = vtkCallbackCommand::New();
  this->LabelMapObserver->SetClientData(this);
  this->LabelMapObserver->SetCallback(&vtkMRMLSegmentationNode::LabelMapCallback);
}

vtkMRMLSegmentationNode::~vtkMRMLSegmentationNode()
{
  this->ObserveLabelMap(nullptr);
  this->LabelMapObserver->Delete();
}

vtkImageData* vtkMRMLSegmentationNode::GetLabelMap() const
{
  return this->LabelMap;
}

bool vtkMRMLSegmentationNode::HasDataToStore() const
{
  return this->LabelMap != nullptr || !this->Segments.empty();
}

vtkMRMLNode* vtkMRMLSegmentationNode::CreateNodeInstance()
{
  return vtkMRMLSegmentationNode::New();
}

void vtkMRMLSegmentationNode::LabelMapCallback(vtkObject*, unsigned long, void* clientData, void*)
{
  static_cast<vtkMRMLSegmentationNode*>(clientData)->Modified();
}

void vtkMRMLSegmentationNode::ObserveLabelMap(vtkImageData* labelMap)
{
  if (this->LabelMap)
  {
    this->LabelMap->RemoveObserver(this->LabelMapObserverTag);
    this->LabelMapObserverTag = 0;
  }
  this->LabelMap = labelMap;
  if (labelMap)
  {
    labelMap->SetOrigin(0, 0, 0);
    labelMap->SetSpacing(1, 1, 1);
    this->LabelMapObserverTag = labelMap->AddObserver(vtkCommand::ModifiedEvent, this->LabelMapObserver);
  }
}

bool vtkMRMLSegmentationNode::SetAndObserveLabelMap(vtkImageData* labelMap)
{
  if (labelMap == this->LabelMap)
  {
    return true;
  }
  if (labelMap &&
    (labelMap->GetNumberOfScalarComponents() != 1 || !mrmlimageio::IsIntegerScalarType(labelMap->GetScalarType())))
  {
    return false;
  }
  this->ObserveLabelMap(labelMap);
  this->Modified();
  return true;
}

void vtkMRMLSegmentationNode::SetGeometry(const vtkMRMLImageGeometry& geometry)
{
  if (geometry == this->Geometry)
  {
    return;
  }
  this->Geometry = geometry;
  this->Modified();
}

bool vtkMRMLSegmentationNode::SetIJKToRASMatrix(vtkMatrix4x4* matrix)
{
  vtkMRMLImageGeometry g = this->Geometry;
  if (!g.SetIJKToRASMatrix(matrix))
  {
    return false;
  }
  this->SetGeometry(g);
  return true;
}

vtkMRMLSegmentationNode::Segment* vtkMRMLSegmentationNode::FindSegment(const std::string& segmentID)
{
  for (Segment& s : this->Segments)
  {
    if (s.ID == segmentID)
    {
      return &s;
    }
  }
  return nullptr;
}

const vtkMRMLSegmentationNode::Segment* vtkMRMLSegmentationNode::GetSegment(const std::string& segmentID) const
{
  return const_cast<vtkMRMLSegmentationNode*>(this)->FindSegment(segmentID);
}

const vtkMRMLSegmentationNode::Segment* vtkMRMLSegmentationNode::GetNthSegment(int n) const
{
  if (n < 0 || n >= static_cast<int>(this->Segments.size()))
  {
    return nullptr;
  }
  return &this->Segments[static_cast<size_t>(n)];
}

std::vector<std::string> vtkMRMLSegmentationNode::GetSegmentIDs() const
{
  std::vector<std::string> ids;
  for (const Segment& s : this->Segments)
  {
    ids.push_back(s.ID);
  }
  return ids;
}

std::string vtkMRMLSegmentationNode::GetSegmentIdBySegmentName(const std::string& name) const
{
  for (const Segment& s : this->Segments)
  {
    if (s.Name == name)
    {
      return s.ID;
    }
  }
  return "";
}

std::string vtkMRMLSegmentationNode::GetSegmentIdByLabelValue(int labelValue) const
{
  for (const Segment& s : this->Segments)
  {
    if (s.LabelValue == labelValue)
    {
      return s.ID;
    }
  }
  return "";
}

std::string vtkMRMLSegmentationNode::GenerateUniqueSegmentID(const std::string& base) const
{
  // Slicer's rule: the name itself when free, else name_1, name_2, ...
  std::string stem = base.empty() ? std::string("Segment") : base;
  if (!this->GetSegment(stem))
  {
    return stem;
  }
  for (int i = 1;; ++i)
  {
    std::string candidate = stem + "_" + std::to_string(i);
    if (!this->GetSegment(candidate))
    {
      return candidate;
    }
  }
}

std::string vtkMRMLSegmentationNode::CheckNewSegment(const Segment& segment) const
{
  if (segment.LabelValue <= 0)
  {
    return "label value " + std::to_string(segment.LabelValue) + " is not positive";
  }
  if (this->LabelMap && segment.LabelValue > this->LabelMap->GetScalarTypeMax())
  {
    return "label value " + std::to_string(segment.LabelValue) + " does not fit the label map's voxel type";
  }
  if (!segment.ID.empty() && this->GetSegment(segment.ID))
  {
    return "segment ID '" + segment.ID + "' is used twice";
  }
  if (!this->GetSegmentIdByLabelValue(segment.LabelValue).empty())
  {
    return "label value " + std::to_string(segment.LabelValue) + " is used by two segments";
  }
  if (HasLineBreak(segment.ID) || HasLineBreak(segment.Name))
  {
    return "segment names and IDs must not contain line breaks";
  }
  for (double c : segment.Color)
  {
    if (!std::isfinite(c) || c < 0 || c > 1)
    {
      return "segment colour components must lie in [0, 1]";
    }
  }
  for (const auto& kv : segment.Tags)
  {
    if (kv.first.empty() || kv.first.find_first_of(":|") != std::string::npos ||
      kv.second.find('|') != std::string::npos || HasLineBreak(kv.first) || HasLineBreak(kv.second))
    {
      return "segment tag '" + kv.first + "' cannot be stored (':' or '|' in it)";
    }
  }
  return "";
}

std::string vtkMRMLSegmentationNode::AddSegment(const Segment& segment)
{
  if (!this->CheckNewSegment(segment).empty())
  {
    return "";
  }
  Segment s = segment;
  if (s.ID.empty())
  {
    s.ID = this->GenerateUniqueSegmentID(s.Name);
  }
  if (s.Name.empty())
  {
    s.Name = s.ID;
  }
  this->Segments.push_back(s);
  this->InvokeEvent(SegmentAddedEvent, const_cast<char*>(this->Segments.back().ID.c_str()));
  this->Modified();
  return this->Segments.back().ID;
}

std::string vtkMRMLSegmentationNode::AddSegmentFromLabel(int labelValue, const std::string& name, const double color[3])
{
  Segment s;
  s.Name = name;
  s.LabelValue = labelValue;
  if (color)
  {
    std::copy(color, color + 3, s.Color);
  }
  else
  {
    GetPaletteColor(static_cast<int>(this->Segments.size()), s.Color);
    s.ColorAutoGenerated = true;
  }
  return this->AddSegment(s);
}

bool vtkMRMLSegmentationNode::RemoveSegment(const std::string& segmentID)
{
  auto it = std::find_if(
    this->Segments.begin(), this->Segments.end(), [&](const Segment& s) { return s.ID == segmentID; });
  if (it == this->Segments.end())
  {
    return false;
  }
  int label = it->LabelValue;
  std::string id = it->ID;
  this->Segments.erase(it);
  int wasModifying = this->StartModify();
  if (this->LabelMap && this->LabelMap->GetPointData()->GetScalars())
  {
    vtkIdType n = this->LabelMap->GetNumberOfPoints();
    switch (this->LabelMap->GetScalarType())
    {
      vtkTemplateMacro(ClearLabel(static_cast<VTK_TT*>(this->LabelMap->GetScalarPointer()), n, label));
    }
    this->LabelMap->Modified();
  }
  this->InvokeEvent(SegmentRemovedEvent, const_cast<char*>(id.c_str()));
  this->Modified();
  this->EndModify(wasModifying);
  return true;
}

void vtkMRMLSegmentationNode::RemoveAllSegments()
{
  while (!this->Segments.empty())
  {
    this->RemoveSegment(this->Segments.back().ID);
  }
}

bool vtkMRMLSegmentationNode::SetSegmentName(const std::string& segmentID, const std::string& name)
{
  Segment* s = this->FindSegment(segmentID);
  if (!s || HasLineBreak(name))
  {
    return false;
  }
  if (s->Name != name)
  {
    s->Name = name;
    s->NameAutoGenerated = false;
    this->InvokeEvent(SegmentModifiedEvent, const_cast<char*>(s->ID.c_str()));
    this->Modified();
  }
  return true;
}

bool vtkMRMLSegmentationNode::SetSegmentColor(const std::string& segmentID, double r, double g, double b)
{
  Segment* s = this->FindSegment(segmentID);
  double c[3] = { r, g, b };
  for (double v : c)
  {
    if (!std::isfinite(v) || v < 0 || v > 1)
    {
      return false;
    }
  }
  if (!s)
  {
    return false;
  }
  if (!std::equal(c, c + 3, s->Color))
  {
    std::copy(c, c + 3, s->Color);
    s->ColorAutoGenerated = false;
    this->InvokeEvent(SegmentModifiedEvent, const_cast<char*>(s->ID.c_str()));
    this->Modified();
  }
  return true;
}

bool vtkMRMLSegmentationNode::SetSegmentTag(const std::string& segmentID, const std::string& key, const std::string& value)
{
  Segment* s = this->FindSegment(segmentID);
  if (!s || key.empty() || key.find_first_of(":|\r\n") != std::string::npos ||
    value.find_first_of("|\r\n") != std::string::npos)
  {
    return false;
  }
  auto it = s->Tags.find(key);
  if (it == s->Tags.end() || it->second != value)
  {
    s->Tags[key] = value;
    this->InvokeEvent(SegmentModifiedEvent, const_cast<char*>(s->ID.c_str()));
    this->Modified();
  }
  return true;
}

std::map<int, vtkMRMLSegmentationNode::LabelStatistics> vtkMRMLSegmentationNode::ComputeLabelStatistics() const
{
  std::map<int, LabelStatistics> stats;
  if (!this->LabelMap || !this->LabelMap->GetPointData()->GetScalars())
  {
    return stats;
  }
  int extent[6];
  this->LabelMap->GetExtent(extent);
  switch (this->LabelMap->GetScalarType())
  {
    vtkTemplateMacro(ScanLabels(static_cast<const VTK_TT*>(this->LabelMap->GetScalarPointer()), extent, stats));
  }
  return stats;
}

vtkIdType vtkMRMLSegmentationNode::GetSegmentVoxelCount(const std::string& segmentID) const
{
  const Segment* s = this->GetSegment(segmentID);
  if (!s)
  {
    return 0;
  }
  std::map<int, LabelStatistics> stats = this->ComputeLabelStatistics();
  auto it = stats.find(s->LabelValue);
  return it == stats.end() ? 0 : it->second.VoxelCount;
}

bool vtkMRMLSegmentationNode::GetSegmentExtent(const std::string& segmentID, int extent[6]) const
{
  LabelStatistics empty;
  std::copy(empty.Extent, empty.Extent + 6, extent);
  const Segment* s = this->GetSegment(segmentID);
  if (!s)
  {
    return false;
  }
  std::map<int, LabelStatistics> stats = this->ComputeLabelStatistics();
  auto it = stats.find(s->LabelValue);
  if (it == stats.end())
  {
    return false;
  }
  std::copy(it->second.Extent, it->second.Extent + 6, extent);
  return true;
}

bool vtkMRMLSegmentationNode::SetContent(
  vtkImageData* labelMap, const vtkMRMLImageGeometry& geometry, const std::vector<Segment>& segments)
{
  if (labelMap &&
    (labelMap->GetNumberOfScalarComponents() != 1 || !mrmlimageio::IsIntegerScalarType(labelMap->GetScalarType())))
  {
    return false;
  }
  // Check the whole set in a scratch node, so that nothing changes on failure.
  vtkNew<vtkMRMLSegmentationNode> scratch;
  scratch->LabelMap = labelMap;
  for (const Segment& s : segments)
  {
    if (!scratch->CheckNewSegment(s).empty())
    {
      scratch->LabelMap = nullptr;
      return false;
    }
    Segment copy = s;
    if (copy.ID.empty())
    {
      copy.ID = scratch->GenerateUniqueSegmentID(copy.Name);
    }
    if (copy.Name.empty())
    {
      copy.Name = copy.ID;
    }
    scratch->Segments.push_back(copy);
  }
  scratch->LabelMap = nullptr;
  int wasModifying = this->StartModify();
  this->ObserveLabelMap(labelMap);
  this->Geometry = geometry;
  this->Segments = scratch->Segments;
  this->Modified();
  this->EndModify(wasModifying);
  return true;
}

int vtkMRMLSegmentationNode::CreateFromLabelMapVolume(vtkMRMLScalarVolumeNode* volume, const std::map<int, std::string>& names)
{
  if (!volume || !volume->GetImageData() || volume->GetImageData()->GetNumberOfScalarComponents() != 1)
  {
    return -1;
  }
  vtkSmartPointer<vtkImageData> labels;
  try
  {
    labels = mrmlimageio::ToIntegerLabels(volume->GetImageData());
  }
  catch (const std::exception&)
  {
    return -1;
  }
  vtkSmartPointer<vtkImageData> copy = vtkSmartPointer<vtkImageData>::New();
  copy->DeepCopy(labels);
  vtkNew<vtkMRMLSegmentationNode> scratch;
  scratch->LabelMap = copy;
  std::vector<Segment> segments;
  int index = 0;
  for (const auto& kv : scratch->ComputeLabelStatistics())
  {
    if (kv.first <= 0)
    {
      continue; // negative labels are not segments
    }
    Segment s;
    s.LabelValue = kv.first;
    auto name = names.find(kv.first);
    s.Name = name != names.end() ? name->second : "Segment_" + std::to_string(kv.first);
    s.NameAutoGenerated = name == names.end();
    GetPaletteColor(index++, s.Color);
    s.ColorAutoGenerated = true;
    segments.push_back(s);
  }
  scratch->LabelMap = nullptr;
  if (!this->SetContent(copy, volume->GetGeometry(), segments))
  {
    return -1;
  }
  return static_cast<int>(this->Segments.size());
}

bool vtkMRMLSegmentationNode::ExportToLabelMapVolume(vtkMRMLLabelMapVolumeNode* volume) const
{
  if (!volume || !this->LabelMap)
  {
    return false;
  }
  vtkSmartPointer<vtkImageData> copy = vtkSmartPointer<vtkImageData>::New();
  copy->DeepCopy(this->LabelMap);
  int wasModifying = volume->StartModify();
  volume->SetAndObserveImageData(copy);
  volume->SetGeometry(this->Geometry);
  volume->EndModify(wasModifying);
  return true;
}

void vtkMRMLSegmentationNode::GetPaletteColor(int index, double color[3])
{
  // Twelve well separated hues, bright enough over CT grey.
  static const double palette[12][3] = { { 0.90, 0.30, 0.24 }, { 0.18, 0.55, 0.85 }, { 0.95, 0.77, 0.20 },
    { 0.30, 0.75, 0.40 }, { 0.60, 0.36, 0.75 }, { 0.95, 0.55, 0.20 }, { 0.20, 0.75, 0.75 }, { 0.85, 0.40, 0.65 },
    { 0.55, 0.70, 0.25 }, { 0.45, 0.45, 0.85 }, { 0.75, 0.55, 0.40 }, { 0.65, 0.85, 0.95 } };
  const double* c = palette[static_cast<unsigned>(index < 0 ? -index : index) % 12];
  std::copy(c, c + 3, color);
}

bool vtkMRMLSegmentationNode::ApplyTransform(vtkAbstractTransform* transform)
{
  vtkMRMLImageGeometry geometry = this->Geometry;
  vtkSmartPointer<vtkImageData> image = this->LabelMap;
  if (!vtkMRMLImageGeometry::HardenTransform(transform, true, geometry, image))
  {
    vtkErrorMacro("ApplyTransform: the transform would make the segmentation '" << (this->Name ? this->Name : "")
                                                                               << "' singular; nothing changed");
    return false;
  }
  int wasModifying = this->StartModify();
  if (image != this->LabelMap)
  {
    this->LabelMap->DeepCopy(image);
  }
  this->SetGeometry(geometry);
  this->EndModify(wasModifying);
  return true;
}

void vtkMRMLSegmentationNode::ReadXMLAttributes(const char** atts)
{
  this->Superclass::ReadXMLAttributes(atts);
}

void vtkMRMLSegmentationNode::WriteXML(ostream& of, int indent)
{
  this->Superclass::WriteXML(of, indent);
}

void vtkMRMLSegmentationNode::Copy(vtkMRMLNode* node)
{
  int wasModifying = this->StartModify();
  this->Superclass::Copy(node);
  if (auto* other = vtkMRMLSegmentationNode::SafeDownCast(node))
  {
    vtkSmartPointer<vtkImageData> copy;
    if (other->LabelMap)
    {
      copy = vtkSmartPointer<vtkImageData>::New();
      copy->DeepCopy(other->LabelMap);
    }
    this->ObserveLabelMap(copy);
    this->Geometry = other->Geometry;
    this->Segments = other->Segments;
    this->Modified();
  }
  this->EndModify(wasModifying);
}

void vtkMRMLSegmentationNode::PrintSelf(ostream& os, vtkIndent indent)
{
  this->Superclass::PrintSelf(os, indent);
  this->Geometry.PrintSelf(os, indent);
  if (this->LabelMap)
  {
    int dims[3];
    this->LabelMap->GetDimensions(dims);
    os << indent << "LabelMap: " << dims[0] << " x " << dims[1] << " x " << dims[2] << " "
       << this->LabelMap->GetScalarTypeAsString() << "\n";
  }
  else
  {
    os << indent << "LabelMap: (none)\n";
  }
  for (const Segment& s : this->Segments)
  {
    os << indent << "Segment " << s.ID << ": '" << s.Name << "' label " << s.LabelValue << " colour "
       << mrmlxml::FormatDoubles(s.Color, 3) << "\n";
  }
}

std::string vtkMRMLSegmentationNode::GetContentSummary()
{
  std::string names;
  for (int i = 0; i < this->GetNumberOfSegments() && i < 4; ++i)
  {
    names += (i ? ", " : "") + this->GetNthSegment(i)->Name;
  }
  if (this->GetNumberOfSegments() > 4)
  {
    names += ", ...";
  }
  std::string s = std::to_string(this->GetNumberOfSegments()) + " segments";
  if (!names.empty())
  {
    s += " (" + names + ")";
  }
  if (vtkImageData* labels = this->GetLabelMap())
  {
    int d[3];
    labels->GetDimensions(d);
    s += " on " + std::to_string(d[0]) + "x" + std::to_string(d[1]) + "x" + std::to_string(d[2]) + " voxels";
  }
  return s;
}
