// `lapnav reconstruct`, `lapnav overlay` and `lapnav projected-error`: the
// liver paper's stereo surface reconstruction, the AR overlay and its
// projected-error validation (Thompson et al., SPIE 2015) on files, through
// Logic/Reconstruction, Logic/Projection and the Overlay module logic.
// Calibration folders are read by Logic/Calibration (both spellings of the
// plain calib.*.txt files, or OpenCV YAML).
#include "lapnavCLI.h"
#include "lapnavSceneIO.h"

#include "vtkSlicerOverlayLogic.h"
#include "vtkSlicerReconstructionLogic.h"

#include "CameraModel.h"
#include "OffScreenPicture.h"
#include "PlusSequenceFile.h"
#include "Overlay.h"
#include "PointCloudFilters.h"
#include "ProjectedError.h"
#include "StereoReconstruction.h"

#include "vtkMRMLLinearTransformNode.h"
#include "vtkMRMLMarkupsNode.h"
#include "vtkMRMLModelNode.h"
#include "vtkMRMLPointCloudNode.h"
#include "vtkMRMLScene.h"

#include <vtkActor.h>
#include <vtkCallbackCommand.h>
#include <vtkCamera.h>
#include <vtkCellArray.h>
#include <vtkCommand.h>
#include <vtkMatrix4x4.h>
#include <vtkNew.h>
#include <vtkPointData.h>
#include <vtkPoints.h>
#include <vtkPolyData.h>
#include <vtkPolyDataMapper.h>
#include <vtkProperty.h>
#include <vtkRenderWindow.h>
#include <vtkRenderer.h>
#include <vtkUnsignedCharArray.h>

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iomanip>
#include <limits>
#include <sstream>

namespace cal = lapnav::calibration;
namespace rec = lapnav::reconstruction;
namespace prj = lapnav::projection;

