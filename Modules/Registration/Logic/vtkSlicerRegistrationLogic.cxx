#include "vtkSlicerRegistrationLogic.h"

#include "RegistrationVtk.h"

#include "vtkMRMLLinearTransformNode.h"
#include "vtkMRMLMarkupsNode.h"
#include "vtkMRMLModelNode.h"
#include "vtkMRMLScene.h"
#include "vtkMRMLTransformNode.h"

#include <vtkCommand.h>
#include <vtkGeneralTransform.h>
#include <vtkMatrix4x4.h>
#include <vtkNew.h>
#include <vtkObjectFactory.h>
#include <vtkPolyData.h>

#include <algorithm>
#include <cmath>
#include <set>
#include <stdexcept>

namespace reg = lapnav::registration;

vtkStandardNewMacro(vtkSlicerRegistrationLogic);

namespace
{
std::string NodeID(vtkMRMLNode* node)
{
  return node && node->GetID() ? node->GetID() : "";
}

std::string NodeName(vtkMRMLNode* node)
{
  return node && node->GetName() ? node->GetName() : NodeID(node);
}

// The parent chain of `node` as a matrix when it is linear (identity without a parent).
bool ParentMatrixToWorld(vtkMRMLTransformableNode* node, Eigen::Matrix4d& matrix)
{
  matrix.setIdentity();
  vtkMRMLTransformNode* parent = node->GetParentTransformNode();
  if (!parent)
  {
    return true;
  }
  vtkNew<vtkMatrix4x4> m;
  if (!parent->GetMatrixTransformToWorld(m))
  {
    return false;
  }
  matrix = reg::FromVtkMatrix(m);
  return true;
}

// Points of a model in world coordinates (through linear or warping parents).
reg::Points ModelPointsToWorld(vtkMRMLModelNode* model)
{
  reg::Points points = reg::PointsFromPolyData(model->GetPolyData());
  Eigen::Matrix4d matrix;
  if (ParentMatrixToWorld(model, matrix))
  {
    return reg::TransformPoints(matrix, points);
  }
  vtkNew<vtkGeneralTransform> toWorld;
  model->GetParentTransformToWorld(toWorld);
  for (Eigen::Vector3d& p : points)
  {
    double in[3] = { p.x(), p.y(), p.z() };
    double out[3];
    toWorld->TransformPoint(in, out);
    p = Eigen::Vector3d(out[0], out[1], out[2]);
  }
  return points;
}

// The model's surface in world coordinates. Normals follow a linear chain
// (inverse transpose, so that non-rigid parents keep them perpendicular);
// a mirroring chain reverses the triangles so that their winding still
// gives the outward side, which hidden-surface removal relies on. Under a
// warp the normals are dropped and re-derived by the algorithm.
reg::Surface ModelSurfaceToWorld(vtkMRMLModelNode* model)
{
  reg::Surface surface = reg::SurfaceFromPolyData(model->GetPolyData());
  Eigen::Matrix4d matrix;
  if (!ParentMatrixToWorld(model, matrix))
  {
    surface.points = ModelPointsToWorld(model);
    surface.normals.clear();
    return surface;
  }
  surface.points = reg::TransformPoints(matrix, surface.points);
  const Eigen::Matrix3d linear = matrix.topLeftCorner<3, 3>();
  if (std::abs(linear.determinant()) < 1e-12)
  {
    throw std::invalid_argument("the fixed node's parent transform is singular");
  }
  const Eigen::Matrix3d normalMatrix = linear.inverse().transpose();
  for (Eigen::Vector3d& n : surface.normals)
  {
    Eigen::Vector3d t = normalMatrix * n;
    double length = t.norm();
    n = length > 0.0 ? Eigen::Vector3d(t / length) : Eigen::Vector3d::Zero();
  }
  if (linear.determinant() < 0.0)
  {
    for (std::array<int, 3>& triangle : surface.triangles)
    {
      std::swap(triangle[1], triangle[2]);
    }
  }
  return surface;
}

// Whether `node` lies below `transform` in the hierarchy.
bool IsUnder(vtkMRMLNode* node, vtkMRMLTransformNode* transform)
{
  auto* transformable = vtkMRMLTransformableNode::SafeDownCast(node);
  vtkMRMLTransformNode* parent = transformable ? transformable->GetParentTransformNode() : nullptr;
  return transform && parent && transform->IsTransformNodeMyChildOrSelf(parent);
}

// World points of a moving node under `output` expressed in the frame just
// below it (the output has no parent, so its matrix maps that frame to world):
// the registration result then goes into `output` and carries the node onto
// the fixed one.
void RemoveOutputFrame(reg::Points& points, vtkMRMLNode* moving, vtkMRMLLinearTransformNode* output)
{
  if (!IsUnder(moving, output))
  {
    return;
  }
  vtkNew<vtkMatrix4x4> matrix;
  output->GetMatrixTransformToParent(matrix);
  const Eigen::Matrix4d toWorld = reg::FromVtkMatrix(matrix);
  if (std::abs(toWorld.topLeftCorner<3, 3>().determinant()) < 1e-12)
  {
    throw std::invalid_argument("the output transform '" + NodeName(output) +
      "' above the moving node is singular: reset it before registering");
  }
  points = reg::TransformPoints(toWorld.inverse(), points);
}

bool IsDefined(vtkMRMLMarkupsNode* markups, int n)
{
  const vtkMRMLMarkupsNode::ControlPoint* point = markups->GetNthControlPoint(n);
  return point && point->PositionStatus == vtkMRMLMarkupsNode::PositionDefined;
}

Eigen::Vector3d WorldPosition(vtkMRMLMarkupsNode* markups, int n)
{
  double p[3];
  markups->GetNthControlPointPositionWorld(n, p);
  return Eigen::Vector3d(p[0], p[1], p[2]);
}

reg::Points DefinedWorldPositions(vtkMRMLMarkupsNode* markups, std::vector<std::string>* labels = nullptr)
{
  reg::Points points;
  for (int i = 0; i < markups->GetNumberOfControlPoints(); ++i)
  {
    if (IsDefined(markups, i))
    {
      points.push_back(WorldPosition(markups, i));
      if (labels)
      {
        labels->push_back(markups->GetNthControlPointLabel(i));
      }
    }
  }
  return points;
}

// Labels pair the lists only when they say unambiguously which point is which.
bool LabelsPairUp(vtkMRMLMarkupsNode* moving, vtkMRMLMarkupsNode* fixed)
{
  if (moving->GetNumberOfControlPoints() != fixed->GetNumberOfControlPoints())
  {
    return false;
  }
  std::set<std::string> movingLabels;
  std::set<std::string> fixedLabels;
  for (int i = 0; i < moving->GetNumberOfControlPoints(); ++i)
  {
    std::string m = moving->GetNthControlPointLabel(i);
    std::string f = fixed->GetNthControlPointLabel(i);
    if (m.empty() || f.empty() || !movingLabels.insert(m).second || !fixedLabels.insert(f).second)
    {
      return false;
    }
  }
  return movingLabels == fixedLabels;
}
} // namespace

