#include "vtkSlicerSegmentationLogic.h"

#include "RegistrationVtk.h"

#include "vtkMRMLDisplayNode.h"
#include "vtkMRMLImageGeometry.h"
#include "vtkMRMLLabelMapVolumeNode.h"
#include "vtkMRMLMarkupsFiducialNode.h"
#include "vtkMRMLModelNode.h"
#include "vtkMRMLPointCloudNode.h"
#include "vtkMRMLScalarVolumeNode.h"
#include "vtkMRMLScene.h"
#include "vtkMRMLSegmentationNode.h"
#include "vtkMRMLTransformNode.h"
#include "vtkMRMLVolumeArchetypeStorageNode.h"

#include <vtkAppendPolyData.h>
#include <vtkCellData.h>
#include <vtkCommand.h>
#include <vtkGeneralTransform.h>
#include <vtkImageData.h>
#include <vtkIntArray.h>
#include <vtkMatrix4x4.h>
#include <vtkNew.h>
#include <vtkObjectFactory.h>
#include <vtkPointData.h>
#include <vtkPoints.h>
#include <vtkPolyData.h>
#include <vtkTransformPolyDataFilter.h>
#include <vtkTriangleFilter.h>

#include <stdexcept>

namespace seg = lapnav::segmentation;

vtkStandardNewMacro(vtkSlicerSegmentationLogic);

vtkSlicerSegmentationLogic::vtkSlicerSegmentationLogic() = default;
vtkSlicerSegmentationLogic::~vtkSlicerSegmentationLogic() = default;

void vtkSlicerSegmentationLogic::PrintSelf(ostream& os, vtkIndent indent)
{
  this->Superclass::PrintSelf(os, indent);
  os << indent << "Scene: " << this->Scene.GetPointer() << "\n";
  os << indent << "ProgressStage: " << this->ProgressStage << "\n";
}

void vtkSlicerSegmentationLogic::SetMRMLScene(vtkMRMLScene* scene)
{
  this->Scene = scene;
}

vtkMRMLScene* vtkSlicerSegmentationLogic::GetMRMLScene() const
{
  return this->Scene;
}

void vtkSlicerSegmentationLogic::ReportProgress(double fraction, const std::string& stage)
{
  this->ProgressStage = stage;
  this->InvokeEvent(vtkCommand::ProgressEvent, &fraction);
}

namespace
{
vtkMRMLScene* RequireScene(vtkMRMLScene* scene)
{
  if (!scene)
    throw std::invalid_argument("vtkSlicerSegmentationLogic: no scene (call SetMRMLScene first)");
  return scene;
}

// World (RAS) surface of a model: its poly data through its transform to world.
vtkSmartPointer<vtkPolyData> WorldPolyData(vtkMRMLModelNode* model)
{
  if (!model || !model->GetPolyData() || model->GetNumberOfPoints() == 0)
    throw std::invalid_argument("vtkSlicerSegmentationLogic: the model is missing or has no points");
  vtkNew<vtkTriangleFilter> triangles;
  triangles->SetInputData(model->GetPolyData());
  triangles->PassLinesOff();
  triangles->PassVertsOff();
  vtkMRMLTransformNode* parent = model->GetParentTransformNode();
  if (!parent)
  {
    triangles->Update();
    return triangles->GetOutput();
  }
  vtkNew<vtkGeneralTransform> toWorld;
  parent->GetTransformToWorld(toWorld);
  vtkNew<vtkTransformPolyDataFilter> transform;
  transform->SetInputConnection(triangles->GetOutputPort());
  transform->SetTransform(toWorld);
  transform->Update();
  return transform->GetOutput();
}

void SetColour(vtkMRMLDisplayableNode* node, const double colour[3], double opacity)
{
  node->CreateDefaultDisplayNodes();
  if (vtkMRMLDisplayNode* display = node->GetDisplayNode())
  {
    display->SetColor(colour[0], colour[1], colour[2]);
    display->SetOpacity(opacity);
  }
}
} // namespace

Eigen::Matrix4d vtkSlicerSegmentationLogic::GetIJKToRAS(const vtkMRMLImageGeometry& geometry)
{
  vtkNew<vtkMatrix4x4> m;
  geometry.GetIJKToRASMatrix(m);
  return lapnav::registration::FromVtkMatrix(m);
}

