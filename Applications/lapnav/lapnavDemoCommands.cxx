// `lapnav demo`: the README's main job. With no hardware it builds the sample
// case from ../shared/data as a scene (CT, its label map as a segmentation,
// the kidney and tumour models, landmarks, the model's vertices as the moving
// point cloud, a linear and a B-spline transform in a hierarchy), saves it as
// a scene folder and as a .mrb bundle, reloads both and checks that every
// node came back identical. Then the OR workflow: the left kidney's model
// from the CT's label map, its pole targets, and a simulated OR session
// (primary registration, fiducial storage, secondary registration) played
// through the Registration module's workflow logic into the same scene,
// with a report (HTML, TRE per target, a 3-D picture).
#include "lapnavCLI.h"
#include "lapnavWorkflowSession.h"

#include "vtkSlicerRegistrationWorkflowLogic.h"
#if __has_include("vtkSlicerSegmentationLogic.h")
#include "vtkSlicerSegmentationLogic.h"
#define LAPNAV_DEMO_HAS_SEGMENTATION_LOGIC 1
#endif

#include "OffScreenPicture.h"
#include "RegistrationTypes.h"
#include "ReportPictures.h"
#include "SamplePlayer.h"
#include "Statistics.h"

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
#include "vtkMRMLScriptedModuleNode.h"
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