vtkSlicerRegistrationLogic::vtkSlicerRegistrationLogic() = default;
vtkSlicerRegistrationLogic::~vtkSlicerRegistrationLogic() = default;

void vtkSlicerRegistrationLogic::PrintSelf(ostream& os, vtkIndent indent)
{
  this->Superclass::PrintSelf(os, indent);
  os << indent << "Scene: " << this->Scene.GetPointer() << "\n";
  os << indent << "Transforms with undo steps: " << this->UndoStacks.size() << "\n";
  for (const auto& entry : this->UndoStacks)
  {
    os << indent.GetNextIndent() << entry.first << ": " << entry.second.size() << "\n";
  }
}

void vtkSlicerRegistrationLogic::SetMRMLScene(vtkMRMLScene* scene)
{
  if (this->Scene == scene)
  {
    return;
  }
  this->Scene = scene;
  // Node IDs are only unique within one scene.
  this->UndoStacks.clear();
  this->Modified();
}

vtkMRMLScene* vtkSlicerRegistrationLogic::GetMRMLScene() const
{
  return this->Scene;
}

const char* vtkSlicerRegistrationLogic::PairingAsString(Pairing pairing)
{
  return pairing == Pairing::ByLabel ? "label" : "order";
}

void vtkSlicerRegistrationLogic::ReportProgress(double fraction)
{
  this->InvokeEvent(vtkCommand::ProgressEvent, &fraction);
}

