#include "vtkSlicerOverlayLogic.h"

#include "vtkMRMLDisplayNode.h"
#include "vtkMRMLMarkupsNode.h"
#include "vtkMRMLModelNode.h"
#include "vtkMRMLPointCloudNode.h"
#include "vtkMRMLScene.h"

#include <vtkCommand.h>
#include <vtkGeneralTransform.h>
#include <vtkNew.h>
#include <vtkObjectFactory.h>
#include <vtkPolyData.h>
#include <vtkTransformPolyDataFilter.h>

#include <Eigen/Dense>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <stdexcept>

namespace prj = lapnav::projection;

vtkStandardNewMacro(vtkSlicerOverlayLogic);

void vtkSlicerOverlayLogic::PrintSelf(ostream& os, vtkIndent indent)
{
  this->Superclass::PrintSelf(os, indent);
}

namespace
{
std::string Lower(std::string s)
{
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return s;
}

void RequireRigid(const Eigen::Matrix4d& m)
{
  const Eigen::Matrix3d r = m.topLeftCorner<3, 3>();
  if (!m.allFinite() || (r.transpose() * r - Eigen::Matrix3d::Identity()).norm() > 1e-4 ||
    r.determinant() < 0.0 || (m.row(3) - Eigen::RowVector4d(0, 0, 0, 1)).norm() > 1e-9)
  {
    throw std::invalid_argument("the camera pose (CameraToWorld) is not a rigid transform");
  }
}

bool Wanted(vtkMRMLNode* node, const std::vector<std::string>& ids)
{
  return ids.empty() || std::find(ids.begin(), ids.end(), node->GetID()) != ids.end();
}
} // namespace

vtkSlicerOverlayLogic::Result vtkSlicerOverlayLogic::RenderOverlay(vtkMRMLScene* scene,
  const lapnav::reconstruction::Image& frame, const Eigen::Matrix4d& cameraToWorld, const Options& options)
{
  if (!scene)
  {
    throw std::invalid_argument("overlay: no scene");
  }
  RequireRigid(cameraToWorld);
  for (const std::string& id : options.NodeIDs)
  {
    if (!scene->GetNodeByID(id))
    {
      throw std::invalid_argument("overlay: the scene has no node '" + id + "'");
    }
  }
  const Eigen::Matrix4d worldToCamera = cameraToWorld.inverse();
  Result result;
  std::vector<vtkSmartPointer<vtkPolyData>> keep;
  std::vector<prj::OverlaySurface> surfaces;
  for (vtkMRMLNode* n : scene->GetNodesByClass("vtkMRMLModelNode"))
  {
    auto* model = vtkMRMLModelNode::SafeDownCast(n);
    vtkMRMLDisplayNode* display = model ? model->GetDisplayNode() : nullptr;
    if (!model || !model->GetPolyData() || model->GetPolyData()->GetNumberOfPoints() == 0 ||
      !Wanted(model, options.NodeIDs) || (options.NodeIDs.empty() && display && !display->GetVisibility()))
    {
      continue;
    }
    // World coordinates through the node's transforms (linear or not).
    vtkNew<vtkGeneralTransform> toWorld;
    model->GetParentTransformToWorld(toWorld);
    vtkNew<vtkTransformPolyDataFilter> moved;
    moved->SetInputData(model->GetPolyData());
    moved->SetTransform(toWorld);
    moved->Update();
    auto world = vtkSmartPointer<vtkPolyData>::New();
    world->DeepCopy(moved->GetOutput());
    keep.push_back(world);
    prj::OverlaySurface s;
    s.Surface = world;
    s.ModelToCamera = worldToCamera;
    s.Name = model->GetName() ? model->GetName() : "";
    if (display)
    {
      double c[3];
      display->GetColor(c);
      s.SurfaceColour = { { c[0], c[1], c[2] } };
      s.Opacity = display->GetOpacity();
    }
    if (options.Opacity >= 0.0)
    {
      s.Opacity = options.Opacity;
    }
    const bool cloud = model->IsA("vtkMRMLPointCloudNode") != 0;
    s.Occludes = !cloud;
    s.Outline = !cloud;
    surfaces.push_back(s);
    result.ModelNames.push_back(s.Name);
  }
  std::vector<prj::OverlayMarker> markers;
  for (vtkMRMLNode* n : scene->GetNodesByClass("vtkMRMLMarkupsNode"))
  {
    auto* markups = vtkMRMLMarkupsNode::SafeDownCast(n);
    vtkMRMLDisplayNode* display = markups ? markups->GetDisplayNode() : nullptr;
    if (!markups || !Wanted(markups, options.NodeIDs) ||
      (options.NodeIDs.empty() && display && !display->GetVisibility()))
    {
      continue;
    }
    const std::string name = markups->GetName() ? markups->GetName() : "";
    const bool fiducial = Lower(name).find("fiducial") != std::string::npos;
    for (int i = 0; i < markups->GetNumberOfControlPoints(); ++i)
    {
      double w[3];
      if (!markups->GetNthControlPointPositionWorld(i, w) || !std::isfinite(w[0] + w[1] + w[2]))
      {
        continue;
      }
      prj::OverlayMarker m;
      m.PositionInCamera = worldToCamera.topLeftCorner<3, 3>() * Eigen::Vector3d(w[0], w[1], w[2]) +
        worldToCamera.topRightCorner<3, 1>();
      m.Label = markups->GetNthControlPointLabel(i);
      m.Kind = fiducial ? prj::MarkerKind::Fiducial : prj::MarkerKind::Target;
      if (display)
      {
        double c[3];
        display->GetColor(c);
        m.MarkerColour = { { c[0], c[1], c[2] } };
      }
      markers.push_back(m);
      MarkerReport report;
      report.NodeName = name;
      report.Label = m.Label;
      report.Fiducial = fiducial;
      result.Markers.push_back(report);
    }
  }
  if (surfaces.empty() && markers.empty())
  {
    throw std::invalid_argument("overlay: nothing to draw (no visible model or markups in the scene)");
  }
  result.Overlay = prj::RenderOverlay(frame, surfaces, markers, options.Overlay);
  for (std::size_t i = 0; i < result.Markers.size(); ++i)
  {
    result.Markers[i].State = result.Overlay.Markers[i];
  }
  return result;
}

std::vector<std::string> vtkSlicerOverlayLogic::RenderOverlayVideo(vtkMRMLScene* scene, const std::string& videoPath,
  const Eigen::Matrix4d& cameraToWorld, const Options& options, const std::string& outputPath, int maxFrames)
{
  const std::vector<lapnav::reconstruction::Image> frames = prj::ReadVideoFrames(videoPath, maxFrames);
  std::vector<lapnav::reconstruction::Image> drawn;
  for (std::size_t i = 0; i < frames.size(); ++i)
  {
    drawn.push_back(this->RenderOverlay(scene, frames[i], cameraToWorld, options).Overlay.Picture);
    double fraction = static_cast<double>(i + 1) / frames.size();
    this->InvokeEvent(vtkCommand::ProgressEvent, &fraction);
  }
  return prj::WriteVideo(drawn, outputPath, 25.0);
}
