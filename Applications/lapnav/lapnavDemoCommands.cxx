// `lapnav demo`: the README's main job. With no hardware it builds the sample
// case from ../shared/data as a scene (CT, its label map as a segmentation,
// the kidney and tumour models, landmarks, the model's vertices as the moving
// point cloud, a linear and a B-spline transform in a hierarchy), saves it as
// a scene folder and as a .mrb bundle, reloads both and checks that every
// node came back identical. Later issues extend it to the OR workflow.
#include "lapnavCLI.h"

#include "vtkMRMLBSplineTransformNode.h"
#include "vtkMRMLDisplayNode.h"
#include "vtkMRMLLabelMapVolumeNode.h"
#include "vtkMRMLLinearTransformNode.h"
#include "vtkMRMLMarkupsFiducialNode.h"
#include "vtkMRMLModelNode.h"
#include "vtkMRMLPointCloudNode.h"
#include "vtkMRMLScalarVolumeNode.h"
#include "vtkMRMLScene.h"
#include "vtkMRMLSceneComparison.h"
#include "vtkMRMLSegmentationNode.h"
#include "vtkMRMLStorageNode.h"
#include "vtkMRMLVolumeArchetypeStorageNode.h"

#include <vtkMath.h>
#include <vtkMatrix4x4.h>
#include <vtkNew.h>
#include <vtkPoints.h>
#include <vtkPolyData.h>
#include <vtkSmartPointer.h>
#include <vtkTransform.h>

#include <Eigen/Dense>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <iomanip>
#include <sstream>

namespace fs = std::filesystem;