std::string vtkSlicerRegistrationLogic::CheckOutput(
  vtkMRMLNode* moving, vtkMRMLNode* fixed, vtkMRMLLinearTransformNode* output) const
{
  if (!this->Scene)
  {
    return "no scene: call SetMRMLScene first";
  }
  for (vtkMRMLNode* node : { moving, fixed })
  {
    if (node->GetScene() != this->Scene.GetPointer() || NodeID(node).empty())
    {
      return "node '" + NodeName(node) + "' is not in the logic's scene";
    }
  }
  if (!output)
  {
    return "";
  }
  if (output->GetScene() != this->Scene.GetPointer() || NodeID(output).empty())
  {
    return "output transform '" + NodeName(output) + "' is not in the logic's scene";
  }
  if (output->GetParentTransformNode())
  {
    return "output transform '" + NodeName(output) +
      "' has a parent transform: the result is a world-to-world matrix, put the output at the top of the hierarchy";
  }
  // The moving node may sit under the output (the model under its
  // registration transform): it is then registered in the frame below the
  // output. The fixed node may not: the target would move with the result.
  if (IsUnder(fixed, output))
  {
    return "the fixed node '" + NodeName(fixed) + "' is under the output transform '" + NodeName(output) +
      "': its world coordinates would change with the result";
  }
  return "";
}

vtkMRMLLinearTransformNode* vtkSlicerRegistrationLogic::WriteResult(const Eigen::Matrix4d& transform,
  vtkMRMLNode* moving, vtkMRMLNode* fixed, vtkMRMLLinearTransformNode* output, const std::string& newName)
{
  if (!output)
  {
    output = vtkMRMLLinearTransformNode::SafeDownCast(
      this->Scene->AddNewNodeByClass("vtkMRMLLinearTransformNode", newName));
    if (!output)
    {
      return nullptr;
    }
  }
  else
  {
    UndoStep step;
    step.Matrix = vtkSmartPointer<vtkMatrix4x4>::New();
    output->GetMatrixTransformToParent(step.Matrix);
    const char* movingID = output->GetNodeReferenceID(MovingReferenceRole());
    const char* fixedID = output->GetNodeReferenceID(FixedReferenceRole());
    step.MovingID = movingID ? movingID : "";
    step.FixedID = fixedID ? fixedID : "";
    std::vector<UndoStep>& stack = this->UndoStacks[output->GetID()];
    stack.push_back(step);
    if (stack.size() > MaximumUndoSteps)
    {
      stack.erase(stack.begin());
    }
  }
  vtkNew<vtkMatrix4x4> matrix;
  reg::ToVtkMatrix(transform, matrix);
  output->SetMatrixTransformToParent(matrix);
  output->SetNodeReferenceID(MovingReferenceRole(), moving->GetID());
  output->SetNodeReferenceID(FixedReferenceRole(), fixed->GetID());
  return output;
}

