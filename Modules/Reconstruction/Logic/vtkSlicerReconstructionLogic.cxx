#include "vtkSlicerReconstructionLogic.h"

#include "vtkMRMLLinearTransformNode.h"
#include "vtkMRMLPointCloudNode.h"
#include "vtkMRMLScene.h"

#include <vtkCommand.h>
#include <vtkMatrix4x4.h>
#include <vtkNew.h>
#include <vtkObjectFactory.h>
#include <vtkPoints.h>
#include <vtkUnsignedCharArray.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <memory>
#include <sstream>
#include <stdexcept>
#include <utility>

namespace rec = lapnav::reconstruction;

vtkStandardNewMacro(vtkSlicerReconstructionLogic);

void vtkSlicerReconstructionLogic::PrintSelf(ostream& os, vtkIndent indent)
{
  this->Superclass::PrintSelf(os, indent);
}

namespace
{
std::string Milliseconds(double seconds)
{
  std::ostringstream s;
  s.setf(std::ios::fixed);
  s.precision(1);
  s << 1000.0 * seconds << " ms";
  return s.str();
}

std::string FrameName(const vtkSlicerReconstructionLogic::Frame& frame, std::size_t index)
{
  return frame.Name.empty() ? "frame " + std::to_string(index + 1) : frame.Name;
}
} // namespace