namespace lapnav
{
namespace cli
{
namespace
{

std::string Lower(std::string s)
{
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return s;
}

void RequireNoPositionals(const Arguments& args)
{
  if (!args.Positionals().empty())
  {
    throw UsageError("unexpected argument '" + args.Positionals()[0] + "'");
  }
}

void RequireFile(const std::string& path, const std::string& what)
{
  if (!std::filesystem::exists(path))
  {
    throw Failure(what + " '" + path + "' does not exist");
  }
}

cal::StereoCalibration ReadStereo(const std::string& path)
{
  RequireFile(path, "calibration");
  try
  {
    return cal::ReadStereoCalibration(path);
  }
  catch (const std::exception& e)
  {
    throw Failure("cannot read the stereo calibration '" + path + "': " + e.what());
  }
}

/// One camera: `side` of a stereo folder or file, or a single camera file.
cal::CameraModel ReadCamera(const std::string& path, const std::string& side)
{
  RequireFile(path, "calibration");
  if (side != "left" && side != "right")
  {
    throw UsageError("option --camera expects left or right, not '" + side + "'");
  }
  if (std::filesystem::is_directory(path))
  {
    const cal::StereoCalibration stereo = ReadStereo(path);
    return side == "left" ? stereo.Left : stereo.Right;
  }
  try
  {
    return cal::ReadCameraModel(path);
  }
  catch (const std::exception& e)
  {
    throw Failure("cannot read the camera calibration '" + path + "': " + e.what());
  }
}

/// A rigid pose: ITK transform files through the scene library (RAS), plain
/// 4x4 text or OpenCV YAML through the calibration readers.
Eigen::Matrix4d ReadPose(const std::string& path)
{
  RequireFile(path, "camera pose");
  const std::string ext = Lower(std::filesystem::path(path).extension().string());
  if (ext == ".h5" || ext == ".tfm" || ext == ".hdf5")
  {
    vtkSmartPointer<vtkMRMLStorableNode> node = ReadDataFile(path, "vtkMRMLLinearTransformNode");
    auto* transform = vtkMRMLLinearTransformNode::SafeDownCast(node);
    if (!transform)
    {
      throw Failure("camera pose '" + path + "' is not a linear transform");
    }
    vtkNew<vtkMatrix4x4> m;
    transform->GetMatrixTransformToParent(m);
    Eigen::Matrix4d pose;
    for (int r = 0; r < 4; ++r)
    {
      for (int c = 0; c < 4; ++c)
      {
        pose(r, c) = m->GetElement(r, c);
      }
    }
    return pose;
  }
  try
  {
    return cal::ReadRigidTransform(path);
  }
  catch (const std::exception& e)
  {
    throw Failure("cannot read the camera pose '" + path + "': " + e.what());
  }
}

rec::Image ReadImageArg(const std::string& path, const std::string& what, int channels = 3)
{
  RequireFile(path, what);
  try
  {
    return rec::ReadImage(path, channels);
  }
  catch (const std::exception& e)
  {
    throw Failure(what + ": " + e.what());
  }
}

/// "x y" per line; `#` comments and blank lines skipped.
std::vector<Eigen::Vector2d> ReadPixels(const std::string& path)
{
  RequireFile(path, "picked pixels");
  std::ifstream in(path);
  std::vector<Eigen::Vector2d> pixels;
  std::string line;
  int number = 0;
  while (std::getline(in, line))
  {
    ++number;
    const std::size_t hash = line.find('#');
    if (hash != std::string::npos)
    {
      line.erase(hash);
    }
    std::istringstream fields(line);
    double x = 0.0;
    double y = 0.0;
    if (!(fields >> x))
    {
      continue;
    }
    if (!(fields >> y) || !std::isfinite(x) || !std::isfinite(y))
    {
      throw Failure("picked pixels '" + path + "' line " + std::to_string(number) + ": expected two numbers 'x y'");
    }
    pixels.emplace_back(x, y);
    if (pixels.size() > 100000)
    {
      throw Failure("picked pixels '" + path + "' has more than 100000 lines");
    }
  }
  if (pixels.empty())
  {
    throw Failure("picked pixels '" + path + "' holds no pixel");
  }
  return pixels;
}

rec::DisparityMethod ParseDisparityMethod(const std::string& name)
{
  if (name == "sgbm")
  {
    return rec::DisparityMethod::SemiGlobal;
  }
  if (name == "sgbm3")
  {
    return rec::DisparityMethod::SemiGlobalThreeWay;
  }
  if (name == "hh")
  {
    return rec::DisparityMethod::SemiGlobalFull;
  }
  if (name == "bm")
  {
    return rec::DisparityMethod::BlockMatching;
  }
  throw UsageError("option --matcher expects sgbm, sgbm3, hh or bm, not '" + name + "'");
}

/// The cloud from an oblique viewpoint (30 degrees about the image's vertical
/// axis around its centre), points in their video colours, as a PNG.
void WriteCloudPicture(const rec::ColouredPoints& cloud, const Eigen::Matrix4d& cameraToCloud, const std::string& path)
{
  vtkNew<vtkPoints> points;
  vtkNew<vtkCellArray> vertices;
  vtkNew<vtkUnsignedCharArray> colours;
  colours->SetNumberOfComponents(3);
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  for (std::size_t i = 0; i < cloud.Positions.size(); ++i)
  {
    const Eigen::Vector3d& p = cloud.Positions[i];
    const vtkIdType id = points->InsertNextPoint(p.x(), p.y(), p.z());
    vertices->InsertNextCell(1, &id);
    const std::array<std::uint8_t, 3> c =
      cloud.PointColours.empty() ? std::array<std::uint8_t, 3>{ { 200, 200, 200 } } : cloud.PointColours[i];
    colours->InsertNextTuple3(c[0], c[1], c[2]);
    centre += p;
  }
  centre /= static_cast<double>(std::max<std::size_t>(1, cloud.Positions.size()));
  vtkNew<vtkPolyData> poly;
  poly->SetPoints(points);
  poly->SetVerts(vertices);
  poly->GetPointData()->SetScalars(colours);
  vtkSmartPointer<vtkRenderWindow> window = pictures::NewOffScreenWindow(800, 600);
  vtkRenderer* renderer = pictures::FirstRenderer(window);
  renderer->SetBackground(0.15, 0.15, 0.2);
  vtkNew<vtkPolyDataMapper> mapper;
  mapper->SetInputData(poly);
  vtkNew<vtkActor> actor;
  actor->SetMapper(mapper);
  actor->GetProperty()->SetPointSize(3.0f);
  renderer->AddActor(actor);
  // The reconstructing camera's axes in the cloud's frame.
  const Eigen::Matrix3d r = cameraToCloud.topLeftCorner<3, 3>();
  const Eigen::Vector3d cameraCentre = cameraToCloud.topRightCorner<3, 1>();
  const double distance = std::max(1.0, (centre - cameraCentre).norm());
  const Eigen::Vector3d down = r.col(1);
  const Eigen::Vector3d toCamera = (cameraCentre - centre).normalized();
  const Eigen::Vector3d turned =
    std::cos(M_PI / 6) * toCamera + std::sin(M_PI / 6) * down.cross(toCamera).normalized();
  const Eigen::Vector3d eye = centre + 1.3 * distance * turned;
  vtkCamera* camera = renderer->GetActiveCamera();
  camera->SetFocalPoint(centre.x(), centre.y(), centre.z());
  camera->SetPosition(eye.x(), eye.y(), eye.z());
  camera->SetViewUp(-down.x(), -down.y(), -down.z());
  renderer->ResetCamera();
  camera->Zoom(1.4);
  renderer->ResetCameraClippingRange();
  pictures::WritePng(window, path);
}

/// One stereo pair named on the command line or in a --pairs list.
struct PairSpec
{
  std::string Left;
  std::string Right;
  std::string Mask;
  std::string Pose;
  double Time = std::numeric_limits<double>::quiet_NaN();
};

double ParseSeconds(const std::string& text, const std::string& where)
{
  char* end = nullptr;
  const double t = std::strtod(text.c_str(), &end);
  if (text.empty() || !end || *end != '\0' || !std::isfinite(t))
  {
    throw Failure(where + ": time '" + text + "' is not a number of seconds");
  }
  return t;
}

/// `LEFT RIGHT [pose=FILE] [time=SECONDS] [mask=FILE]` per line, paths
/// relative to the list's folder; `#` comments and blank lines skipped.
std::vector<PairSpec> ReadPairList(const std::string& path)
{
  RequireFile(path, "pair list");
  const std::filesystem::path folder = std::filesystem::path(path).parent_path();
  const auto resolve = [&folder](const std::string& file) {
    const std::filesystem::path p(file);
    return p.is_absolute() ? file : (folder / p).string();
  };
  std::ifstream in(path);
  std::vector<PairSpec> pairs;
  std::string line;
  int number = 0;
  while (std::getline(in, line))
  {
    ++number;
    const std::string where = "pair list '" + path + "' line " + std::to_string(number);
    const std::size_t hash = line.find('#');
    if (hash != std::string::npos)
    {
      line.erase(hash);
    }
    std::istringstream fields(line);
    std::vector<std::string> words;
    std::string word;
    while (fields >> word)
    {
      words.push_back(word);
    }
    if (words.empty())
    {
      continue;
    }
    if (words.size() < 2)
    {
      throw Failure(where + ": expected 'LEFT RIGHT [pose=FILE] [time=SECONDS] [mask=FILE]'");
    }
    PairSpec pair;
    pair.Left = resolve(words[0]);
    pair.Right = resolve(words[1]);
    for (std::size_t i = 2; i < words.size(); ++i)
    {
      const std::size_t eq = words[i].find('=');
      const std::string key = eq == std::string::npos ? words[i] : words[i].substr(0, eq);
      const std::string value = eq == std::string::npos ? std::string() : words[i].substr(eq + 1);
      if (key == "pose" && !value.empty())
      {
        pair.Pose = resolve(value);
      }
      else if (key == "mask" && !value.empty())
      {
        pair.Mask = resolve(value);
      }
      else if (key == "time")
      {
        pair.Time = ParseSeconds(value, where);
      }
      else
      {
        throw Failure(where + ": unknown field '" + words[i] + "' (expected pose=, time= or mask=)");
      }
    }
    pairs.push_back(pair);
    if (pairs.size() > 10000)
    {
      throw Failure("pair list '" + path + "' has more than 10000 pairs");
    }
  }
  if (pairs.empty())
  {
    throw Failure("pair list '" + path + "' names no stereo pair");
  }
  return pairs;
}

/// The camera's MarkerToTracker poses of a PLUS sequence file, by transform
/// name (`tool`, or the file's only transform); frames whose status is not OK
/// are left out, so they count as missing tracking.
std::vector<rec::TimedPose> ReadTrackedPoses(const std::string& path, const std::string& tool, std::string* used)
{
  RequireFile(path, "tracking sequence");
  tracking::PlusSequence sequence;
  try
  {
    sequence = tracking::ReadPlusSequence(path);
  }
  catch (const std::exception& e)
  {
    throw Failure(std::string("cannot read the tracking sequence: ") + e.what());
  }
  std::string names;
  for (const auto& entry : sequence.Transforms)
  {
    names += (names.empty() ? "" : ", ") + entry.first;
  }
  std::string name = tool;
  if (name.empty())
  {
    if (sequence.Transforms.size() != 1)
    {
      throw UsageError("the tracking sequence holds " + std::to_string(sequence.Transforms.size()) +
        " transforms (" + names + "): choose one with --tool");
    }
    name = sequence.Transforms.begin()->first;
  }
  const auto it = sequence.Transforms.find(name);
  if (it == sequence.Transforms.end())
  {
    throw Failure("the tracking sequence '" + path + "' has no transform '" + name + "' (it has " + names + ")");
  }
  std::vector<rec::TimedPose> poses;
  for (std::size_t i = 0; i < it->second.size(); ++i)
  {
    if (it->second[i].Valid)
    {
      poses.push_back({ sequence.Timestamps[i], it->second[i].Matrix });
    }
  }
  if (used)
  {
    *used = name;
  }
  return poses;
}

int Reconstruct(const std::vector<std::string>& argv)
{
  Arguments args(argv,
    { "left", "right", "pairs", "calib", "mask", "camera-pose", "time", "tracking", "tool", "tracking-tolerance",
      "hand-eye", "out", "method", "matcher", "num-disparities", "block-size", "uniqueness", "min-depth", "max-depth",
      "step", "voxel", "outlier-neighbours", "outlier-sd", "smooth", "picture" },
    { "json", "no-outliers" });
  RequireNoPositionals(args);
  const std::string calibPath = args.Required("calib");
  const std::string outPath = args.Required("out");
  vtkSlicerReconstructionLogic::Options options;
  rec::ReconstructionOptions& reconstruction = options.Reconstruction;
  const std::string method = args.Get("method", "midpoint");
  if (method == "midpoint")
  {
    reconstruction.Triangulation = rec::TriangulationMethod::Midpoint;
  }
  else if (method == "opencv")
  {
    reconstruction.Triangulation = rec::TriangulationMethod::OpenCV;
  }
  else
  {
    throw UsageError("option --method expects midpoint or opencv, not '" + method + "'");
  }
  reconstruction.Disparity.Method = ParseDisparityMethod(args.Get("matcher", "sgbm3"));
  reconstruction.Disparity.NumDisparities = args.GetInt("num-disparities", 64);
  reconstruction.Disparity.BlockSize = args.GetInt("block-size", 5);
  reconstruction.Disparity.UniquenessRatio = args.GetInt("uniqueness", 10);
  reconstruction.MinimumDepth = args.GetDouble("min-depth", 1.0);
  reconstruction.MaximumDepth = args.GetDouble("max-depth", 500.0);
  reconstruction.Step = args.GetInt("step", 1);
  rec::CloudFilterOptions& filter = options.Filter;
  filter.VoxelSize = args.GetDouble("voxel", 1.0);
  filter.RemoveOutliers = !args.Flag("no-outliers");
  filter.Outliers.Neighbours = args.GetInt("outlier-neighbours", 16);
  filter.Outliers.StandardDeviations = args.GetDouble("outlier-sd", 2.0);
  filter.SmoothingNeighbours = args.GetInt("smooth", 0);
  options.TrackingTolerance = args.GetDouble("tracking-tolerance", 0.020);
  options.OutputName = std::filesystem::path(outPath).stem().string();
  Output out(args.Flag("json"));

  // The pairs: --left/--right given together (in order), or a --pairs list.
  std::vector<PairSpec> pairs;
  const std::vector<std::string> lefts = args.GetAll("left");
  const std::vector<std::string> rights = args.GetAll("right");
  if (args.Has("pairs"))
  {
    if (!lefts.empty() || !rights.empty())
    {
      throw UsageError("give either --pairs or --left/--right, not both");
    }
    pairs = ReadPairList(args.Get("pairs"));
  }
  else
  {
    if (lefts.empty())
    {
      throw UsageError("option --left is required (or --pairs)");
    }
    if (lefts.size() != rights.size())
    {
      throw UsageError("give one --right per --left (" + std::to_string(lefts.size()) + " --left, " +
        std::to_string(rights.size()) + " --right)");
    }
    for (std::size_t i = 0; i < lefts.size(); ++i)
    {
      pairs.push_back({ lefts[i], rights[i], std::string(), std::string(), std::numeric_limits<double>::quiet_NaN() });
    }
  }
  // --camera-pose, --mask and --time: one for all pairs or one per pair.
  const auto distribute = [&pairs](const std::vector<std::string>& values, const std::string& option,
                            const std::function<void(PairSpec&, const std::string&)>& set) {
    if (values.empty())
    {
      return;
    }
    if (values.size() != 1 && values.size() != pairs.size())
    {
      throw UsageError("give one --" + option + " for all pairs or one per pair (" + std::to_string(values.size()) +
        " for " + std::to_string(pairs.size()) + " pairs)");
    }
    for (std::size_t i = 0; i < pairs.size(); ++i)
    {
      set(pairs[i], values.size() == 1 ? values[0] : values[i]);
    }
  };
  distribute(args.GetAll("camera-pose"), "camera-pose", [](PairSpec& p, const std::string& v) { p.Pose = v; });
  distribute(args.GetAll("mask"), "mask", [](PairSpec& p, const std::string& v) { p.Mask = v; });
  distribute(args.GetAll("time"), "time",
    [](PairSpec& p, const std::string& v) { p.Time = ParseSeconds(v, "option --time"); });

  std::string toolName;
  if (args.Has("tracking"))
  {
    options.TrackedPoses = ReadTrackedPoses(args.Get("tracking"), args.Get("tool"), &toolName);
    for (std::size_t i = 0; i < pairs.size(); ++i)
    {
      if (!std::isfinite(pairs[i].Time))
      {
        throw UsageError("with --tracking every pair needs a time (--time or time= in the pair list); pair " +
          std::to_string(i + 1) + " has none");
      }
      if (!pairs[i].Pose.empty())
      {
        throw UsageError("with --tracking the camera poses come from the sequence: drop --camera-pose / pose=");
      }
    }
  }
  else if (args.Has("tool"))
  {
    throw UsageError("option --tool needs --tracking");
  }

  const cal::StereoCalibration stereo = ReadStereo(calibPath);
  if (args.Has("hand-eye"))
  {
    // The poses are then MarkerToTracker: CameraToTracker = MarkerToTracker * CameraToMarker.
    options.CameraToMarker = ReadPose(args.Get("hand-eye"));
  }
  std::vector<vtkSlicerReconstructionLogic::Frame> frames;
  for (std::size_t i = 0; i < pairs.size(); ++i)
  {
    vtkSlicerReconstructionLogic::Frame frame;
    frame.Name = std::filesystem::path(pairs[i].Left).filename().string();
    frame.Left = ReadImageArg(pairs[i].Left, "left image");
    frame.Right = ReadImageArg(pairs[i].Right, "right image");
    if (!pairs[i].Mask.empty())
    {
      frame.Mask = ReadImageArg(pairs[i].Mask, "mask", 1);
    }
    if (!pairs[i].Pose.empty())
    {
      frame.Pose = ReadPose(pairs[i].Pose);
    }
    frame.Time = pairs[i].Time;
    frames.push_back(std::move(frame));
  }

  vtkNew<vtkMRMLScene> scene;
  vtkNew<vtkSlicerReconstructionLogic> logic;
  Progress bar("reconstruct");
  vtkNew<vtkCallbackCommand> forward;
  forward->SetClientData(&bar);
  forward->SetCallback([](vtkObject*, unsigned long, void* client, void* call) {
    static_cast<Progress*>(client)->Update(*static_cast<double*>(call));
  });
  logic->AddObserver(vtkCommand::ProgressEvent, forward);
  const vtkSlicerReconstructionLogic::Result result = logic->Reconstruct(scene, stereo, frames, options);
  bar.Done();
  WriteDataFile(result.Node, outPath);

  auto& doc = out.Document();
  doc["calibration"] = calibPath;
  doc["baseline"] = stereo.Baseline();
  doc["rectifiedFocal"] = result.RectifiedFocal;
  doc["imageSize"] = { frames.front().Left.Width, frames.front().Left.Height };
  doc["triangulation"] = method;
  doc["frames"] = nlohmann::json::array();
  int maskPixels = 0;
  int validDisparities = 0;
  std::vector<double> depths;
  out.Line("Stereo pairs " + std::to_string(frames.front().Left.Width) + "x" +
    std::to_string(frames.front().Left.Height) + ", baseline " + Fixed(stereo.Baseline(), 2) +
    " mm, rectified focal length " + Fixed(result.RectifiedFocal, 1) + " px");
  for (std::size_t i = 0; i < result.Frames.size(); ++i)
  {
    const vtkSlicerReconstructionLogic::FrameReport& f = result.Frames[i];
    nlohmann::json j = { { "name", f.Name }, { "left", pairs[i].Left }, { "right", pairs[i].Right }, { "used", f.Used } };
    if (std::isfinite(f.TrackingGap))
    {
      j["trackingGap"] = f.TrackingGap;
    }
    const std::string gap =
      std::isfinite(f.TrackingGap) ? ", tracking " + Fixed(1000.0 * f.TrackingGap, 1) + " ms away" : std::string();
    if (!f.Used)
    {
      j["skipped"] = f.Skipped;
      out.Line("Frame " + std::to_string(i + 1) + " (" + f.Name + "): skipped, " + f.Skipped);
    }
    else
    {
      j["maskPixels"] = f.MaskPixels;
      j["validDisparities"] = f.ValidDisparities;
      j["points"] = f.Points;
      j["medianDepth"] = f.MedianDepth;
      maskPixels += f.MaskPixels;
      validDisparities += f.ValidDisparities;
      depths.push_back(f.MedianDepth);
      out.Line("Frame " + std::to_string(i + 1) + " (" + f.Name + "): matched " + std::to_string(f.ValidDisparities) +
        " of " + std::to_string(f.MaskPixels) + (frames[i].Mask.Empty() ? " pixels" : " organ pixels") + " (" +
        Fixed(100.0 * f.ValidDisparities / std::max(1, f.MaskPixels), 1) + " %), " + std::to_string(f.Points) +
        " points within " + Fixed(reconstruction.MinimumDepth, 0) + "-" + Fixed(reconstruction.MaximumDepth, 0) +
        " mm, median depth " + Fixed(f.MedianDepth, 1) + " mm" + gap);
    }
    doc["frames"].push_back(j);
  }
  std::sort(depths.begin(), depths.end());
  const double medianDepth = depths.empty() ? 0.0 : depths[depths.size() / 2];
  // The single-pair fields of earlier versions, now totals over the used frames.
  if (pairs.size() == 1)
  {
    doc["left"] = pairs[0].Left;
    doc["right"] = pairs[0].Right;
  }
  if (!toolName.empty())
  {
    doc["tracking"] = args.Get("tracking");
    doc["tool"] = toolName;
    doc["trackingTolerance"] = options.TrackingTolerance;
  }
  doc["usedFrames"] = result.UsedFrames;
  doc["skippedFrames"] = result.SkippedFrames;
  doc["maskPixels"] = maskPixels;
  doc["validDisparities"] = validDisparities;
  doc["patchPoints"] = result.CompositePoints;
  doc["points"] = result.FilteredPoints;
  doc["medianDepth"] = medianDepth;
  doc["output"] = outPath;
  out.Line("Composited " + std::to_string(result.UsedFrames) + " of " + std::to_string(result.Frames.size()) +
    " frames (" + std::to_string(result.SkippedFrames) + " skipped" +
    (toolName.empty() ? std::string() : ", tracking " + toolName + " within " +
      Fixed(1000.0 * options.TrackingTolerance, 0) + " ms") + "): " + std::to_string(result.CompositePoints) +
    " points in tracker coordinates");
  out.Line("After filtering (voxel " + Fixed(filter.VoxelSize, 2) + " mm" +
    (filter.RemoveOutliers ? ", outlier removal" : "") + (filter.SmoothingNeighbours > 0 ? ", smoothing" : "") +
    "): " + std::to_string(result.FilteredPoints) + " points");
  doc["expectedDepthError"] = nlohmann::json::array();
  std::string curve = "Expected depth error for 0.5 px disparity error:";
  for (double z : { 25.0, 50.0, 75.0, 100.0, 150.0, 200.0 })
  {
    const double e = rec::ExpectedDepthError(z, result.RectifiedFocal, result.Baseline, 0.5);
    doc["expectedDepthError"].push_back({ { "depth", z }, { "error", e } });
    curve += " " + Fixed(z, 0) + " mm: " + Fixed(e, 2) + ";";
  }
  out.Line(curve);
  out.Line("Wrote " + outPath);
  if (args.Has("picture"))
  {
    rec::ColouredPoints cloud;
    vtkPoints* points = result.Node->GetPoints();
    vtkUnsignedCharArray* colours = result.Node->GetColors();
    for (vtkIdType i = 0; points && i < points->GetNumberOfPoints(); ++i)
    {
      double p[3];
      points->GetPoint(i, p);
      cloud.Positions.emplace_back(p[0], p[1], p[2]);
      if (colours)
      {
        cloud.PointColours.push_back({ static_cast<std::uint8_t>(colours->GetValue(3 * i)),
          static_cast<std::uint8_t>(colours->GetValue(3 * i + 1)), static_cast<std::uint8_t>(colours->GetValue(3 * i + 2)) });
      }
    }
    // Seen from near the first used frame's camera.
    Eigen::Matrix4d cameraToWorld = Eigen::Matrix4d::Identity();
    for (const vtkSlicerReconstructionLogic::FrameReport& f : result.Frames)
    {
      if (f.Used)
      {
        cameraToWorld = f.CameraToTracker;
        break;
      }
    }
    WriteCloudPicture(cloud, cameraToWorld, args.Get("picture"));
    doc["picture"] = args.Get("picture");
    out.Line("Wrote " + args.Get("picture"));
  }
  out.Finish();
  return ExitSuccess;
}

int OverlayCommand(const std::vector<std::string>& argv)
{
  Arguments args(argv,
    { "image", "video", "calib", "camera", "scene", "model", "markups", "camera-pose", "out", "opacity",
      "max-frames" },
    { "json", "undistorted", "no-labels" });
  RequireNoPositionals(args);
  if (args.Has("image") == args.Has("video"))
  {
    throw UsageError("give exactly one of --image and --video");
  }
  if (!args.Has("scene") && !args.Has("model") && !args.Has("markups"))
  {
    throw UsageError("give --scene, --model or --markups: something to draw");
  }
  const std::string outPath = args.Required("out");
  const std::string posePath = args.Required("camera-pose");
  vtkSlicerOverlayLogic::Options options;
  options.Overlay.Camera = ReadCamera(args.Required("calib"), args.Get("camera", "left"));
  options.Overlay.ApplyDistortion = !args.Flag("undistorted");
  options.Overlay.DrawLabels = !args.Flag("no-labels");
  if (args.Has("opacity"))
  {
    options.Opacity = args.GetDouble("opacity", 0.5);
    if (!(options.Opacity >= 0.0 && options.Opacity <= 1.0))
    {
      throw UsageError("option --opacity expects a value in [0, 1]");
    }
  }
  const Eigen::Matrix4d cameraToWorld = ReadPose(posePath);
  Output out(args.Flag("json"));

  vtkNew<vtkMRMLScene> scene;
  if (args.Has("scene"))
  {
    RequireFile(args.Get("scene"), "scene");
    if (!scene->Connect(args.Get("scene")))
    {
      throw Failure("cannot read the scene: " + scene->GetErrorMessage());
    }
  }
  for (const std::string& model : args.GetAll("model"))
  {
    RequireFile(model, "model");
    vtkSmartPointer<vtkMRMLStorableNode> node = ReadDataFile(model, "vtkMRMLModelNode");
    scene->AddNode(node);
    if (auto* m = vtkMRMLModelNode::SafeDownCast(node))
    {
      m->CreateDefaultDisplayNodes();
    }
  }
  for (const std::string& markups : args.GetAll("markups"))
  {
    RequireFile(markups, "markups");
    vtkSmartPointer<vtkMRMLStorableNode> node = ReadDataFile(markups, "vtkMRMLMarkupsNode");
    scene->AddNode(node);
    if (auto* m = vtkMRMLMarkupsNode::SafeDownCast(node))
    {
      m->CreateDefaultDisplayNodes();
    }
  }
  vtkNew<vtkSlicerOverlayLogic> logic;
  auto& doc = out.Document();
  if (args.Has("video"))
  {
    Progress bar("overlay");
    vtkNew<vtkCallbackCommand> forward;
    forward->SetClientData(&bar);
    forward->SetCallback([](vtkObject*, unsigned long, void* client, void* call) {
      static_cast<Progress*>(client)->Update(*static_cast<double*>(call));
    });
    logic->AddObserver(vtkCommand::ProgressEvent, forward);
    RequireFile(args.Get("video"), "video");
    const std::vector<std::string> written = logic->RenderOverlayVideo(scene, args.Get("video"), cameraToWorld, options,
      outPath, args.GetInt("max-frames", 10000));
    bar.Done();
    doc["outputs"] = written;
    out.Line("Wrote " + std::to_string(written.size()) + " file(s): " + written.front() +
      (written.size() > 1 ? " ..." : ""));
    out.Finish();
    return ExitSuccess;
  }
  const rec::Image frame = ReadImageArg(args.Get("image"), "video frame");
  const vtkSlicerOverlayLogic::Result result = logic->RenderOverlay(scene, frame, cameraToWorld, options);
  rec::WriteImage(result.Overlay.Picture, outPath);
  doc["image"] = args.Get("image");
  doc["output"] = outPath;
  doc["models"] = nlohmann::json::array();
  for (std::size_t i = 0; i < result.ModelNames.size(); ++i)
  {
    doc["models"].push_back({ { "name", result.ModelNames[i] }, { "coveredPixels", result.Overlay.CoveredPixels[i] } });
    out.Line("Model " + result.ModelNames[i] + ": " + std::to_string(result.Overlay.CoveredPixels[i]) + " pixels");
  }
  doc["markers"] = nlohmann::json::array();
  for (const vtkSlicerOverlayLogic::MarkerReport& m : result.Markers)
  {
    const bool finite = m.State.Pixel.allFinite();
    doc["markers"].push_back({ { "node", m.NodeName }, { "label", m.Label }, { "fiducial", m.Fiducial },
      { "pixel", finite ? nlohmann::json({ m.State.Pixel.x(), m.State.Pixel.y() }) : nlohmann::json(nullptr) },
      { "inImage", m.State.InImage }, { "visible", m.State.Visible } });
    out.Line(std::string(m.Fiducial ? "Fiducial " : "Target ") + m.Label + " (" + m.NodeName + "): " +
      (finite ? "(" + Fixed(m.State.Pixel.x(), 1) + ", " + Fixed(m.State.Pixel.y(), 1) + ")" : std::string("behind")) +
      (m.State.InImage ? "" : ", outside the image") + (m.State.Visible ? ", visible" : ", hidden"));
  }
  out.Line("Wrote " + outPath);
  out.Finish();
  return ExitSuccess;
}

nlohmann::json ErrorJson(const prj::ProjectedErrorResult& r)
{
  nlohmann::json j = { { "rmsPixels", r.RmsPixels }, { "maximumPixels", r.MaximumPixels },
    { "rmsMillimetres", r.RmsMillimetres }, { "maximumMillimetres", r.MaximumMillimetres } };
  j["landmarks"] = nlohmann::json::array();
  for (const prj::LandmarkError& e : r.Landmarks)
  {
    j["landmarks"].push_back({ { "pixels", e.Pixels }, { "millimetres", e.Millimetres },
      { "projected", { e.ProjectedPixel.x(), e.ProjectedPixel.y() } } });
  }
  return j;
}

int ProjectedErrorCommand(const std::vector<std::string>& argv)
{
  Arguments args(argv, { "calib", "camera", "landmarks", "picked", "picked-right", "camera-pose" }, { "json" });
  RequireNoPositionals(args);
  const std::string calibPath = args.Required("calib");
  const std::string side = args.Get("camera", "left");
  const cal::CameraModel camera = ReadCamera(calibPath, side);
  const Eigen::Matrix4d cameraToWorld = ReadPose(args.Required("camera-pose"));
  const std::string landmarksPath = args.Required("landmarks");
  RequireFile(landmarksPath, "landmarks");
  vtkSmartPointer<vtkMRMLStorableNode> node = ReadDataFile(landmarksPath, "vtkMRMLMarkupsNode");
  auto* markups = vtkMRMLMarkupsNode::SafeDownCast(node);
  if (!markups)
  {
    throw Failure("landmarks '" + landmarksPath + "' are not a markups file");
  }
  std::vector<Eigen::Vector3d> world;
  std::vector<std::string> labels;
  for (int i = 0; i < markups->GetNumberOfControlPoints(); ++i)
  {
    double p[3];
    markups->GetNthControlPointPosition(i, p);
    world.emplace_back(p[0], p[1], p[2]);
    labels.push_back(markups->GetNthControlPointLabel(i));
  }
  const std::vector<Eigen::Vector2d> picked = ReadPixels(args.Required("picked"));
  if (picked.size() != world.size())
  {
    throw Failure("landmark counts differ: " + std::to_string(world.size()) + " model landmarks, " +
      std::to_string(picked.size()) + " picked pixels");
  }
  Output out(args.Flag("json"));
  const Eigen::Matrix4d worldToCamera = cameraToWorld.inverse();
  std::vector<Eigen::Vector3d> inCamera;
  for (const Eigen::Vector3d& p : world)
  {
    inCamera.push_back(worldToCamera.topLeftCorner<3, 3>() * p + worldToCamera.topRightCorner<3, 1>());
  }
  const prj::ProjectedErrorResult result = prj::ComputeProjectedError(camera, inCamera, picked);
  auto& doc = out.Document();
  doc["registration"] = ErrorJson(result);
  for (std::size_t i = 0; i < labels.size(); ++i)
  {
    doc["registration"]["landmarks"][i]["label"] = labels[i];
  }
  out.Line("Projected error of " + std::to_string(world.size()) + " landmarks (" + side + " camera):");
  out.Line("  label            pixels       mm");
  const std::size_t shown = std::min<std::size_t>(labels.size(), 20);
  for (std::size_t i = 0; i < shown; ++i)
  {
    std::ostringstream line;
    line << "  " << std::left << std::setw(14) << labels[i] << std::right << std::setw(9)
         << Fixed(result.Landmarks[i].Pixels, 2) << std::setw(9) << Fixed(result.Landmarks[i].Millimetres, 2);
    out.Line(line.str());
  }
  if (shown < labels.size())
  {
    out.Line("  ... (" + std::to_string(labels.size() - shown) + " more; --json lists all)");
  }
  out.Line("RMS " + Fixed(result.RmsPixels, 2) + " px, " + Fixed(result.RmsMillimetres, 2) + " mm; maximum " +
    Fixed(result.MaximumPixels, 2) + " px, " + Fixed(result.MaximumMillimetres, 2) + " mm");
  if (args.Has("picked-right"))
  {
    if (!std::filesystem::is_directory(calibPath) && Lower(std::filesystem::path(calibPath).extension().string()) == ".txt")
    {
      throw UsageError("--picked-right needs a stereo calibration (a folder or a stereo YAML file)");
    }
    const cal::StereoCalibration stereo = ReadStereo(calibPath);
    const std::vector<Eigen::Vector2d> pickedRight = ReadPixels(args.Get("picked-right"));
    if (pickedRight.size() != world.size())
    {
      throw Failure("landmark counts differ: " + std::to_string(world.size()) + " model landmarks, " +
        std::to_string(pickedRight.size()) + " picked right pixels");
    }
    const std::vector<Eigen::Vector2d> leftPicked = side == "left" ? picked : std::vector<Eigen::Vector2d>();
    if (side != "left")
    {
      throw UsageError("--picked-right needs --camera left (the picked pixels are the left camera's)");
    }
    std::vector<Eigen::Vector3d> triangulated;
    for (const rec::RayMidpoint& m : rec::TriangulateStereoPixels(stereo, leftPicked, pickedRight))
    {
      if (!m.Valid)
      {
        throw Failure("a landmark picked in both images does not triangulate in front of the cameras");
      }
      triangulated.push_back(m.Point);
    }
    const prj::BestCaseResult best = prj::BestCaseProjectedError(camera, world, triangulated, picked);
    doc["bestCaseRigid"] = ErrorJson(best.Error);
    doc["bestCaseRigid"]["fre"] = best.FiducialRegistrationError;
    out.Line("Best-case rigid (Procrustes on triangulated landmarks, FRE " + Fixed(best.FiducialRegistrationError, 2) +
      " mm): RMS " + Fixed(best.Error.RmsPixels, 2) + " px, " + Fixed(best.Error.RmsMillimetres, 2) + " mm; maximum " +
      Fixed(best.Error.MaximumPixels, 2) + " px, " + Fixed(best.Error.MaximumMillimetres, 2) + " mm");
  }
  out.Finish();
  return ExitSuccess;
}

std::vector<Command> ReconstructCommands()
{
  return {
    { "reconstruct", "stereo surface reconstruction of a laparoscope pair into a point cloud",
      "usage: lapnav reconstruct (--left L.png --right R.png ... | --pairs list.txt) --calib DIR|stereo.yml\n"
      "                          [--mask M.png ...] [--camera-pose CameraToTracker ...] [--hand-eye CameraToMarker]\n"
      "                          [--tracking camera.igs.mha [--tool NAME] --time SECONDS ... [--tracking-tolerance 0.02]]\n"
      "                          --out cloud.ply [--method midpoint|opencv] [--matcher sgbm3|sgbm|hh|bm]\n"
      "                          [--num-disparities 64] [--block-size 5] [--uniqueness 10] [--min-depth 1]\n"
      "                          [--max-depth 500] [--step 1] [--voxel 1] [--no-outliers] [--outlier-neighbours 16]\n"
      "                          [--outlier-sd 2] [--smooth N] [--picture cloud.png] [--json]\n"
      "  Rectifies, matches (OpenCV StereoSGBM, 3-way by default), triangulates (ray midpoint or OpenCV's Q),\n"
      "  keeps depths within the limits, places each patch through its camera pose (with --hand-eye the\n"
      "  poses are MarkerToTracker), composites the patches, filters them once (voxel grid, statistical\n"
      "  outliers, optional local-plane smoothing) and writes one point cloud with the video colours.\n"
      "  Several pairs: repeat --left/--right (in order), or list 'LEFT RIGHT [pose=FILE] [time=SECONDS]\n"
      "  [mask=FILE]' per line in --pairs (paths relative to the list). --camera-pose, --mask and --time\n"
      "  are given once for all pairs or once per pair. With --tracking (a PLUS sequence of the scope's\n"
      "  marker), each pair takes the pose nearest its time; pairs with no tracking within 20 ms are\n"
      "  skipped and counted. Prints the rig's expected depth error.",
      Reconstruct },
    { "overlay", "draw a scene's models and targets over a laparoscope frame or video",
      "usage: lapnav overlay (--image frame.png | --video file.avi) --calib DIR|camera.yml [--camera left|right]\n"
      "                      (--scene scene.mrml | --model M.vtk ... | --markups T.mrk.json ...)\n"
      "                      --camera-pose CameraToWorld --out overlay.png|overlay.avi [--undistorted]\n"
      "                      [--opacity A] [--no-labels] [--max-frames N] [--json]\n"
      "  The camera pose maps camera coordinates (OpenCV: x right, y down, z forward, mm) to the scene's\n"
      "  RAS. Models are drawn with their colour and opacity and an outline; targets hidden behind a\n"
      "  model are drawn hollow; markups named '*fiducial*' are drawn as crosses. --undistorted: the\n"
      "  frame is already undistorted (no lens distortion applied to the rendering).",
      OverlayCommand },
    { "projected-error", "on-screen error of landmarks picked on the video, in pixels and mm",
      "usage: lapnav projected-error --calib DIR|camera.yml [--camera left|right] --landmarks L.mrk.json\n"
      "                              --picked pixels.txt --camera-pose CameraToWorld\n"
      "                              [--picked-right pixels.txt] [--json]\n"
      "  Landmarks (scene RAS) are projected through the camera and compared with the pixels picked on\n"
      "  the video ('x y' per line, same order): error in pixels and back-projected to mm on the plane\n"
      "  parallel to the image at the landmark's depth; RMS and maximum. With --picked-right (stereo\n"
      "  calibration), the best-case rigid registration (Procrustes on the triangulated landmarks).",
      ProjectedErrorCommand },
  };
}
} // namespace

LAPNAV_REGISTER_COMMANDS(ReconstructCommands);
} // namespace cli
} // namespace lapnav