vtkSlicerRegistrationLogic::PairedPointResult vtkSlicerRegistrationLogic::RegisterPairedPoints(
  vtkMRMLMarkupsNode* moving, vtkMRMLMarkupsNode* fixed, vtkMRMLLinearTransformNode* output,
  const PairedPointOptions& options)
{
  PairedPointResult result;
  this->ReportProgress(0.0);
  auto refuse = [&](const std::string& message) {
    result.ErrorMessage = message;
    this->ReportProgress(1.0);
    return result;
  };
  if (!moving || !fixed)
  {
    return refuse("paired-point registration needs a moving and a fixed markups node");
  }
  std::string problem = this->CheckOutput(moving, fixed, output);
  if (!problem.empty())
  {
    return refuse(problem);
  }
  if (!(std::isnan(options.Fle) || (std::isfinite(options.Fle) && options.Fle >= 0.0)))
  {
    return refuse("the FLE must be a finite number of millimetres >= 0");
  }

  result.PairedBy = LabelsPairUp(moving, fixed) ? Pairing::ByLabel : Pairing::ByOrder;
  if (result.PairedBy == Pairing::ByOrder && moving->GetNumberOfControlPoints() != fixed->GetNumberOfControlPoints())
  {
    return refuse("control point counts differ (moving '" + NodeName(moving) + "' has " +
      std::to_string(moving->GetNumberOfControlPoints()) + ", fixed '" + NodeName(fixed) + "' has " +
      std::to_string(fixed->GetNumberOfControlPoints()) + ") and their labels do not pair them up");
  }
  reg::Points movingPoints;
  reg::Points fixedPoints;
  for (int i = 0; i < moving->GetNumberOfControlPoints(); ++i)
  {
    int j = result.PairedBy == Pairing::ByLabel ? fixed->GetControlPointIndexByLabel(moving->GetNthControlPointLabel(i)) : i;
    if (!IsDefined(moving, i) || !IsDefined(fixed, j))
    {
      continue;
    }
    result.MovingIndices.push_back(i);
    result.FixedIndices.push_back(j);
    result.Labels.push_back(moving->GetNthControlPointLabel(i));
    movingPoints.push_back(WorldPosition(moving, i));
    fixedPoints.push_back(WorldPosition(fixed, j));
  }

  try
  {
    RemoveOutputFrame(movingPoints, moving, output);
    reg::PairedPointResult fit = reg::RegisterPairedPoints(fixedPoints, movingPoints, options.Algorithm);
    result.Transform = fit.transform;
    result.Scale = fit.scale;
    result.Fre = fit.fre;
    result.Residuals = fit.residualLengths;
    result.WorstPair = static_cast<int>(
      std::max_element(result.Residuals.begin(), result.Residuals.end()) - result.Residuals.begin());
    this->ReportProgress(0.5);
    if (movingPoints.size() >= 4)
    {
      reg::LeaveOneOutResult loo = reg::LeaveOneOut(fixedPoints, movingPoints, options.Algorithm, options.LeaveOneOut);
      result.LeaveOneOutErrors = loo.errors;
      result.Suspect = loo.suspect;
    }
    result.FleEstimated = std::isnan(options.Fle);
    result.Fle = result.FleEstimated ? reg::EstimateFleFromFre(movingPoints.size(), result.Fre) : options.Fle;
    result.ExpectedFre = std::sqrt(std::max(0.0, reg::ExpectedFreSquared(movingPoints.size(), result.Fle)));
    if (options.Targets)
    {
      reg::Points targets = DefinedWorldPositions(options.Targets, &result.TargetLabels);
      result.ExpectedTre = reg::ExpectedTre(movingPoints, targets, result.Fle);
    }
  }
  catch (const std::exception& e)
  {
    return refuse(e.what());
  }

  result.OutputTransform = this->WriteResult(result.Transform, moving, fixed, output,
    NodeName(moving) + "ToFixed");
  if (!result.OutputTransform)
  {
    return refuse("could not add a linear transform node to the scene");
  }
  result.OutputTransformCreated = output == nullptr;
  result.Success = true;
  this->ReportProgress(1.0);
  return result;
}