vtkSlicerReconstructionLogic::Result vtkSlicerReconstructionLogic::Reconstruct(vtkMRMLScene* scene,
  const lapnav::calibration::StereoCalibration& calibration, const std::vector<Frame>& frames, const Options& options,
  vtkMRMLPointCloudNode* output)
{
  if (!scene)
  {
    throw std::invalid_argument("reconstruction needs a scene");
  }
  if (frames.empty())
  {
    throw std::invalid_argument("reconstruction needs at least one stereo pair");
  }
  if (output && output->GetScene() != scene)
  {
    throw std::invalid_argument(std::string("the output point cloud '") + (output->GetName() ? output->GetName() : "") +
      "' is not in the scene");
  }
  if (!(options.TrackingTolerance >= 0.0) || !std::isfinite(options.TrackingTolerance))
  {
    throw std::invalid_argument("the tracking tolerance must be finite and >= 0 s, not " +
      std::to_string(options.TrackingTolerance));
  }
  // Frames take their pose from one of three places; the camera node wins.
  Eigen::Matrix4d nodePose = Eigen::Matrix4d::Identity();
  const bool fromNode = !options.CameraTransformNodeID.empty();
  if (fromNode)
  {
    auto* node = vtkMRMLLinearTransformNode::SafeDownCast(scene->GetNodeByID(options.CameraTransformNodeID));
    if (!node)
    {
      throw std::invalid_argument("camera transform node '" + options.CameraTransformNodeID +
        "' is not a linear transform node of the scene");
    }
    vtkNew<vtkMatrix4x4> m;
    if (!node->GetMatrixTransformToWorld(m))
    {
      throw std::invalid_argument("camera transform node '" + options.CameraTransformNodeID +
        "' is not linear to world");
    }
    for (int r = 0; r < 4; ++r)
    {
      for (int c = 0; c < 4; ++c)
      {
        nodePose(r, c) = m->GetElement(r, c);
      }
    }
  }
  const bool tracked = !fromNode && !options.TrackedPoses.empty();

  Result result;
  std::vector<rec::ColouredPoints> placed;
  // One rectification per image size (a sequence has one).
  std::map<std::pair<int, int>, std::unique_ptr<rec::StereoRectification>> rigs;
  const double share = 0.9 / static_cast<double>(frames.size());
  for (std::size_t i = 0; i < frames.size(); ++i)
  {
    const Frame& frame = frames[i];
    FrameReport report;
    report.Name = FrameName(frame, i);
    double progress = share * static_cast<double>(i);
    this->InvokeEvent(vtkCommand::ProgressEvent, &progress);
    Eigen::Matrix4d markerToTracker = fromNode ? nodePose : frame.Pose;
    if (tracked)
    {
      if (!std::isfinite(frame.Time))
      {
        throw std::invalid_argument(report.Name + " has no time stamp, needed to find its tracked pose");
      }
      const std::optional<rec::TimedPose> pose =
        rec::PoseForFrame(options.TrackedPoses, frame.Time, options.TrackingTolerance);
      // The nearest pose, for the report even when it is too far away.
      double gap = std::numeric_limits<double>::infinity();
      for (const rec::TimedPose& p : options.TrackedPoses)
      {
        gap = std::min(gap, std::abs(p.Time - frame.Time));
      }
      report.TrackingGap = gap;
      if (!pose)
      {
        report.Skipped = "no tracking within " + Milliseconds(options.TrackingTolerance) + ": nearest " +
          Milliseconds(gap) + " away";
        result.Frames.push_back(report);
        ++result.SkippedFrames;
        continue;
      }
      markerToTracker = pose->MarkerToTracker;
    }
    try
    {
      rec::RequireValidImage(frame.Left, "left image");
      const std::pair<int, int> size(frame.Left.Width, frame.Left.Height);
      std::unique_ptr<rec::StereoRectification>& rig = rigs[size];
      if (!rig)
      {
        rig = std::make_unique<rec::StereoRectification>(
          calibration, size.first, size.second, options.Reconstruction.RectificationAlpha);
      }
      if (result.RectifiedFocal == 0.0)
      {
        result.RectifiedFocal = rig->Focal();
        result.Baseline = rig->Baseline();
      }
      rec::ReconstructionOptions reconstruction = options.Reconstruction;
      reconstruction.Progress = [this, progress, share](double f, const std::string&) {
        double fraction = progress + share * f;
        this->InvokeEvent(vtkCommand::ProgressEvent, &fraction);
      };
      rec::StereoPatch patch = rec::ReconstructStereoPair(*rig, frame.Left, frame.Right, frame.Mask, reconstruction);
      report.MaskPixels = patch.MaskPixels;
      report.ValidDisparities = patch.ValidDisparities;
      report.Points = patch.PointsInCamera.size();
      if (!patch.PointsInCamera.empty())
      {
        std::vector<double> depths;
        depths.reserve(patch.PointsInCamera.size());
        for (const Eigen::Vector3d& p : patch.PointsInCamera)
        {
          depths.push_back(p.z());
        }
        std::nth_element(depths.begin(), depths.begin() + static_cast<std::ptrdiff_t>(depths.size() / 2), depths.end());
        report.MedianDepth = depths[depths.size() / 2];
      }
      report.CameraToTracker = rec::CameraToTracker(markerToTracker, options.CameraToMarker);
      placed.push_back(rec::TransformCloud(rec::ToCloud(std::move(patch)), report.CameraToTracker));
    }
    catch (const std::invalid_argument& e)
    {
      throw std::invalid_argument(report.Name + ": " + e.what());
    }
    catch (const std::exception& e)
    {
      throw std::runtime_error(report.Name + ": " + e.what());
    }
    report.Used = true;
    ++result.UsedFrames;
    result.Frames.push_back(report);
  }
  if (placed.empty())
  {
    throw std::runtime_error("no frame was used: none of the " + std::to_string(frames.size()) +
      " frames has tracking within " + Milliseconds(options.TrackingTolerance));
  }
  double fraction = 0.9;
  this->InvokeEvent(vtkCommand::ProgressEvent, &fraction);
  rec::ColouredPoints composite = rec::Composite(placed);
  placed.clear();
  result.CompositePoints = composite.Positions.size();
  const rec::ColouredPoints cloud = rec::FilterCloud(composite, options.Filter);
  result.FilteredPoints = cloud.Positions.size();
  if (cloud.Positions.empty())
  {
    throw std::runtime_error("no point left after the depth limits and filtering (" +
      std::to_string(result.CompositePoints) + " points composited)");
  }

  // Only now is the scene changed.
  vtkNew<vtkPoints> points;
  points->SetDataTypeToDouble();
  points->SetNumberOfPoints(static_cast<vtkIdType>(cloud.Positions.size()));
  vtkNew<vtkUnsignedCharArray> colours;
  colours->SetNumberOfComponents(3);
  colours->SetName(vtkMRMLPointCloudNode::GetColorArrayName());
  const bool coloured = cloud.PointColours.size() == cloud.Positions.size();
  if (coloured)
  {
    colours->SetNumberOfTuples(static_cast<vtkIdType>(cloud.Positions.size()));
  }
  for (std::size_t i = 0; i < cloud.Positions.size(); ++i)
  {
    points->SetPoint(static_cast<vtkIdType>(i), cloud.Positions[i].data());
    if (coloured)
    {
      colours->SetTypedTuple(static_cast<vtkIdType>(i), cloud.PointColours[i].data());
    }
  }
  vtkSmartPointer<vtkMRMLPointCloudNode> node = output;
  if (!node)
  {
    node = vtkSmartPointer<vtkMRMLPointCloudNode>::New();
    node->SetName(options.OutputName.c_str());
  }
  node->SetPoints(points);
  if (coloured)
  {
    node->SetColors(colours);
  }
  if (!output)
  {
    scene->AddNode(node);
    node->CreateDefaultDisplayNodes();
  }
  result.Node = node;
  fraction = 1.0;
  this->InvokeEvent(vtkCommand::ProgressEvent, &fraction);
  return result;
}
