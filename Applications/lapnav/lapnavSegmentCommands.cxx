// `lapnav segment`: the researcher workstation on the command line. From a CT
// and seed clicks (or from an existing label map) it writes, through the
// Segmentation module logic, the label map, one closed-surface model per
// segment (and optionally all merged), the study targets and the model's
// vertices as a point cloud, and a scene (.mrml) that `lapnav scene info`
// and Slicer read.
#include "lapnavCLI.h"

#include "vtkSlicerSegmentationLogic.h"
#include "vtkSlicerSegmentationPicture.h"

#include "LabelMapSurface.h"

#include "vtkMRMLLabelMapVolumeNode.h"
#include "vtkMRMLMarkupsFiducialNode.h"
#include "vtkMRMLModelNode.h"
#include "vtkMRMLModelStorageNode.h"
#include "vtkMRMLPointCloudNode.h"
#include "vtkMRMLScalarVolumeNode.h"
#include "vtkMRMLScene.h"
#include "vtkMRMLSegmentationNode.h"
#include "vtkMRMLStorageNode.h"

#include <vtkCallbackCommand.h>
#include <vtkCommand.h>
#include <vtkNew.h>
#include <vtkPolyData.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <sstream>

namespace seg = lapnav::segmentation;
namespace fs = std::filesystem;