vtkSlicerRegistrationLogic::IcpResult vtkSlicerRegistrationLogic::RegisterIcp(
  vtkMRMLNode* moving, vtkMRMLNode* fixed, vtkMRMLLinearTransformNode* output, const reg::IcpOptions& options)
{
  IcpResult result;
  this->ReportProgress(0.0);
  auto refuse = [&](const std::string& message) {
    result.ErrorMessage = message;
    this->ReportProgress(1.0);
    return result;
  };
  if (!moving || !fixed)
  {
    return refuse("ICP needs a moving and a fixed node");
  }
  auto* movingMarkups = vtkMRMLMarkupsNode::SafeDownCast(moving);
  auto* movingModel = vtkMRMLModelNode::SafeDownCast(moving);
  auto* fixedModel = vtkMRMLModelNode::SafeDownCast(fixed);
  if (!movingMarkups && !movingModel)
  {
    return refuse(std::string("the moving node must be a model, point cloud or markups node, not ") +
      moving->GetClassName());
  }
  if (!fixedModel)
  {
    return refuse(std::string("the fixed node must be a model or point cloud node, not ") + fixed->GetClassName());
  }
  std::string problem = this->CheckOutput(moving, fixed, output);
  if (!problem.empty())
  {
    return refuse(problem);
  }
  if (!fixedModel->GetPolyData() || fixedModel->GetNumberOfPoints() == 0)
  {
    return refuse("the fixed node '" + NodeName(fixed) + "' has no points");
  }
  if (movingModel && (!movingModel->GetPolyData() || movingModel->GetNumberOfPoints() == 0))
  {
    return refuse("the moving node '" + NodeName(moving) + "' has no points");
  }

  try
  {
    reg::Points movingPoints = movingMarkups ? DefinedWorldPositions(movingMarkups) : ModelPointsToWorld(movingModel);
    RemoveOutputFrame(movingPoints, moving, output);
    reg::Surface surface = ModelSurfaceToWorld(fixedModel);
    result.NumberOfMovingPoints = static_cast<int>(movingPoints.size());
    result.NumberOfFixedPoints = static_cast<int>(surface.points.size());
    this->ReportProgress(0.1);
    result.Icp = reg::RegisterIcp(movingPoints, surface, options);
  }
  catch (const std::exception& e)
  {
    return refuse(e.what());
  }
  if (result.Icp.stopReason == reg::IcpStopReason::TooFewInliers ||
    result.Icp.stopReason == reg::IcpStopReason::Degenerate)
  {
    return refuse("ICP failed: " + result.Icp.message);
  }

  result.OutputTransform = this->WriteResult(result.Icp.transform, moving, fixed, output, NodeName(moving) + "ToFixed");
  if (!result.OutputTransform)
  {
    return refuse("could not add a linear transform node to the scene");
  }
  result.OutputTransformCreated = output == nullptr;
  result.Success = true;
  this->ReportProgress(1.0);
  return result;
}

vtkSlicerRegistrationLogic::PairedPointResult vtkSlicerRegistrationLogic::RegisterPairedPoints(
  vtkMRMLMarkupsNode* moving, vtkMRMLMarkupsNode* fixed, vtkMRMLLinearTransformNode* output)
{
  return this->RegisterPairedPoints(moving, fixed, output, PairedPointOptions());
}

vtkSlicerRegistrationLogic::IcpResult vtkSlicerRegistrationLogic::RegisterIcp(
  vtkMRMLNode* moving, vtkMRMLNode* fixed, vtkMRMLLinearTransformNode* output)
{
  return this->RegisterIcp(moving, fixed, output, reg::IcpOptions());
}

bool vtkSlicerRegistrationLogic::Undo(vtkMRMLLinearTransformNode* transform)
{
  if (!transform || !transform->GetID())
  {
    return false;
  }
  auto it = this->UndoStacks.find(transform->GetID());
  if (it == this->UndoStacks.end() || it->second.empty())
  {
    return false;
  }
  UndoStep step = it->second.back();
  it->second.pop_back();
  if (it->second.empty())
  {
    this->UndoStacks.erase(it);
  }
  transform->SetMatrixTransformToParent(step.Matrix);
  const std::pair<const char*, const std::string*> roles[] = { { MovingReferenceRole(), &step.MovingID },
    { FixedReferenceRole(), &step.FixedID } };
  for (const auto& role : roles)
  {
    if (role.second->empty())
    {
      transform->RemoveNodeReferenceIDs(role.first);
    }
    else
    {
      transform->SetNodeReferenceID(role.first, *role.second);
    }
  }
  return true;
}

int vtkSlicerRegistrationLogic::GetNumberOfUndoSteps(vtkMRMLLinearTransformNode* transform) const
{
  if (!transform || !transform->GetID())
  {
    return 0;
  }
  auto it = this->UndoStacks.find(transform->GetID());
  return it == this->UndoStacks.end() ? 0 : static_cast<int>(it->second.size());
}

void vtkSlicerRegistrationLogic::ClearUndo()
{
  this->UndoStacks.clear();
}