vtkMRMLScalarVolumeNode* vtkSlicerSegmentationLogic::LoadVolume(const std::string& path, const std::string& name,
  bool labelMap)
{
  vtkMRMLScene* scene = RequireScene(this->Scene);
  this->ReportProgress(0.0, "load");
  vtkSmartPointer<vtkMRMLScalarVolumeNode> volume = labelMap
    ? vtkSmartPointer<vtkMRMLScalarVolumeNode>(vtkSmartPointer<vtkMRMLLabelMapVolumeNode>::New())
    : vtkSmartPointer<vtkMRMLScalarVolumeNode>::New();
  vtkNew<vtkMRMLVolumeArchetypeStorageNode> storage;
  storage->SetFileName(path);
  if (!storage->ReadData(volume))
    throw std::runtime_error(storage->GetErrorMessage());
  seg::RequireVolumeImage(volume->GetImageData(), GetIJKToRAS(volume->GetGeometry()), path);
  volume->SetName(name.c_str());
  scene->AddNode(volume);
  this->ReportProgress(1.0, "load");
  return volume;
}

vtkSlicerSegmentationLogic::SeedSegmentationResult vtkSlicerSegmentationLogic::SegmentFromSeeds(
  vtkMRMLScalarVolumeNode* ct, const seg::SeededSegmentationOptions& options, const std::string& segmentName)
{
  vtkMRMLScene* scene = RequireScene(this->Scene);
  if (!ct || !ct->GetImageData())
    throw std::invalid_argument("SegmentFromSeeds: no CT volume");
  seg::SeededSegmentationOptions algorithm = options;
  algorithm.Progress = [this, &options](double fraction, const std::string& stage) {
    if (options.Progress)
      options.Progress(fraction, stage);
    this->ReportProgress(fraction, stage);
  };
  SeedSegmentationResult result;
  result.Algorithm = seg::SegmentFromSeeds(ct->GetImageData(), GetIJKToRAS(ct->GetGeometry()), algorithm);

  vtkNew<vtkMRMLSegmentationNode> segmentation;
  segmentation->SetName((segmentName + " segmentation").c_str());
  vtkMRMLSegmentationNode::Segment segment;
  segment.Name = segmentName;
  segment.LabelValue = 1;
  // A tissue colour (pink-brown), so that the targets' green stands out.
  segment.Color[0] = 0.73;
  segment.Color[1] = 0.45;
  segment.Color[2] = 0.37;
  segment.Tags["Segmentation.Method"] = seg::SegmentationMethodName(options.Method);
  if (!segmentation->SetContent(result.Algorithm.LabelMap, ct->GetGeometry(), { segment }))
    throw std::runtime_error("SegmentFromSeeds: the segmentation node refused the label map");
  scene->AddNode(segmentation);
  segmentation->SetNodeReferenceID("sourceVolume", ct->GetID());
  segmentation->CreateDefaultDisplayNodes();
  result.Segmentation = segmentation;
  return result;
}

std::map<int, std::string> vtkSlicerSegmentationLogic::TotalSegmentatorNames()
{
  return { { 1, "spleen" }, { 2, "kidney_right" }, { 3, "kidney_left" }, { 4, "gallbladder" }, { 5, "liver" } };
}

std::map<int, std::string> vtkSlicerSegmentationLogic::KiTSNames()
{
  return { { 1, "kidney" }, { 2, "tumor" }, { 3, "cyst" } };
}

vtkMRMLSegmentationNode* vtkSlicerSegmentationLogic::ImportLabelMap(vtkMRMLScalarVolumeNode* labels,
  const std::map<int, std::string>& names, const std::string& nodeName)
{
  vtkMRMLScene* scene = RequireScene(this->Scene);
  this->ReportProgress(0.0, "import");
  vtkNew<vtkMRMLSegmentationNode> segmentation;
  const int count = segmentation->CreateFromLabelMapVolume(labels, names);
  if (count < 0)
    throw std::invalid_argument("ImportLabelMap: the volume has no single-component integer label map");
  if (count == 0)
    throw std::invalid_argument("ImportLabelMap: the label map is empty (every voxel is 0)");
  segmentation->SetName(nodeName.c_str());
  scene->AddNode(segmentation);
  segmentation->CreateDefaultDisplayNodes();
  this->ReportProgress(1.0, "import");
  return segmentation;
}