namespace lapnav
{
namespace cli
{
namespace
{

std::vector<double> Numbers(const std::string& text, size_t count, const std::string& option)
{
  std::vector<double> values;
  std::stringstream in(text);
  std::string item;
  while (std::getline(in, item, ','))
  {
    size_t used = 0;
    double v = 0.0;
    try
    {
      v = std::stod(item, &used);
    }
    catch (const std::exception&)
    {
      used = 0;
    }
    if (used == 0 || used != item.size() || !std::isfinite(v))
      throw UsageError("option --" + option + " expects " + std::to_string(count) + " comma-separated numbers, not '" + text + "'");
    values.push_back(v);
  }
  if (values.size() != count)
    throw UsageError("option --" + option + " expects " + std::to_string(count) + " comma-separated numbers, not '" + text + "'");
  return values;
}

Eigen::Vector3d Point(const std::string& text, const std::string& option)
{
  const auto v = Numbers(text, 3, option);
  return { v[0], v[1], v[2] };
}

std::string SafeFileName(const std::string& name)
{
  std::string s = name;
  for (char& c : s)
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-' || c == '.'))
      c = '_';
  return s.empty() ? "segment" : s;
}

struct ProgressForwarder
{
  Progress Bar;
  vtkNew<vtkCallbackCommand> Command;
  vtkSlicerSegmentationLogic* Logic;
  ProgressForwarder(vtkSlicerSegmentationLogic* logic, const std::string& task)
    : Bar(task)
    , Logic(logic)
  {
    this->Command->SetClientData(this);
    this->Command->SetCallback([](vtkObject*, unsigned long, void* clientData, void* callData) {
      auto* self = static_cast<ProgressForwarder*>(clientData);
      self->Bar.Update(*static_cast<double*>(callData), self->Logic->GetProgressStage());
    });
    logic->AddObserver(vtkCommand::ProgressEvent, this->Command);
  }
};

// Gives `node` a storage node writing `dir/file`, so that the scene's Commit
// writes it there in that format.
void StoreAs(vtkMRMLScene* scene, vtkMRMLStorableNode* node, const fs::path& dir, const std::string& file)
{
  vtkSmartPointer<vtkMRMLStorageNode> storage;
  storage.TakeReference(node->CreateDefaultStorageNode());
  if (!storage)
    throw Failure(std::string("no storage node for ") + node->GetClassName());
  storage->SetFileName((dir / file).string());
  scene->AddNode(storage);
  node->SetAndObserveStorageNodeID(storage->GetID());
}

struct CommonOptions
{
  fs::path OutDir;
  std::string Format = "vtp";
  bool Merged = false;
  seg::ClosedSurfaceOptions Surface;
  seg::PoleTargetOptions Targets;
  std::string KidneySegment; ///< "" = by rule (seeded segment / first name with "kidney")
  std::string TumourSegment;
  std::string Picture; ///< PNG of the models over a CT slice, or ""
};

CommonOptions ReadCommonOptions(const Arguments& args)
{
  CommonOptions c;
  c.OutDir = args.Required("out");
  c.Format = args.Get("format", "vtp");
  const std::vector<std::string> formats = { "vtp", "vtk", "stl", "obj", "ply" };
  if (std::find(formats.begin(), formats.end(), c.Format) == formats.end())
    throw UsageError("option --format expects vtp, vtk, stl, obj or ply, not '" + c.Format + "'");
  c.Merged = args.Flag("merged");
  c.Surface.SmoothingFactor = args.GetDouble("smoothing", 0.5);
  c.Surface.DecimationFactor = args.GetDouble("decimation", 0.0);
  if (!(c.Surface.SmoothingFactor >= 0.0 && c.Surface.SmoothingFactor <= 1.0))
    throw UsageError("option --smoothing expects a factor in [0, 1]");
  if (!(c.Surface.DecimationFactor >= 0.0 && c.Surface.DecimationFactor < 1.0))
    throw UsageError("option --decimation expects a fraction in [0, 1)");
  c.Targets.DepthBelowSurface = args.GetDouble("target-depth", 10.0);
  c.Targets.DistanceFromPoleTip = args.GetDouble("target-distance", 20.0);
  c.KidneySegment = args.Get("kidney");
  c.TumourSegment = args.Get("tumour");
  c.Picture = args.Get("picture");
  return c;
}

// Models, targets, point cloud, scene; shared by both forms of the command.
int Finish(vtkMRMLScene* scene, vtkSlicerSegmentationLogic* logic, vtkMRMLSegmentationNode* segmentation,
  vtkMRMLScalarVolumeNode* ct, const CommonOptions& c, Output& out)
{
  std::error_code error;
  fs::create_directories(c.OutDir, error);
  if (error)
    throw Failure("cannot create the output folder " + c.OutDir.string() + ": " + error.message());

  vtkNew<vtkMRMLLabelMapVolumeNode> labelMap;
  labelMap->SetName((std::string(segmentation->GetName()) + "-label").c_str());
  segmentation->ExportToLabelMapVolume(labelMap);
  scene->AddNode(labelMap);
  StoreAs(scene, labelMap, c.OutDir, SafeFileName(labelMap->GetName()) + ".nrrd");
  StoreAs(scene, segmentation, c.OutDir, SafeFileName(segmentation->GetName()) + ".seg.nrrd");

  const std::vector<vtkMRMLModelNode*> models = logic->ExportSegmentsToModels(segmentation, c.Surface);
  const double voxelVolume = seg::VoxelVolume(vtkSlicerSegmentationLogic::GetIJKToRAS(segmentation->GetGeometry()));
  out.Line("Models (closed surfaces, smoothing " + Fixed(c.Surface.SmoothingFactor, 2) + "):");
  nlohmann::json modelsJson = nlohmann::json::array();
  vtkMRMLModelNode* kidney = nullptr;
  vtkMRMLModelNode* tumour = nullptr;
  for (vtkMRMLModelNode* model : models)
  {
    const std::string name = model->GetName();
    const std::string id = model->GetAttribute("Segmentation.SegmentID");
    const double labelVolume = segmentation->GetSegmentVoxelCount(id) * voxelVolume;
    const double surfaceVolume = seg::EnclosedVolume(model->GetPolyData());
    const std::string file = SafeFileName(name) + "." + c.Format;
    StoreAs(scene, model, c.OutDir, file);
    out.Line("  " + name + ": " + std::to_string(model->GetNumberOfPoints()) + " points, " +
      std::to_string(model->GetPolyData()->GetNumberOfPolys()) + " triangles, " + Fixed(surfaceVolume / 1000.0, 2) +
      " mL enclosed (label " + Fixed(labelVolume / 1000.0, 2) + " mL, " +
      Fixed(100.0 * (surfaceVolume - labelVolume) / labelVolume, 2) + " %) -> " + file);
    modelsJson.push_back({ { "name", name }, { "file", (c.OutDir / file).string() },
      { "points", model->GetNumberOfPoints() }, { "triangles", model->GetPolyData()->GetNumberOfPolys() },
      { "enclosedVolumeMl", surfaceVolume / 1000.0 }, { "labelVolumeMl", labelVolume / 1000.0 } });
    const bool isKidney = c.KidneySegment.empty() ? name.find("kidney") != std::string::npos : name == c.KidneySegment;
    if (isKidney && !kidney)
      kidney = model;
    const bool isTumour = c.TumourSegment.empty() ? (name.find("tumo") != std::string::npos) : name == c.TumourSegment;
    if (isTumour && !tumour)
      tumour = model;
  }
  out.Document()["models"] = modelsJson;
  if (!c.KidneySegment.empty() && !kidney)
    throw Failure("no segment named '" + c.KidneySegment + "' for --kidney");
  if (!c.TumourSegment.empty() && !tumour)
    throw Failure("no segment named '" + c.TumourSegment + "' for --tumour");
  if (c.Merged)
  {
    vtkMRMLModelNode* merged = logic->MergeModels(models, "merged");
    StoreAs(scene, merged, c.OutDir, "merged." + c.Format);
    out.Line("  merged: " + std::to_string(merged->GetPolyData()->GetNumberOfPolys()) + " triangles -> merged." + c.Format);
    out.Document()["merged"] = (c.OutDir / ("merged." + c.Format)).string();
  }

  vtkMRMLMarkupsFiducialNode* targets = nullptr;
  if (kidney)
  {
    try
    {
      targets = logic->CreateStudyTargets(kidney, tumour, c.Targets, "Targets");
    }
    catch (const std::runtime_error& e)
    {
      // The models are still worth having: say why the targets are missing and go on.
      std::cerr << "lapnav segment: warning: no study targets: " << e.what() << "\n";
      out.Document()["targetsError"] = e.what();
    }
  }
  if (targets)
  {
    StoreAs(scene, targets, c.OutDir, "Targets.mrk.json");
    out.Line("Targets (" + std::string(kidney->GetName()) + ", " + Fixed(c.Targets.DepthBelowSurface, 1) + " mm deep, " +
      Fixed(c.Targets.DistanceFromPoleTip, 1) + " mm from each pole tip; RAS mm) -> Targets.mrk.json:");
    nlohmann::json targetsJson = nlohmann::json::array();
    for (int n = 0; n < targets->GetNumberOfControlPoints(); ++n)
    {
      double p[3];
      targets->GetNthControlPointPosition(n, p);
      out.Line("  " + targets->GetNthControlPointLabel(n) + ": " + Fixed(p[0], 1) + ", " + Fixed(p[1], 1) + ", " + Fixed(p[2], 1));
      targetsJson.push_back({ { "label", targets->GetNthControlPointLabel(n) }, { "position", { p[0], p[1], p[2] } } });
    }
    out.Document()["targets"] = targetsJson;
    vtkMRMLPointCloudNode* cloud = logic->CreatePointCloudFromModel(kidney, std::string(kidney->GetName()) + " vertices");
    const std::string cloudFile = SafeFileName(cloud->GetName()) + ".vtp";
    StoreAs(scene, cloud, c.OutDir, cloudFile);
    out.Line("Point cloud: " + std::to_string(cloud->GetNumberOfPoints()) + " vertices of " + kidney->GetName() + " -> " + cloudFile);
    out.Document()["pointCloud"] = (c.OutDir / cloudFile).string();
  }
  else if (!kidney)
  {
    out.Line("Targets: none (no kidney segment; name one with --kidney)");
  }

  if (!c.Picture.empty())
  {
    if (!ct)
      throw Failure("--picture needs the CT (give --ct with --labels)");
    lapnav::segmentation::WriteSegmentationPicture(ct, models, targets, c.Picture);
    out.Line("Picture: " + c.Picture);
    out.Document()["picture"] = c.Picture;
  }

  const std::string sceneFile = (c.OutDir / "scene.mrml").string();
  if (!scene->Commit(sceneFile))
    throw Failure(scene->GetErrorMessage());
  out.Line("Scene: " + sceneFile);
  out.Document()["scene"] = sceneFile;
  out.Finish();
  return ExitSuccess;
}

const std::set<std::string> CommonValueOptions = { "out", "format", "smoothing", "decimation", "target-depth",
  "target-distance", "kidney", "tumour", "picture" };

int SegmentCommand(const std::vector<std::string>& argv)
{
  std::set<std::string> values = CommonValueOptions;
  values.insert({ "ct", "seed", "background", "method", "organ", "hu-min", "hu-max", "roi", "name", "labels", "label",
    "seed-radius", "names" });
  Arguments args(argv, values, { "contrast", "merged", "json" });
  if (!args.Positionals().empty())
    throw UsageError("unexpected argument '" + args.Positionals()[0] + "'");
  if (!args.Has("ct") && !args.Has("labels"))
    throw UsageError("give --ct (with --seed) or --labels");
  const CommonOptions common = ReadCommonOptions(args);
  Output out(args.Flag("json"));

  vtkNew<vtkMRMLScene> scene;
  vtkNew<vtkSlicerSegmentationLogic> logic;
  logic->SetMRMLScene(scene);
  ProgressForwarder progress(logic, "segment");

  if (args.Has("labels"))
  {
    for (const char* o : { "seed", "background", "method", "organ", "hu-min", "hu-max", "roi", "seed-radius" })
      if (args.Has(o))
        throw UsageError(std::string("option --") + o + " needs --ct, not --labels");
    std::map<int, std::string> names;
    for (const std::string& item : args.GetAll("label"))
    {
      const size_t eq = item.find('=');
      int value = 0;
      size_t used = 0;
      try
      {
        value = std::stoi(item.substr(0, eq), &used);
      }
      catch (const std::exception&)
      {
        used = 0;
      }
      if (eq == std::string::npos || used != eq || eq + 1 >= item.size() || value <= 0)
        throw UsageError("option --label expects VALUE=NAME with a positive VALUE, not '" + item + "'");
      names[value] = item.substr(eq + 1);
    }
    const std::string scheme = args.Get("names", "totalsegmentator");
    if (scheme != "totalsegmentator" && scheme != "kits")
      throw UsageError("option --names expects totalsegmentator or kits, not '" + scheme + "'");
    const std::map<int, std::string> defaults = scheme == "kits" ? vtkSlicerSegmentationLogic::KiTSNames()
                                                                 : vtkSlicerSegmentationLogic::TotalSegmentatorNames();
    vtkMRMLScalarVolumeNode* labels = logic->LoadVolume(args.Get("labels"), "labels", true);
    vtkMRMLSegmentationNode* segmentation =
      logic->ImportLabelMap(labels, names.empty() ? defaults : names, "Segmentation");
    // Named labels must exist; with names given, the others are dropped.
    if (!names.empty())
    {
      for (const auto& [value, name] : names)
        if (segmentation->GetSegmentIdByLabelValue(value).empty() ||
          segmentation->GetSegmentVoxelCount(segmentation->GetSegmentIdByLabelValue(value)) == 0)
          throw Failure("empty label " + std::to_string(value) + " (" + name + "): no voxel of " + args.Get("labels") + " has this value");
      for (const std::string& id : segmentation->GetSegmentIDs())
        if (names.count(segmentation->GetSegment(id)->LabelValue) == 0)
          segmentation->RemoveSegment(id);
    }
    scene->RemoveNode(labels);
    vtkMRMLScalarVolumeNode* ct = args.Has("ct") ? logic->LoadVolume(args.Get("ct"), "CT") : nullptr;
    out.Line("Imported " + std::to_string(segmentation->GetNumberOfSegments()) + " segments from " + args.Get("labels"));
    out.Document()["segments"] = segmentation->GetNumberOfSegments();
    return Finish(scene, logic, segmentation, ct, common, out);
  }

  if (args.Has("label") || args.Has("names"))
    throw UsageError("options --label and --names need --labels");
  const std::vector<std::string> seeds = args.GetAll("seed");
  if (seeds.empty())
    throw UsageError("--ct needs at least one --seed x,y,z (RAS mm inside the organ)");
  const std::string organ = args.Get("organ", "kidney");
  seg::SeededSegmentationOptions options;
  try
  {
    options = seg::SegmentationPreset(organ, args.Flag("contrast"));
    options.Method = seg::SegmentationMethodFromName(args.Get("method", "random-walker"));
  }
  catch (const std::invalid_argument& e)
  {
    throw UsageError(e.what());
  }
  for (const std::string& s : seeds)
    options.ForegroundSeeds.push_back(Point(s, "seed"));
  for (const std::string& s : args.GetAll("background"))
    options.BackgroundSeeds.push_back(Point(s, "background"));
  options.HuMinimum = args.GetDouble("hu-min", options.HuMinimum);
  options.HuMaximum = args.GetDouble("hu-max", options.HuMaximum);
  options.SeedRadius = args.GetDouble("seed-radius", options.SeedRadius);
  if (args.Has("roi"))
  {
    const auto r = Numbers(args.Get("roi"), 6, "roi");
    options.HasRoi = true;
    options.Roi.Minimum = Eigen::Vector3d(r[0], r[2], r[4]);
    options.Roi.Maximum = Eigen::Vector3d(r[1], r[3], r[5]);
  }
  const std::string name = args.Get("name", organ);

  vtkMRMLScalarVolumeNode* ct = logic->LoadVolume(args.Get("ct"), "CT");
  auto result = logic->SegmentFromSeeds(ct, options, name);
  out.Line("Segmented " + name + " (" + seg::SegmentationMethodName(options.Method) + ", " +
    std::to_string(options.ForegroundSeeds.size()) + " seeds): " + Fixed(result.Algorithm.VolumeMl, 2) + " mL, " +
    std::to_string(result.Algorithm.VoxelCount) + " voxels; ROI " + std::to_string(result.Algorithm.RoiVoxels) +
    " voxels; " + std::to_string(result.Algorithm.Iterations) + " iterations");
  out.Document()["segment"] = { { "name", name }, { "method", seg::SegmentationMethodName(options.Method) },
    { "volumeMl", result.Algorithm.VolumeMl }, { "voxels", result.Algorithm.VoxelCount },
    { "roiVoxels", result.Algorithm.RoiVoxels }, { "iterations", result.Algorithm.Iterations } };
  CommonOptions c = common;
  if (c.KidneySegment.empty() && organ == "kidney")
    c.KidneySegment = name;
  return Finish(scene, logic, result.Segmentation, ct, c, out);
}
} // namespace

static std::vector<Command> SegmentCommands()
{
  return {
    { "segment", "segment an organ from seed clicks in a CT, or import a label map; write models and study targets",
      "Usage: lapnav segment --ct CT --seed x,y,z [--seed ...] [--background x,y,z ...]\n"
      "                      [--method random-walker|level-set] [--organ kidney|liver] [--contrast]\n"
      "                      [--hu-min A --hu-max B] [--roi x0,x1,y0,y1,z0,z1] [--seed-radius MM]\n"
      "                      [--name NAME] --out DIR [common options]\n"
      "       lapnav segment --labels LABELMAP [--label 2=kidney_right --label 3=kidney_left ...]\n"
      "                      [--names totalsegmentator|kits]\n"
      "                      [--ct CT] --out DIR [common options]\n"
      "Common options: [--format vtp|vtk|stl|obj|ply] [--merged] [--smoothing S] [--decimation F]\n"
      "                [--kidney SEGMENT] [--tumour SEGMENT] [--target-depth MM] [--target-distance MM]\n"
      "                [--picture FILE.png] [--json]\n\n"
      "CT: NIfTI, NRRD, MHA or a DICOM series (folder or file), read with its orientation; seeds,\n"
      "background seeds and the ROI box (min,max per axis) are RAS mm. Default method: random\n"
      "walker with the ROI border, fat/air (< -80 HU smoothed) and bone (> 300 HU) as background;\n"
      "seeds grow into similar voxels within 10 mm (20 mm for the liver); without\n"
      "--roi, the seeds' bounding box grown by 40 mm (kidney) or 80 mm (liver).\n"
      "Labels: every label present becomes a segment, named by --names (TotalSegmentator's 1-5,\n"
      "the default, or KiTS's 1 kidney, 2 tumor, 3 cyst);\n"
      "with --label, only the named ones.\n"
      "Writes to DIR: the segmentation (.seg.nrrd) and label map (.nrrd), one closed surface per\n"
      "segment (LPS on disk, Slicer's header) and with --merged all in one, the study targets\n"
      "(Targets.mrk.json: four points around each pole of the kidney segment, plus the tumour\n"
      "centroid when a tumour segment exists), the kidney's vertices as a point cloud, and\n"
      "scene.mrml; with --picture, a PNG of the models over the CT slice through their centre\n"
      "(needs a display: xvfb-run). A seed outside the volume or in air, an empty label, a file\n"
      "that is not a 3D image: exit 1. See Documentation/Segmentation.md.",
      SegmentCommand },
  };
}
LAPNAV_REGISTER_COMMANDS(SegmentCommands);
} // namespace cli
} // namespace lapnav