int Demo(const std::vector<std::string>& argv)
{
  Arguments args(argv, { "out", "data", "seed", "deformation" }, { "json", "openigtlink", "ffd" });
  Output out(args.Flag("json"));
  const int seed = args.GetInt("seed", 1);
  if (seed < 1)
  {
    throw UsageError("--seed must be a positive integer, got " + args.Get("seed"));
  }
  // --ffd: the organ is pushed after the resection (--deformation mm at the
  // incision, default 6) and traced again; the FFD refines the secondary registration.
  const bool ffd = args.Flag("ffd");
  const double pushMm = args.GetDouble("deformation", ffd ? 6.0 : 0.0);
  if (!std::isfinite(pushMm) || pushMm < 0.0 || pushMm > 30.0)
  {
    throw UsageError("--deformation must be in [0, 30] mm, got " + args.Get("deformation"));
  }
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

  // The OR workflow on the CT's own kidney: its model from the label map,
  // the pole targets, and one simulated OR session.
  progress.Update(0.40, "kidney from the CT");
  vtkMRMLModelNode* orKidney = nullptr;
  std::string orKidneySource;
#ifdef LAPNAV_DEMO_HAS_SEGMENTATION_LOGIC
  {
    vtkNew<vtkSlicerSegmentationLogic> segmentationLogic;
    segmentationLogic->SetMRMLScene(scene);
    std::string leftKidney;
    for (const std::string& id : segmentation->GetSegmentIDs())
    {
      if (segmentation->GetSegment(id)->Name == "kidney_left")
      {
        leftKidney = id;
      }
    }
    if (!leftKidney.empty())
    {
      orKidney = segmentationLogic->ExportSegmentsToModels(segmentation, {}, { leftKidney }).at(0);
      orKidney->SetName("kidney_left (CT)");
      orKidneySource = "the CT's kidney_left segment (closed surface)";
    }
  }
#endif
  if (!orKidney)
  {
    // Without the segmentation module: the sample kidney model stands in.
    orKidney = AddNode<vtkMRMLModelNode>(scene, "kidney (OR)");
    vtkNew<vtkPolyData> copy;
    copy->DeepCopy(kidney->GetPolyData());
    orKidney->SetAndObservePolyData(copy);
    Colour(orKidney, 0.85, 0.45, 0.35, 0.8);
    orKidneySource = "the sample kidney model";
  }
  progress.Update(0.45, "OR session");
  const StudyCase study = PrepareStudyCase(orKidney->GetPolyData(), nullptr);
  lapnav::simulation::SessionOptions sessionOptions;
  sessionOptions.Seed = static_cast<std::uint64_t>(seed);
  sessionOptions.Deformation.Amplitude = pushMm;
  sessionOptions.Deformation.TracePoints = ffd ? 400 : 0;
  vtkNew<vtkSlicerRegistrationWorkflowLogic> workflow;
  // --openigtlink: the simulated tracker is served on loopback and the
  // session read back through the OR's OpenIGTLink client. The player owns
  // the server: it stops, and the port closes, when it goes out of scope,
  // also when the session throws.
  std::string transport = "simulated tracked-tool source (in process)";
  nlohmann::json transportJson = { { "kind", "inProcess" } };
  ParticipantResult session;
  if (args.Flag("openigtlink"))
  {
    std::unique_ptr<lapnav::simulation::OpenIGTLinkSamplePlayer> player;
    try
    {
      player = std::make_unique<lapnav::simulation::OpenIGTLinkSamplePlayer>();
    }
    catch (const std::exception& e)
    {
      throw Failure(std::string("--openigtlink: ") + e.what());
    }
    session = RunParticipant(scene, orKidney, study, sessionOptions, 1, workflow, player.get());
    player->Stop();
    transport = player->Description() + ", " + std::to_string(player->MessagesReceived()) + " messages (" +
      std::to_string(player->MessagesSent()) + " sent; TRANSFORM per pose, STRING Pedal pressed/released per stroke)";
    transportJson = { { "kind", "openigtlink" }, { "host", "127.0.0.1" }, { "port", player->Port() },
      { "messagesSent", player->MessagesSent() }, { "messagesReceived", player->MessagesReceived() } };
  }
  else
  {
    session = RunParticipant(scene, orKidney, study, sessionOptions, 1, workflow);
  }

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
    line << "  " << std::left << std::setw(23) << n->GetName() << std::setw(18) << n->GetNodeTagName() << summary;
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
  // The OR session's summary and report.
  auto meanMax = [](const std::vector<double>& v) {
    lapnav::metrics::Summary s = lapnav::metrics::Summarize(v);
    return "mean " + Fixed(s.Mean, 2) + " mm, max " + Fixed(s.Maximum, 2) + " mm";
  };
  std::vector<double> increase;
  for (size_t i = 0; i < session.TreSecondary.size(); ++i)
  {
    increase.push_back(session.TreSecondary[i] - session.TrePrimary[i]);
  }
  out.Line("Simulated OR session (seed " + std::to_string(seed) + ") on " + orKidneySource + ", " + std::to_string(study.Targets.size()) +
    " pole targets:");
  out.Line("  tracker:        " + transport);
  out.Line("  1-2 landmarks:  4 acquired in " + Fixed(session.TctLandmarks, 0) + " s; initial alignment FRE " +
    Fixed(session.FreInitial, 2) + " mm; TRE " + meanMax(session.TreInitial));
  out.Line("  3   surface:    " + std::to_string(session.SurfacePoints) + " points in " + Fixed(session.TctSurface, 0) +
    " s; primary (ICP) RMS " + Fixed(session.IcpRms, 2) + " mm; TRE " + meanMax(session.TrePrimary));
  out.Line("  4   fiducials:  4 recorded in " + Fixed(session.TctFiducials, 0) +
    " s and stored in model coordinates");
  out.Line("  5   secondary:  re-acquired in " + Fixed(session.TctSecondary, 0) + " s; FRE " +
    Fixed(session.FreSecondary, 2) + " mm; TRE " + meanMax(session.TreSecondary));
  if (session.Refined)
  {
    out.Line("  5b  FFD refinement: " + std::to_string(session.RefinementPoints) + " points traced after a " +
      Fixed(pushMm, 1) + " mm push in " + Fixed(session.TctRefinement, 0) + " s; surface RMSE " +
      Fixed(session.RefinementRmseBefore, 2) + " -> " + Fixed(session.RefinementRmseAfter, 2) + " mm, min det J " +
      Fixed(session.RefinementMinimumJacobian, 2) + "; TRE " + meanMax(session.TreRefined));
  }
  else if (pushMm > 0.0)
  {
    out.Line("  (the organ was pushed " + Fixed(pushMm, 1) + " mm after the resection; the secondary TRE is "
             "measured against the pushed targets)");
  }
  out.Line("  TRE increase primary -> secondary: " + Fixed(lapnav::metrics::Mean(increase), 2) +
    " mm (Fitzpatrick predicts an RMS secondary error of " + Fixed(session.MeanPredicted, 2) +
    " mm from fiducial noise alone)");
  if (session.Refined)
  {
    doc["refinement"] = { { "deformationMm", pushMm }, { "surfacePoints", session.RefinementPoints },
      { "rmseBefore", session.RefinementRmseBefore }, { "rmseAfter", session.RefinementRmseAfter },
      { "minimumJacobianDeterminant", session.RefinementMinimumJacobian }, { "tctSeconds", session.TctRefinement },
      { "tre", session.TreRefined } };
  }
  doc["session"] = { { "model", orKidneySource }, { "seed", seed }, { "transport", transportJson },
    { "deformationMm", pushMm },
    { "targets", study.TargetLabels },
    { "tre", { { "initialAlignment", session.TreInitial }, { "primary", session.TrePrimary },
               { "secondary", session.TreSecondary } } },
    { "predictedSecondaryRms", session.MeanPredicted }, { "fre", { { "initialAlignment", session.FreInitial },
                                                                  { "secondary", session.FreSecondary } } },
    { "icpRms", session.IcpRms }, { "surfacePoints", session.SurfacePoints },
    { "tctSeconds", { { "landmarks", session.TctLandmarks }, { "surface", session.TctSurface },
                      { "fiducials", session.TctFiducials }, { "secondary", session.TctSecondary } } } };
  const fs::path reportDir = outDir / "report";
  fs::create_directories(reportDir);
  std::vector<std::string> pictures;
  std::string why;
  if (lapnav::pictures::OffScreenRenderingAvailable(&why))
  {
    lapnav::simulation::WriteBarPlot((reportDir / "tre_per_target.png").string(),
      "TRE per target: initial alignment, primary and secondary registration", "target", "TRE (mm)",
      study.TargetLabels,
      { { "initial alignment", session.TreInitial, { 31, 119, 180 } },
        { "primary (ICP)", session.TrePrimary, { 255, 127, 14 } },
        { "secondary", session.TreSecondary, { 44, 160, 44 } } },
      1000, 500);
    // The secondary registration's view: model, stored fiducials and targets
    // where it puts them, the true targets, and the traced surface points.
    const Eigen::Matrix4d secondary = workflow->GetSecondaryRegistration();
    const Eigen::Matrix4d carry = secondary * workflow->GetPrimaryRegistration().inverse();
    vtkNew<vtkPolyData> placed;
    placed->DeepCopy(orKidney->GetPolyData());
    for (vtkIdType i = 0; i < placed->GetNumberOfPoints(); ++i)
    {
      double p[3];
      placed->GetPoint(i, p);
      Eigen::Vector3d q = lapnav::registration::TransformPoint(secondary, Eigen::Vector3d(p[0], p[1], p[2]));
      placed->GetPoints()->SetPoint(i, q.data());
    }
    auto* truthNode = vtkMRMLLinearTransformNode::SafeDownCast(
      workflow->GetParameterNode()->GetNodeReference(vtkSlicerRegistrationWorkflowLogic::TrueSecondaryRole()));
    vtkNew<vtkMatrix4x4> truthMatrix;
    truthNode->GetMatrixTransformToParent(truthMatrix);
    Eigen::Matrix4d truth;
    for (int r = 0; r < 4; ++r)
    {
      for (int c = 0; c < 4; ++c)
      {
        truth(r, c) = truthMatrix->GetElement(r, c);
      }
    }
    auto pointsOf = [](vtkMRMLNode* node) {
      lapnav::registration::Points points;
      auto* list = vtkMRMLMarkupsFiducialNode::SafeDownCast(node);
      for (int i = 0; list && i < list->GetNumberOfControlPoints(); ++i)
      {
        double p[3];
        list->GetNthControlPointPosition(i, p);
        points.push_back(Eigen::Vector3d(p[0], p[1], p[2]));
      }
      return points;
    };
    lapnav::registration::Points surfacePoints;
    auto* traced = vtkMRMLPointCloudNode::SafeDownCast(
      workflow->GetNode(vtkSlicerRegistrationWorkflowLogic::SurfacePointsRole()));
    for (vtkIdType i = 0; i < traced->GetNumberOfPoints(); ++i)
    {
      double p[3];
      traced->GetPoint(i, p);
      surfacePoints.push_back(lapnav::registration::TransformPoint(carry, Eigen::Vector3d(p[0], p[1], p[2])));
    }
    lapnav::simulation::WriteScenePicture((reportDir / "scene_3d.png").string(), placed,
      { { lapnav::registration::TransformPoints(
            secondary, pointsOf(workflow->GetNode(vtkSlicerRegistrationWorkflowLogic::StoredFiducialsRole()))),
          { 0.1, 0.3, 0.9 }, 2.5 },
        { lapnav::registration::TransformPoints(secondary, study.Targets), { 0.1, 0.7, 0.1 }, 2.0 },
        { lapnav::registration::TransformPoints(truth, study.Targets), { 0.9, 0.1, 0.1 }, 1.2 },
        { surfacePoints, { 0.95, 0.8, 0.2 }, 0.7 } },
      "secondary registration: model, stored fiducials (blue), targets (green), true targets (red), traced points "
      "(yellow)");
    pictures = { "tre_per_target.png", "scene_3d.png" };
  }
  std::ostringstream html;
  html << "<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>LapNav demo</title>"
          "<style>body{font-family:sans-serif;max-width:62em;margin:2em auto}td,th{padding:2px 8px}"
          "img{max-width:100%}</style></head><body>\n<h1>LapNav demo: simulated OR session</h1>\n<p>Model: "
       << orKidneySource << ". Scene: <code>scene.mrml</code> (open with <code>lapnav scene info</code>).</p>\n"
       << "<table border=\"1\"><tr><th>target</th><th>TRE IA (mm)</th><th>TRE ICP (mm)</th><th>TRE SR (mm)</th>"
          "<th>predicted SR (mm)</th></tr>\n";
  for (size_t i = 0; i < study.TargetLabels.size(); ++i)
  {
    html << "<tr><td>" << study.TargetLabels[i] << "</td><td>" << Fixed(session.TreInitial[i], 2) << "</td><td>"
         << Fixed(session.TrePrimary[i], 2) << "</td><td>" << Fixed(session.TreSecondary[i], 2) << "</td><td>"
         << (i < session.PredictedSecondary.size() ? Fixed(session.PredictedSecondary[i], 2) : "") << "</td></tr>\n";
  }
  html << "</table>\n<p>TCT: landmarks " << Fixed(session.TctLandmarks, 0) << " s, surface "
       << Fixed(session.TctSurface, 0) << " s, fiducials " << Fixed(session.TctFiducials, 0) << " s, secondary "
       << Fixed(session.TctSecondary, 0) << " s (simulated clock).</p>\n";
  for (const std::string& p : pictures)
  {
    html << "<p><img src=\"" << p << "\" alt=\"" << p << "\"></p>\n";
  }
  if (pictures.empty())
  {
    html << "<p>No pictures: " << why << "</p>\n";
  }
  html << "</body></html>\n";
  const std::string reportFile = (reportDir / "report.html").string();
  WriteTextAtomically(reportFile, html.str());
  out.Line("Report: " + reportFile + (pictures.empty() ? " (no pictures: " + why + ")" :
                                                        " with " + std::to_string(pictures.size()) + " pictures"));
  doc["report"] = reportFile;
  doc["pictures"] = pictures;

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
      "Usage: lapnav demo [--out DIR] [--data DIR] [--seed N] [--openigtlink] [--ffd] [--deformation MM] [--json]\n\n"
      "Builds a scene from the sample case in ../shared/data (CT, label map as a segmentation,\n"
      "kidney and tumour models, landmarks, the kidney's vertices as a point cloud, a linear and a\n"
      "B-spline transform in a hierarchy), saves it to DIR/scene.mrml (default out/demo) and\n"
      "DIR/scene.mrb, reloads both and compares every node with the original (coordinates to\n"
      "1e-6 mm, voxel values exactly). Exit 1 if anything differs. Before saving, it makes the left\n"
      "kidney's model from the CT's label map and its pole targets, and plays a simulated OR session\n"
      "(landmarks, initial alignment, surface tracing, ICP, fiducial storage, secondary registration)\n"
      "through the registration workflow into the scene; DIR/report/report.html shows the TRE per\n"
      "target (pictures need an X display: scripts/demo runs under xvfb-run).\n\n"
      "  --seed N       the simulated session's seed (default 1)\n"
      "  --openigtlink  serve the simulated tracker over OpenIGTLink on 127.0.0.1 (an ephemeral\n"
      "                 port) and read the session back through the OR's OpenIGTLink client:\n"
      "                 one TRANSFORM message per pose, a STRING 'Pedal' pressed/released around\n"
      "                 each stroke. Same seed, same TREs as without it (to 1e-4 mm: poses travel\n"
      "                 as float32). The server stops when the demo ends.\n"
      "  --ffd          after the secondary registration the organ is pushed (--deformation, default\n"
      "                 6 mm at the incision), 400 surface points are traced again, and the FFD\n"
      "                 refines the secondary registration (TRE against the pushed targets)\n"
      "  --deformation MM  the post-resection push (0-30 mm); without --ffd the rigid secondary\n"
      "                 registration is measured against the pushed targets",
      Demo },
  };
}
LAPNAV_REGISTER_COMMANDS(DemoCommands);
} // namespace cli
} // namespace lapnav