namespace lapnav
{
namespace cli
{
namespace
{
// TotalSegmentator's first labels (../shared/data/README.md); others keep a generic name.
const std::map<int, std::string> TotalSegmentatorNames = { { 1, "spleen" }, { 2, "kidney_right" },
  { 3, "kidney_left" }, { 4, "gallbladder" }, { 5, "liver" } };

template <class NodeT>
NodeT* AddNode(vtkMRMLScene* scene, const std::string& name)
{
  vtkNew<NodeT> node;
  node->SetName(name.c_str());
  scene->AddNode(node);
  return node;
}

// Reads `file` into `node` through the node's default storage node, which
// then stays attached (so the scene saves the data beside itself).
void ReadInto(vtkMRMLScene* scene, vtkMRMLStorableNode* node, const std::string& file)
{
  vtkSmartPointer<vtkMRMLStorageNode> storage;
  storage.TakeReference(node->CreateDefaultStorageNode());
  if (!storage)
  {
    throw Failure(std::string("no storage node for ") + node->GetClassName());
  }
  storage->SetFileName(file);
  if (!storage->ReadData(node))
  {
    throw Failure(storage->GetErrorMessage());
  }
  scene->AddNode(storage);
  node->SetAndObserveStorageNodeID(storage->GetID());
}

void Colour(vtkMRMLDisplayableNode* node, double r, double g, double b, double opacity)
{
  node->CreateDefaultDisplayNodes();
  if (vtkMRMLDisplayNode* d = node->GetDisplayNode())
  {
    d->SetColor(r, g, b);
    d->SetOpacity(opacity);
  }
}

// Four landmarks on the model: the vertices farthest along +/- its first two
// principal axes (the poles, and the lateral and medial borders).
void AddPrincipalLandmarks(vtkMRMLMarkupsFiducialNode* markups, vtkPolyData* poly)
{
  vtkPoints* pts = poly->GetPoints();
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (vtkIdType i = 0; i < pts->GetNumberOfPoints(); ++i)
  {
    double p[3];
    pts->GetPoint(i, p);
    mean += Eigen::Vector3d(p[0], p[1], p[2]);
  }
  mean /= static_cast<double>(pts->GetNumberOfPoints());
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (vtkIdType i = 0; i < pts->GetNumberOfPoints(); ++i)
  {
    double p[3];
    pts->GetPoint(i, p);
    Eigen::Vector3d d = Eigen::Vector3d(p[0], p[1], p[2]) - mean;
    cov += d * d.transpose();
  }
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov);
  const char* labels[4] = { "pole A", "pole B", "border A", "border B" };
  for (int k = 0; k < 4; ++k)
  {
    Eigen::Vector3d axis = eig.eigenvectors().col(2 - k / 2) * ((k % 2) ? -1.0 : 1.0);
    double best = -1e300;
    double bestP[3] = { 0, 0, 0 };
    for (vtkIdType i = 0; i < pts->GetNumberOfPoints(); ++i)
    {
      double p[3];
      pts->GetPoint(i, p);
      double s = (Eigen::Vector3d(p[0], p[1], p[2]) - mean).dot(axis);
      if (s > best)
      {
        best = s;
        std::copy(p, p + 3, bestP);
      }
    }
    markups->AddControlPoint(bestP, labels[k]);
  }
}

// A smooth, tool-like push of the kidney: one control point displaced.
void FillDeformation(vtkMRMLBSplineTransformNode* node, vtkPolyData* poly)
{
  double b[6];
  poly->GetBounds(b);
  const int size[3] = { 7, 7, 7 };
  double spacing[3], origin[3];
  for (int a = 0; a < 3; ++a)
  {
    // Cubic B-splines need one control point beyond the region on each side.
    spacing[a] = (b[2 * a + 1] - b[2 * a]) / (size[a] - 3);
    origin[a] = b[2 * a] - spacing[a];
  }
  const double identity[3][3] = { { 1, 0, 0 }, { 0, 1, 0 }, { 0, 0, 1 } };
  node->SetGrid(origin, spacing, identity, size);
  node->SetDisplacementAt(3, 3, 3, 0.0, 0.0, -6.0);
  node->SetDisplacementAt(3, 4, 3, 0.0, 0.0, -3.0);
}

std::string Fixed(double v, int digits)
{
  std::ostringstream s;
  s << std::fixed << std::setprecision(digits) << v;
  return s.str();
}

int Demo(const std::vector<std::string>& argv)
{
  Arguments args(argv, { "out", "data" }, { "json" });
  Output out(args.Flag("json"));
  fs::path data = args.Get("data", LAPNAV_DEFAULT_DATA_DIR);
  fs::path outDir = args.Get("out", "out/demo");
  auto need = [&](const std::string& rel) {
    fs::path p = data / rel;
    if (!fs::exists(p))
    {
      throw Failure("sample data missing: " + p.string() +
        " (the demo reads ../shared/data; see its README.md, or pass --data DIR)");
    }
    return p.string();
  };
  std::string ctFile = need("totalseg_ct/example_ct.nii.gz");
  std::string labelFile = need("totalseg_ct/example_seg_fast_force_split.nii.gz");
  std::string kidneyFile = need("sksvtk_kidney/kidney.vtk");
  std::string tumourFile = need("sksvtk_kidney/tumors.vtk");

  auto start = std::chrono::steady_clock::now();
  Progress progress("demo");
  vtkNew<vtkMRMLScene> scene;

  progress.Update(0.05, "CT");
  auto* ct = AddNode<vtkMRMLScalarVolumeNode>(scene, "CT");
  ReadInto(scene, ct, ctFile);
  ct->CreateDefaultDisplayNodes();

  progress.Update(0.20, "label map");
  vtkNew<vtkMRMLLabelMapVolumeNode> labels;
  vtkNew<vtkMRMLVolumeArchetypeStorageNode> labelStorage;
  labelStorage->SetFileName(labelFile);
  if (!labelStorage->ReadData(labels))
  {
    throw Failure(labelStorage->GetErrorMessage());
  }
  auto* segmentation = AddNode<vtkMRMLSegmentationNode>(scene, "TotalSegmentator");
  segmentation->CreateFromLabelMapVolume(labels, TotalSegmentatorNames);
  segmentation->CreateDefaultDisplayNodes();

  progress.Update(0.35, "models");
  auto* modelToTracker = AddNode<vtkMRMLLinearTransformNode>(scene, "ModelToTracker");
  vtkNew<vtkTransform> pose;
  pose->Translate(10.0, -5.0, 30.0);
  pose->RotateZ(20.0);
  pose->RotateX(-8.0);
  modelToTracker->SetMatrixTransformToParent(pose->GetMatrix());
  auto* deformation = AddNode<vtkMRMLBSplineTransformNode>(scene, "KidneyDeformation");
  deformation->SetAndObserveTransformNodeID(modelToTracker->GetID());

  auto* kidney = AddNode<vtkMRMLModelNode>(scene, "kidney");
  ReadInto(scene, kidney, kidneyFile);
  Colour(kidney, 0.85, 0.45, 0.35, 0.8);
  kidney->SetAndObserveTransformNodeID(deformation->GetID());
  FillDeformation(deformation, kidney->GetPolyData());

  auto* tumour = AddNode<vtkMRMLModelNode>(scene, "tumours");
  ReadInto(scene, tumour, tumourFile);
  Colour(tumour, 0.9, 0.85, 0.3, 1.0);
  tumour->SetAndObserveTransformNodeID(modelToTracker->GetID());

  auto* landmarks = AddNode<vtkMRMLMarkupsFiducialNode>(scene, "Landmarks");
  AddPrincipalLandmarks(landmarks, kidney->GetPolyData());
  landmarks->CreateDefaultDisplayNodes();
  landmarks->SetAndObserveTransformNodeID(modelToTracker->GetID());

  auto* cloud = AddNode<vtkMRMLPointCloudNode>(scene, "kidney vertices");
  cloud->SetPoints(kidney->GetPolyData()->GetPoints());
  cloud->SetNodeReferenceID("sourceModel", kidney->GetID());

  progress.Update(0.50, "saving");
  fs::create_directories(outDir);
  std::string sceneFile = (outDir / "scene.mrml").string();
  std::string bundleFile = (outDir / "scene.mrb").string();
  if (!scene->Commit(sceneFile))
  {
    throw Failure(scene->GetErrorMessage());
  }
  // The bundle is saved from a copy read back from the folder, so the scene
  // folder's file names stay as they are.
  progress.Update(0.65, "reloading");
  vtkNew<vtkMRMLScene> reloaded;
  if (!reloaded->Connect(sceneFile))
  {
    throw Failure(reloaded->GetErrorMessage());
  }
  mrmlcompare::Report folderReport = mrmlcompare::CompareScenes(scene, reloaded, 1e-6);

  progress.Update(0.80, "bundle");
  if (!reloaded->Commit(bundleFile))
  {
    throw Failure(reloaded->GetErrorMessage());
  }
  vtkNew<vtkMRMLScene> unbundled;
  if (!unbundled->Connect(bundleFile))
  {
    throw Failure(unbundled->GetErrorMessage());
  }
  mrmlcompare::Report bundleReport = mrmlcompare::CompareScenes(scene, unbundled, 1e-6);
  progress.Done();
  double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();

  // Summary.
  int dataFiles = 0;
  std::uintmax_t bytes = 0;
  for (const auto& e : fs::directory_iterator(outDir))
  {
    if (e.is_regular_file() && e.path().extension() != ".mrb" && e.path().filename() != "scene.mrml")
    {
      ++dataFiles;
      bytes += e.file_size();
    }
  }
  auto& doc = out.Document();
  out.Line("LapNav demo: the sample case from " + data.string());
  doc["data"] = data.string();
  doc["nodes"] = nlohmann::json::array();
  for (int i = 0; i < scene->GetNumberOfNodes(); ++i)
  {
    vtkMRMLNode* n = scene->GetNthNode(i);
    std::string summary = n->GetContentSummary();
    if (summary.empty() || vtkMRMLStorageNode::SafeDownCast(n))
    {
      continue;
    }
    std::ostringstream line;
    line << "  " << std::left << std::setw(18) << n->GetName() << std::setw(18) << n->GetNodeTagName() << summary;
    out.Line(line.str());
    doc["nodes"].push_back({ { "name", n->GetName() }, { "tag", n->GetNodeTagName() }, { "content", summary } });
  }
  out.Line("Transform hierarchy: World <- ModelToTracker (linear) <- KidneyDeformation (B-spline) <- kidney;");
  out.Line("                     ModelToTracker <- tumours, Landmarks");
  out.Line("Saved " + sceneFile + " (" + std::to_string(scene->GetNumberOfNodes()) + " nodes, " +
    std::to_string(dataFiles) + " data files, " + Fixed(bytes / (1024.0 * 1024.0), 1) + " MiB) and " + bundleFile);
  auto describe = [&](const std::string& what, const mrmlcompare::Report& r) {
    out.Line("Reloaded " + what + ": " + std::to_string(r.NodesCompared) + " nodes compared, max coordinate difference " +
      Fixed(r.MaxCoordinateDifference, 9) + " mm, max voxel difference " + Fixed(r.MaxVoxelDifference, 0) + " -> " +
      (r.Identical() ? "identical" : "DIFFERENT"));
    for (const std::string& d : r.Differences)
    {
      out.Line("  difference: " + d);
    }
    doc[what] = { { "nodesCompared", r.NodesCompared }, { "maxCoordinateDifferenceMm", r.MaxCoordinateDifference },
      { "maxVoxelDifference", r.MaxVoxelDifference }, { "identical", r.Identical() }, { "differences", r.Differences } };
  };
  describe("folder", folderReport);
  describe("bundle", bundleReport);
  out.Line("Open it with: lapnav scene info " + sceneFile + "   (or in 3D Slicer: File > Add Data)");
  out.Line("Done in " + Fixed(seconds, 1) + " s.");
  doc["sceneFile"] = sceneFile;
  doc["bundleFile"] = bundleFile;
  doc["seconds"] = seconds;
  out.Finish();
  return folderReport.Identical() && bundleReport.Identical() ? ExitSuccess : ExitFailure;
}
} // namespace

static std::vector<Command> DemoCommands()
{
  return {
    { "demo", "run the pipeline on the bundled sample case (no hardware needed)",
      "Usage: lapnav demo [--out DIR] [--data DIR] [--json]\n\n"
      "Builds a scene from the sample case in ../shared/data (CT, label map as a segmentation,\n"
      "kidney and tumour models, landmarks, the kidney's vertices as a point cloud, a linear and a\n"
      "B-spline transform in a hierarchy), saves it to DIR/scene.mrml (default out/demo) and\n"
      "DIR/scene.mrb, reloads both and compares every node with the original (coordinates to\n"
      "1e-6 mm, voxel values exactly). Exit 1 if anything differs.",
      Demo },
  };
}
LAPNAV_REGISTER_COMMANDS(DemoCommands);
} // namespace cli
} // namespace lapnav