std::vector<vtkMRMLModelNode*> vtkSlicerSegmentationLogic::ExportSegmentsToModels(
  vtkMRMLSegmentationNode* segmentation, const seg::ClosedSurfaceOptions& options,
  const std::vector<std::string>& segmentIDs)
{
  vtkMRMLScene* scene = RequireScene(this->Scene);
  if (!segmentation || !segmentation->GetLabelMap())
    throw std::invalid_argument("ExportSegmentsToModels: no segmentation label map");
  std::vector<std::string> ids = segmentIDs.empty() ? segmentation->GetSegmentIDs() : segmentIDs;
  const Eigen::Matrix4d ijkToRas = GetIJKToRAS(segmentation->GetGeometry());
  std::vector<vtkMRMLModelNode*> models;
  for (size_t n = 0; n < ids.size(); ++n)
  {
    const vtkMRMLSegmentationNode::Segment* segment = segmentation->GetSegment(ids[n]);
    if (!segment)
      throw std::invalid_argument("ExportSegmentsToModels: no segment '" + ids[n] + "'");
    this->ReportProgress(static_cast<double>(n) / ids.size(), "surface " + segment->Name);
    vtkSmartPointer<vtkPolyData> surface =
      seg::LabelMapToClosedSurface(segmentation->GetLabelMap(), ijkToRas, segment->LabelValue, options);
    vtkNew<vtkMRMLModelNode> model;
    model->SetName(segment->Name.c_str());
    model->SetAndObservePolyData(surface);
    scene->AddNode(model);
    SetColour(model, segment->Color, 1.0);
    model->SetNodeReferenceID("segmentation", segmentation->GetID());
    model->SetAttribute("Segmentation.SegmentID", segment->ID);
    models.push_back(model);
  }
  this->ReportProgress(1.0, "surfaces");
  return models;
}

vtkMRMLModelNode* vtkSlicerSegmentationLogic::MergeModels(const std::vector<vtkMRMLModelNode*>& models,
  const std::string& name)
{
  vtkMRMLScene* scene = RequireScene(this->Scene);
  if (models.empty())
    throw std::invalid_argument("MergeModels: no model to merge");
  vtkNew<vtkAppendPolyData> append;
  for (size_t n = 0; n < models.size(); ++n)
  {
    if (!models[n] || !models[n]->GetPolyData())
      throw std::invalid_argument("MergeModels: model " + std::to_string(n) + " is missing");
    vtkNew<vtkPolyData> copy;
    copy->ShallowCopy(models[n]->GetPolyData());
    vtkNew<vtkIntArray> index;
    index->SetName("SegmentIndex");
    index->SetNumberOfTuples(copy->GetNumberOfCells());
    index->Fill(static_cast<int>(n));
    copy->GetCellData()->Initialize();
    copy->GetCellData()->AddArray(index);
    append->AddInputData(copy);
  }
  append->Update();
  vtkNew<vtkMRMLModelNode> merged;
  merged->SetName(name.c_str());
  merged->SetAndObservePolyData(append->GetOutput());
  scene->AddNode(merged);
  const double grey[3] = { 0.8, 0.8, 0.8 };
  SetColour(merged, grey, 1.0);
  return merged;
}

vtkMRMLMarkupsFiducialNode* vtkSlicerSegmentationLogic::CreateStudyTargets(vtkMRMLModelNode* kidney,
  vtkMRMLModelNode* tumour, const seg::PoleTargetOptions& options, const std::string& name)
{
  vtkMRMLScene* scene = RequireScene(this->Scene);
  this->ReportProgress(0.0, "targets");
  const auto kidneySurface = lapnav::registration::SurfaceFromPolyData(WorldPolyData(kidney));
  std::vector<seg::Target> targets = seg::KidneyPoleTargets(kidneySurface, options);
  if (tumour)
  {
    const auto tumourSurface = lapnav::registration::SurfaceFromPolyData(WorldPolyData(tumour));
    targets.push_back({ "tumour_centroid", seg::TumourCentroid(tumourSurface) });
  }
  vtkNew<vtkMRMLMarkupsFiducialNode> markups;
  markups->SetName(name.c_str());
  for (const auto& t : targets)
    markups->AddControlPoint(t.Position.data(), t.Label);
  scene->AddNode(markups);
  markups->CreateDefaultDisplayNodes();
  markups->SetNodeReferenceID("targetModel", kidney->GetID());
  this->ReportProgress(1.0, "targets");
  return markups;
}

vtkMRMLPointCloudNode* vtkSlicerSegmentationLogic::CreatePointCloudFromModel(vtkMRMLModelNode* model,
  const std::string& name)
{
  vtkMRMLScene* scene = RequireScene(this->Scene);
  if (!model || !model->GetPolyData() || model->GetNumberOfPoints() == 0)
    throw std::invalid_argument("CreatePointCloudFromModel: the model is missing or has no points");
  vtkNew<vtkMRMLPointCloudNode> cloud;
  cloud->SetName(name.c_str());
  cloud->SetPoints(model->GetPolyData()->GetPoints());
  if (vtkDataArray* normals = model->GetPolyData()->GetPointData()->GetNormals())
    cloud->SetNormals(normals);
  scene->AddNode(cloud);
  cloud->SetNodeReferenceID("sourceModel", model->GetID());
  if (model->GetParentTransformNode())
    cloud->SetAndObserveTransformNodeID(model->GetParentTransformNode()->GetID());
  return cloud;
}
