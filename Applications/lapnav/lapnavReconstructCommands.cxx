// `lapnav reconstruct`, `lapnav overlay` and `lapnav projected-error`: the
// liver paper's stereo surface reconstruction, the AR overlay and its
// projected-error validation (Thompson et al., SPIE 2015) on files, through
// Logic/Reconstruction, Logic/Projection and the Overlay module logic.
// Calibration folders are read by Logic/Calibration (both spellings of the
// plain calib.*.txt files, or OpenCV YAML).
#include "lapnavCLI.h"
#include "lapnavSceneIO.h"

#include "vtkSlicerOverlayLogic.h"

#include "CameraModel.h"
#include "OffScreenPicture.h"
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
#include <iomanip>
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

int Reconstruct(const std::vector<std::string>& argv)
{
  Arguments args(argv,
    { "left", "right", "calib", "mask", "camera-pose", "hand-eye", "out", "method", "matcher", "num-disparities",
      "block-size", "uniqueness", "min-depth", "max-depth", "step", "voxel", "outlier-neighbours", "outlier-sd",
      "smooth", "picture" },
    { "json", "no-outliers" });
  RequireNoPositionals(args);
  const std::string leftPath = args.Required("left");
  const std::string rightPath = args.Required("right");
  const std::string calibPath = args.Required("calib");
  const std::string outPath = args.Required("out");
  rec::ReconstructionOptions options;
  const std::string method = args.Get("method", "midpoint");
  if (method == "midpoint")
  {
    options.Triangulation = rec::TriangulationMethod::Midpoint;
  }
  else if (method == "opencv")
  {
    options.Triangulation = rec::TriangulationMethod::OpenCV;
  }
  else
  {
    throw UsageError("option --method expects midpoint or opencv, not '" + method + "'");
  }
  options.Disparity.Method = ParseDisparityMethod(args.Get("matcher", "sgbm"));
  options.Disparity.NumDisparities = args.GetInt("num-disparities", 64);
  options.Disparity.BlockSize = args.GetInt("block-size", 5);
  options.Disparity.UniquenessRatio = args.GetInt("uniqueness", 10);
  options.MinimumDepth = args.GetDouble("min-depth", 1.0);
  options.MaximumDepth = args.GetDouble("max-depth", 500.0);
  options.Step = args.GetInt("step", 1);
  rec::CloudFilterOptions filter;
  filter.VoxelSize = args.GetDouble("voxel", 1.0);
  filter.RemoveOutliers = !args.Flag("no-outliers");
  filter.Outliers.Neighbours = args.GetInt("outlier-neighbours", 16);
  filter.Outliers.StandardDeviations = args.GetDouble("outlier-sd", 2.0);
  filter.SmoothingNeighbours = args.GetInt("smooth", 0);
  Output out(args.Flag("json"));

  const cal::StereoCalibration stereo = ReadStereo(calibPath);
  const rec::Image left = ReadImageArg(leftPath, "left image");
  const rec::Image right = ReadImageArg(rightPath, "right image");
  const rec::Image mask = args.Has("mask") ? ReadImageArg(args.Get("mask"), "mask", 1) : rec::Image();
  // Camera pose: CameraToTracker, or MarkerToTracker composed with the hand-eye CameraToMarker.
  Eigen::Matrix4d cameraToWorld = Eigen::Matrix4d::Identity();
  if (args.Has("camera-pose"))
  {
    cameraToWorld = ReadPose(args.Get("camera-pose"));
  }
  if (args.Has("hand-eye"))
  {
    cameraToWorld = rec::CameraToTracker(cameraToWorld, ReadPose(args.Get("hand-eye")));
  }

  Progress bar("reconstruct");
  options.Progress = [&bar](double f, const std::string& stage) { bar.Update(0.8 * f, stage); };
  const rec::StereoRectification rig(stereo, left.Width, left.Height, options.RectificationAlpha);
  if (left.Width != right.Width || left.Height != right.Height)
  {
    throw Failure("stereo image sizes differ: left " + std::to_string(left.Width) + "x" + std::to_string(left.Height) +
      ", right " + std::to_string(right.Width) + "x" + std::to_string(right.Height));
  }
  const rec::StereoPatch patch = rec::ReconstructStereoPair(rig, left, right, mask, options);
  bar.Update(0.85, "filtering");
  const rec::ColouredPoints placed = rec::TransformCloud(rec::ToCloud(patch), cameraToWorld);
  const rec::ColouredPoints cloud = rec::FilterCloud(placed, filter);
  bar.Done();
  if (cloud.Positions.empty())
  {
    throw Failure("no point left after the depth limits and filtering (" + std::to_string(patch.ValidDisparities) +
      " valid disparities)");
  }

  vtkNew<vtkPoints> points;
  vtkNew<vtkUnsignedCharArray> colours;
  colours->SetNumberOfComponents(3);
  colours->SetName(vtkMRMLPointCloudNode::GetColorArrayName());
  for (std::size_t i = 0; i < cloud.Positions.size(); ++i)
  {
    points->InsertNextPoint(cloud.Positions[i].data());
    colours->InsertNextTuple3(cloud.PointColours[i][0], cloud.PointColours[i][1], cloud.PointColours[i][2]);
  }
  vtkNew<vtkMRMLPointCloudNode> node;
  node->SetName(std::filesystem::path(outPath).stem().string().c_str());
  node->SetPoints(points);
  node->SetColors(colours);
  WriteDataFile(node, outPath);

  std::vector<double> depths;
  for (const Eigen::Vector3d& p : patch.PointsInCamera)
  {
    depths.push_back(p.z());
  }
  std::sort(depths.begin(), depths.end());
  const double medianDepth = depths.empty() ? 0.0 : depths[depths.size() / 2];
  auto& doc = out.Document();
  doc["left"] = leftPath;
  doc["right"] = rightPath;
  doc["calibration"] = calibPath;
  doc["baseline"] = stereo.Baseline();
  doc["rectifiedFocal"] = rig.Focal();
  doc["imageSize"] = { left.Width, left.Height };
  doc["maskPixels"] = patch.MaskPixels;
  doc["validDisparities"] = patch.ValidDisparities;
  doc["outsideDepthLimits"] = patch.OutsideDepthLimits;
  doc["patchPoints"] = patch.PointsInCamera.size();
  doc["points"] = cloud.Positions.size();
  doc["medianDepth"] = medianDepth;
  doc["triangulation"] = method;
  doc["output"] = outPath;
  out.Line("Stereo pair " + std::to_string(left.Width) + "x" + std::to_string(left.Height) + ", baseline " +
    Fixed(stereo.Baseline(), 2) + " mm, rectified focal length " + Fixed(rig.Focal(), 1) + " px");
  out.Line("Matched " + std::to_string(patch.ValidDisparities) + " of " + std::to_string(patch.MaskPixels) +
    (mask.Empty() ? " pixels" : " organ pixels") + " (" +
    Fixed(100.0 * patch.ValidDisparities / std::max(1, patch.MaskPixels), 1) + " %), " +
    std::to_string(patch.PointsInCamera.size()) + " points within " + Fixed(options.MinimumDepth, 0) + "-" +
    Fixed(options.MaximumDepth, 0) + " mm (" + method + " triangulation), median depth " + Fixed(medianDepth, 1) +
    " mm");
  out.Line("After filtering (voxel " + Fixed(filter.VoxelSize, 2) + " mm" +
    (filter.RemoveOutliers ? ", outlier removal" : "") +
    (filter.SmoothingNeighbours > 0 ? ", smoothing" : "") + "): " + std::to_string(cloud.Positions.size()) +
    " points");
  doc["expectedDepthError"] = nlohmann::json::array();
  std::string curve = "Expected depth error for 0.5 px disparity error:";
  for (double z : { 25.0, 50.0, 75.0, 100.0, 150.0, 200.0 })
  {
    const double e = rec::ExpectedDepthError(z, rig.Focal(), rig.Baseline(), 0.5);
    doc["expectedDepthError"].push_back({ { "depth", z }, { "error", e } });
    curve += " " + Fixed(z, 0) + " mm: " + Fixed(e, 2) + ";";
  }
  out.Line(curve);
  out.Line("Wrote " + outPath);
  if (args.Has("picture"))
  {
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
      "usage: lapnav reconstruct --left L.png --right R.png --calib DIR|stereo.yml [--mask M.png]\n"
      "                          [--camera-pose CameraToTracker] [--hand-eye CameraToMarker] --out cloud.ply\n"
      "                          [--method midpoint|opencv] [--matcher sgbm|sgbm3|hh|bm] [--num-disparities 64]\n"
      "                          [--block-size 5] [--uniqueness 10] [--min-depth 1] [--max-depth 500] [--step 1]\n"
      "                          [--voxel 1] [--no-outliers] [--outlier-neighbours 16] [--outlier-sd 2]\n"
      "                          [--smooth N] [--picture cloud.png] [--json]\n"
      "  Rectifies, matches (OpenCV StereoSGBM), triangulates (ray midpoint or OpenCV's Q), keeps depths\n"
      "  within the limits, places the patch through the camera pose (with --hand-eye, --camera-pose is\n"
      "  MarkerToTracker), filters it (voxel grid, statistical outliers, optional local-plane smoothing)\n"
      "  and writes a point cloud with the video colours. Prints the rig's expected depth error.",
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
