#include "vtkSlicerRegistrationWorkflowLogic.h"

#include "vtkSlicerRegistrationLogic.h"

#include "ClosestPointLocators.h"
#include "RegistrationVtk.h"
#include "SimulatedToolSource.h"

#include "vtkMRMLLinearTransformNode.h"
#include "vtkMRMLMarkupsFiducialNode.h"
#include "vtkMRMLModelNode.h"
#include "vtkMRMLPointCloudNode.h"
#include "vtkMRMLScene.h"
#include "vtkMRMLScriptedModuleNode.h"

#include <vtkMatrix4x4.h>
#include <vtkNew.h>
#include <vtkObjectFactory.h>
#include <vtkPoints.h>
#include <vtkPolyData.h>

#include <Eigen/SVD>

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <limits>
#include <locale>
#include <sstream>

namespace reg = lapnav::registration;

vtkStandardNewMacro(vtkSlicerRegistrationWorkflowLogic);

namespace
{
using Logic = vtkSlicerRegistrationWorkflowLogic;

const char* const StepNames[] = { "planning", "landmarkAcquisition", "surfaceAcquisition", "fiducialStorage",
  "secondaryRegistration", "complete" };

// Every node the workflow keeps, with the class it must have.
struct RoleClass
{
  const char* Role;
  const char* ClassName;
};
const RoleClass KeptNodes[] = { { "plannedLandmarks", "vtkMRMLMarkupsFiducialNode" },
  { "acquiredLandmarks", "vtkMRMLMarkupsFiducialNode" }, { "surfacePoints", "vtkMRMLPointCloudNode" },
  { "initialAlignment", "vtkMRMLLinearTransformNode" }, { "primaryRegistration", "vtkMRMLLinearTransformNode" },
  { "acquiredFiducials", "vtkMRMLMarkupsFiducialNode" }, { "storedFiducials", "vtkMRMLMarkupsFiducialNode" },
  { "reacquiredFiducials", "vtkMRMLMarkupsFiducialNode" },
  { "secondaryRegistration", "vtkMRMLLinearTransformNode" } };

std::string Number(double value, int digits = 17)
{
  std::ostringstream s;
  s.imbue(std::locale::classic());
  s << std::setprecision(digits) << value;
  return s.str();
}

std::string Mm(double value)
{
  std::ostringstream s;
  s.imbue(std::locale::classic());
  s << std::fixed << std::setprecision(1) << value << " mm";
  return s.str();
}

bool ParseNumber(const char* text, double& value)
{
  if (!text)
  {
    return false;
  }
  std::istringstream s(text);
  s.imbue(std::locale::classic());
  s >> value;
  return !s.fail();
}

const char* IcpMethodName(reg::IcpMethod method)
{
  switch (method)
  {
    case reg::IcpMethod::PointToPoint:
      return "pointToPoint";
    case reg::IcpMethod::PointToPlane:
      return "pointToPlane";
    default:
      return "pointToSurface";
  }
}

Eigen::Matrix4d MatrixOf(vtkMRMLLinearTransformNode* node)
{
  vtkNew<vtkMatrix4x4> m;
  if (node)
  {
    node->GetMatrixTransformToParent(m);
  }
  return reg::FromVtkMatrix(m);
}

void SetMatrix(vtkMRMLLinearTransformNode* node, const Eigen::Matrix4d& matrix)
{
  vtkNew<vtkMatrix4x4> m;
  reg::ToVtkMatrix(matrix, m);
  node->SetMatrixTransformToParent(m);
}

Eigen::Vector3d Position(vtkMRMLMarkupsFiducialNode* list, int n)
{
  double p[3];
  list->GetNthControlPointPosition(n, p);
  return Eigen::Vector3d(p[0], p[1], p[2]);
}

reg::Points DefinedPositions(vtkMRMLMarkupsFiducialNode* list, std::vector<std::string>* labels = nullptr)
{
  reg::Points points;
  for (int i = 0; i < list->GetNumberOfControlPoints(); ++i)
  {
    if (list->GetNthControlPointPositionStatus(i) == vtkMRMLMarkupsNode::PositionDefined)
    {
      points.push_back(Position(list, i));
      if (labels)
      {
        labels->push_back(list->GetNthControlPointLabel(i));
      }
    }
  }
  return points;
}

int AddPoint(vtkMRMLMarkupsFiducialNode* list, const Eigen::Vector3d& p, const std::string& label, int status,
  double timestamp)
{
  vtkMRMLMarkupsNode::ControlPoint point;
  point.Label = label;
  std::copy(p.data(), p.data() + 3, point.Position);
  point.PositionStatus = status;
  point.Selected = false;
  // The acquisition time goes with the point (the TCT's raw data).
  point.Description = "t=" + Number(timestamp, 12);
  return list->AddControlPoint(point, false);
}

bool Finite(const Eigen::Vector3d& p)
{
  return p.allFinite();
}
} // namespace

vtkSlicerRegistrationWorkflowLogic::vtkSlicerRegistrationWorkflowLogic()
  : RegistrationLogic(vtkSmartPointer<vtkSlicerRegistrationLogic>::New())
{
}

vtkSlicerRegistrationWorkflowLogic::~vtkSlicerRegistrationWorkflowLogic() = default;

void vtkSlicerRegistrationWorkflowLogic::PrintSelf(ostream& os, vtkIndent indent)
{
  this->Superclass::PrintSelf(os, indent);
  os << indent << "Scene: " << this->Scene.GetPointer() << "\n";
  os << indent << "ParameterNode: " << (this->ParameterNode ? this->ParameterNode->GetID() : "(none)") << "\n";
  os << indent << "Step: " << GetStepName(this->GetCurrentStep()) << "\n";
  os << indent << "UndoSteps: " << this->UndoStack.size() << "\n";
}

void vtkSlicerRegistrationWorkflowLogic::SetMRMLScene(vtkMRMLScene* scene)
{
  if (this->Scene == scene)
  {
    return;
  }
  this->Scene = scene;
  this->ParameterNode = nullptr;
  this->UndoStack.clear();
  this->RegistrationLogic->SetMRMLScene(scene);
  this->Modified();
}

vtkMRMLScene* vtkSlicerRegistrationWorkflowLogic::GetMRMLScene() const
{
  return this->Scene;
}

const char* vtkSlicerRegistrationWorkflowLogic::GetStepName(Step step)
{
  return step >= Planning && step <= Complete ? StepNames[step] : "";
}

bool vtkSlicerRegistrationWorkflowLogic::GetStepFromName(const std::string& name, Step& step)
{
  for (int i = Planning; i <= Complete; ++i)
  {
    if (name == StepNames[i])
    {
      step = static_cast<Step>(i);
      return true;
    }
  }
  return false;
}

// --- parameter node ---

vtkMRMLScriptedModuleNode* vtkSlicerRegistrationWorkflowLogic::StartWorkflow(
  vtkMRMLModelNode* model, const std::string& name)
{
  this->LastError.clear();
  if (!this->Scene)
  {
    this->LastError = "no scene: call SetMRMLScene first";
    return nullptr;
  }
  if (!model || model->GetScene() != this->Scene.GetPointer())
  {
    this->LastError = "the workflow needs a model node in the logic's scene";
    return nullptr;
  }
  if (!model->GetPolyData() || model->GetNumberOfPoints() < 4 || model->GetNumberOfCells() == 0)
  {
    this->LastError = std::string("the model '") + (model->GetName() ? model->GetName() : "") +
      "' needs a triangulated surface (it has " + std::to_string(model->GetNumberOfPoints()) + " points)";
    return nullptr;
  }
  try
  {
    if (reg::SurfaceFromPolyData(model->GetPolyData()).triangles.empty())
    {
      this->LastError = "the model has no triangles: the workflow registers to a surface";
      return nullptr;
    }
  }
  catch (const std::exception& e)
  {
    this->LastError = e.what();
    return nullptr;
  }
  if (model->GetParentTransformNode())
  {
    this->LastError = "the model is under a transform: start the workflow with the model at the top of the "
                      "hierarchy (harden its transform), in model coordinates";
    return nullptr;
  }

  auto* node =
    vtkMRMLScriptedModuleNode::SafeDownCast(this->Scene->AddNewNodeByClass("vtkMRMLScriptedModuleNode", name));
  node->SetModuleName(GetModuleName());
  node->SetNodeReferenceID(ModelRole(), model->GetID());
  const std::map<std::string, std::string> names = { { "plannedLandmarks", "PlannedLandmarks" },
    { "acquiredLandmarks", "AcquiredLandmarks" }, { "surfacePoints", "SurfacePoints" },
    { "initialAlignment", "InitialAlignment" }, { "primaryRegistration", "PrimaryRegistration" },
    { "acquiredFiducials", "AcquiredFiducials" }, { "storedFiducials", "StoredFiducials" },
    { "reacquiredFiducials", "ReacquiredFiducials" }, { "secondaryRegistration", "SecondaryRegistration" } };
  for (const RoleClass& kept : KeptNodes)
  {
    vtkMRMLNode* created = this->Scene->AddNewNodeByClass(kept.ClassName, names.at(kept.Role));
    node->SetNodeReferenceID(kept.Role, created->GetID());
    if (auto* displayable = vtkMRMLDisplayableNode::SafeDownCast(created))
    {
      displayable->CreateDefaultDisplayNodes();
    }
  }
  auto* ia = vtkMRMLLinearTransformNode::SafeDownCast(node->GetNodeReference(InitialAlignmentRole()));
  auto* secondary = vtkMRMLLinearTransformNode::SafeDownCast(node->GetNodeReference(SecondaryRegistrationRole()));
  // Model-space lists ride on the registration that places them.
  vtkMRMLTransformableNode::SafeDownCast(node->GetNodeReference(PlannedLandmarksRole()))
    ->SetAndObserveTransformNodeID(ia->GetID());
  vtkMRMLTransformableNode::SafeDownCast(node->GetNodeReference(StoredFiducialsRole()))
    ->SetAndObserveTransformNodeID(secondary->GetID());
  model->SetAndObserveTransformNodeID(ia->GetID());

  this->ParameterNode = node;
  this->UndoStack.clear();
  node->SetParameter("step", StepNames[Planning]);
  node->SetParameter("stepStart", "nan");
  this->SetSettings(Settings());
  this->UndoStack.clear();
  this->Modified();
  return node;
}

vtkMRMLScriptedModuleNode* vtkSlicerRegistrationWorkflowLogic::FindParameterNode(vtkMRMLScene* scene)
{
  if (!scene)
  {
    return nullptr;
  }
  for (vtkMRMLNode* n : scene->GetNodesByClass("vtkMRMLScriptedModuleNode"))
  {
    auto* p = vtkMRMLScriptedModuleNode::SafeDownCast(n);
    if (p && p->GetModuleName() && std::string(p->GetModuleName()) == GetModuleName())
    {
      return p;
    }
  }
  return nullptr;
}

bool vtkSlicerRegistrationWorkflowLogic::SetParameterNode(vtkMRMLScriptedModuleNode* node)
{
  this->LastError.clear();
  if (!node || node->GetScene() != this->Scene.GetPointer())
  {
    this->LastError = "the parameter node is not in the logic's scene";
    return false;
  }
  if (!node->GetModuleName() || std::string(node->GetModuleName()) != GetModuleName())
  {
    this->LastError = std::string("node '") + node->GetID() + "' is not a " + GetModuleName() + " parameter node";
    return false;
  }
  Step step;
  const char* stepName = node->GetParameter("step");
  if (!stepName || !GetStepFromName(stepName, step))
  {
    this->LastError = std::string("the parameter node has no valid 'step' (") + (stepName ? stepName : "none") + ")";
    return false;
  }
  if (!vtkMRMLModelNode::SafeDownCast(node->GetNodeReference(ModelRole())))
  {
    this->LastError = "the parameter node references no model (role 'model')";
    return false;
  }
  for (const RoleClass& kept : KeptNodes)
  {
    vtkMRMLNode* n = node->GetNodeReference(kept.Role);
    if (!n || !n->IsA(kept.ClassName))
    {
      this->LastError = std::string("the parameter node's '") + kept.Role + "' reference is missing or not a " +
        kept.ClassName;
      return false;
    }
  }
  this->ParameterNode = node;
  this->UndoStack.clear();
  this->Modified();
  return true;
}

vtkMRMLScriptedModuleNode* vtkSlicerRegistrationWorkflowLogic::GetParameterNode() const
{
  return this->ParameterNode;
}

vtkSlicerRegistrationWorkflowLogic::Step vtkSlicerRegistrationWorkflowLogic::GetCurrentStep() const
{
  Step step = Planning;
  if (this->ParameterNode)
  {
    const char* name = this->ParameterNode->GetParameter("step");
    if (name)
    {
      GetStepFromName(name, step);
    }
  }
  return step;
}

vtkMRMLNode* vtkSlicerRegistrationWorkflowLogic::GetNode(const char* role) const
{
  return this->ParameterNode ? this->ParameterNode->GetNodeReference(role) : nullptr;
}

vtkMRMLModelNode* vtkSlicerRegistrationWorkflowLogic::GetModelNode() const
{
  return vtkMRMLModelNode::SafeDownCast(this->GetNode(ModelRole()));
}

vtkMRMLMarkupsFiducialNode* vtkSlicerRegistrationWorkflowLogic::GetMarkups(const char* role) const
{
  return vtkMRMLMarkupsFiducialNode::SafeDownCast(this->GetNode(role));
}

vtkMRMLLinearTransformNode* vtkSlicerRegistrationWorkflowLogic::GetTransform(const char* role) const
{
  return vtkMRMLLinearTransformNode::SafeDownCast(this->GetNode(role));
}

vtkMRMLPointCloudNode* vtkSlicerRegistrationWorkflowLogic::GetSurfacePoints() const
{
  return vtkMRMLPointCloudNode::SafeDownCast(this->GetNode(SurfacePointsRole()));
}

void vtkSlicerRegistrationWorkflowLogic::SetNumber(const std::string& name, double value)
{
  this->ParameterNode->SetParameter(name, Number(value));
}

double vtkSlicerRegistrationWorkflowLogic::GetNumber(const std::string& name, double fallback) const
{
  double value = fallback;
  if (this->ParameterNode && ParseNumber(this->ParameterNode->GetParameter(name), value))
  {
    return value;
  }
  return fallback;
}

double vtkSlicerRegistrationWorkflowLogic::GetResult(const std::string& name) const
{
  return this->GetNumber(name, std::numeric_limits<double>::quiet_NaN());
}

vtkSlicerRegistrationWorkflowLogic::Settings vtkSlicerRegistrationWorkflowLogic::GetSettings() const
{
  Settings s;
  s.MinimumLandmarks = static_cast<int>(this->GetNumber("minimumLandmarks", s.MinimumLandmarks));
  s.MinimumSurfacePoints = static_cast<int>(this->GetNumber("minimumSurfacePoints", s.MinimumSurfacePoints));
  s.SurfacePointSpacing = this->GetNumber("surfacePointSpacing", s.SurfacePointSpacing);
  s.FiducialCount = static_cast<int>(this->GetNumber("fiducialCount", s.FiducialCount));
  s.MaximumDistanceFromSurface = this->GetNumber("maximumDistanceFromSurface", s.MaximumDistanceFromSurface);
  s.MaximumLandmarkResidual = this->GetNumber("maximumLandmarkResidual", s.MaximumLandmarkResidual);
  s.DuplicateTolerance = this->GetNumber("duplicateTolerance", s.DuplicateTolerance);
  s.CollinearityTolerance = this->GetNumber("collinearityTolerance", s.CollinearityTolerance);
  s.HiddenSurfaceRemoval = this->GetNumber("hiddenSurfaceRemoval", 0.0) != 0.0;
  s.MaximumIcpIterations = static_cast<int>(this->GetNumber("maximumIcpIterations", s.MaximumIcpIterations));
  for (int k = 0; k < 3; ++k)
  {
    s.Viewpoint[k] = this->GetNumber(std::string("viewpoint") + "XYZ"[k], s.Viewpoint[k]);
  }
  const char* method = this->ParameterNode ? this->ParameterNode->GetParameter("icpMethod") : nullptr;
  for (reg::IcpMethod m : { reg::IcpMethod::PointToPoint, reg::IcpMethod::PointToPlane, reg::IcpMethod::PointToSurface })
  {
    if (method && std::string(method) == IcpMethodName(m))
    {
      s.IcpMethod = m;
    }
  }
  return s;
}

vtkSlicerRegistrationWorkflowLogic::Result vtkSlicerRegistrationWorkflowLogic::SetSettings(const Settings& s)
{
  if (!this->ParameterNode)
  {
    return this->Refuse("no workflow: start one or set its parameter node");
  }
  auto positive = [](double v) { return std::isfinite(v) && v > 0.0; };
  if (s.MinimumLandmarks < 3 || s.MinimumLandmarks > 100)
  {
    return this->Refuse("MinimumLandmarks must be in [3, 100], got " + std::to_string(s.MinimumLandmarks));
  }
  if (s.MinimumSurfacePoints < 3 || s.MinimumSurfacePoints > 1000000)
  {
    return this->Refuse("MinimumSurfacePoints must be in [3, 1000000], got " + std::to_string(s.MinimumSurfacePoints));
  }
  if (s.FiducialCount < 3 || s.FiducialCount > 100)
  {
    return this->Refuse("FiducialCount must be in [3, 100], got " + std::to_string(s.FiducialCount));
  }
  if (!positive(s.SurfacePointSpacing) || !positive(s.MaximumDistanceFromSurface) ||
    !positive(s.MaximumLandmarkResidual) || !positive(s.DuplicateTolerance) || !positive(s.CollinearityTolerance) ||
    s.CollinearityTolerance >= 1.0 || !s.Viewpoint.allFinite() || s.MaximumIcpIterations < 1 ||
    s.MaximumIcpIterations > 10000)
  {
    return this->Refuse("settings: spacing, distances and tolerances must be finite and > 0 (collinearity < 1), "
                        "the viewpoint finite, the ICP iterations in [1, 10000]");
  }
  this->PushUndo(this->TakeSnapshot("change the settings"));
  vtkMRMLScriptedModuleNode* p = this->ParameterNode;
  int wasModifying = p->StartModify();
  this->SetNumber("minimumLandmarks", s.MinimumLandmarks);
  this->SetNumber("minimumSurfacePoints", s.MinimumSurfacePoints);
  this->SetNumber("surfacePointSpacing", s.SurfacePointSpacing);
  this->SetNumber("fiducialCount", s.FiducialCount);
  this->SetNumber("maximumDistanceFromSurface", s.MaximumDistanceFromSurface);
  this->SetNumber("maximumLandmarkResidual", s.MaximumLandmarkResidual);
  this->SetNumber("duplicateTolerance", s.DuplicateTolerance);
  this->SetNumber("collinearityTolerance", s.CollinearityTolerance);
  this->SetNumber("hiddenSurfaceRemoval", s.HiddenSurfaceRemoval ? 1 : 0);
  this->SetNumber("maximumIcpIterations", s.MaximumIcpIterations);
  for (int k = 0; k < 3; ++k)
  {
    this->SetNumber(std::string("viewpoint") + "XYZ"[k], s.Viewpoint[k]);
  }
  p->SetParameter("icpMethod", IcpMethodName(s.IcpMethod));
  p->EndModify(wasModifying);
  return this->Accept("settings changed");
}

// --- undo ---

vtkSlicerRegistrationWorkflowLogic::Snapshot vtkSlicerRegistrationWorkflowLogic::TakeSnapshot(
  const std::string& description) const
{
  Snapshot snapshot;
  snapshot.Description = description;
  std::vector<vtkMRMLNode*> nodes = { this->ParameterNode.GetPointer() };
  for (const RoleClass& kept : KeptNodes)
  {
    nodes.push_back(this->GetNode(kept.Role));
  }
  for (vtkMRMLNode* n : nodes)
  {
    if (n)
    {
      vtkSmartPointer<vtkMRMLNode> copy;
      copy.TakeReference(n->CreateNodeInstance());
      copy->Copy(n);
      snapshot.Nodes[n->GetID()] = copy;
    }
  }
  vtkMRMLModelNode* model = this->GetModelNode();
  vtkMRMLTransformNode* parent = model ? model->GetParentTransformNode() : nullptr;
  snapshot.ModelParentID = parent ? parent->GetID() : "";
  return snapshot;
}

void vtkSlicerRegistrationWorkflowLogic::RestoreSnapshot(const Snapshot& snapshot)
{
  for (const auto& entry : snapshot.Nodes)
  {
    if (vtkMRMLNode* n = this->Scene->GetNodeByID(entry.first))
    {
      n->Copy(entry.second);
    }
  }
  if (vtkMRMLModelNode* model = this->GetModelNode())
  {
    model->SetAndObserveTransformNodeID(snapshot.ModelParentID);
  }
}

void vtkSlicerRegistrationWorkflowLogic::PushUndo(Snapshot snapshot)
{
  this->UndoStack.push_back(std::move(snapshot));
  if (this->UndoStack.size() > MaximumUndoSteps)
  {
    this->UndoStack.erase(this->UndoStack.begin());
  }
}

bool vtkSlicerRegistrationWorkflowLogic::Undo()
{
  if (this->UndoStack.empty() || !this->ParameterNode)
  {
    return false;
  }
  Snapshot snapshot = std::move(this->UndoStack.back());
  this->UndoStack.pop_back();
  this->RestoreSnapshot(snapshot);
  this->Modified();
  return true;
}

std::string vtkSlicerRegistrationWorkflowLogic::GetUndoDescription() const
{
  return this->UndoStack.empty() ? std::string() : this->UndoStack.back().Description;
}

// --- helpers ---

vtkSlicerRegistrationWorkflowLogic::Result vtkSlicerRegistrationWorkflowLogic::Refuse(const std::string& message)
{
  this->LastError = message;
  return Result{ false, message };
}

vtkSlicerRegistrationWorkflowLogic::Result vtkSlicerRegistrationWorkflowLogic::Accept(const std::string& message)
{
  this->LastError.clear();
  this->Modified();
  return Result{ true, message };
}

std::string vtkSlicerRegistrationWorkflowLogic::CheckStep(Step step, const char* action) const
{
  if (!this->ParameterNode)
  {
    return std::string(action) + ": no workflow (start one or set its parameter node)";
  }
  if (!this->GetModelNode())
  {
    return std::string(action) + ": the workflow's model node is gone";
  }
  Step current = this->GetCurrentStep();
  if (current != step)
  {
    return std::string(action) + " belongs to the step '" + StepNames[step] + "' but the workflow is at '" +
      StepNames[current] + "'";
  }
  return "";
}

void vtkSlicerRegistrationWorkflowLogic::SetStep(Step step, double timestamp)
{
  this->ParameterNode->SetParameter("step", StepNames[step]);
  this->SetNumber("stepStart", timestamp);
}

void vtkSlicerRegistrationWorkflowLogic::CompleteStep(Step step, double timestamp)
{
  double start = this->GetNumber("stepStart", std::numeric_limits<double>::quiet_NaN());
  this->SetNumber(std::string("tct.") + StepNames[step], std::isfinite(start) ? timestamp - start : 0.0);
  this->SetStep(static_cast<Step>(step + 1), timestamp);
}

vtkSlicerRegistrationWorkflowLogic::Result vtkSlicerRegistrationWorkflowLogic::StartStep(double timestamp)
{
  if (!this->ParameterNode)
  {
    return this->Refuse("start step: no workflow");
  }
  if (!std::isfinite(timestamp))
  {
    return this->Refuse("start step: the timestamp must be finite");
  }
  this->PushUndo(this->TakeSnapshot(std::string("start ") + StepNames[this->GetCurrentStep()]));
  this->SetNumber("stepStart", timestamp);
  return this->Accept(std::string(StepNames[this->GetCurrentStep()]) + " started at " + Number(timestamp, 6) + " s");
}

double vtkSlicerRegistrationWorkflowLogic::GetTaskCompletionTime(Step step) const
{
  if (step < Planning || step >= Complete)
  {
    return -1.0;
  }
  return this->GetNumber(std::string("tct.") + StepNames[step], -1.0);
}

const vtkSlicerRegistrationWorkflowLogic::ModelCache& vtkSlicerRegistrationWorkflowLogic::GetModelCache() const
{
  vtkPolyData* poly = this->GetModelNode()->GetPolyData();
  if (this->Cache.PolyData != poly || this->Cache.MTime != poly->GetMTime() || !this->Cache.Locator)
  {
    auto surface = std::make_shared<reg::Surface>(reg::SurfaceFromPolyData(poly));
    this->Cache.Locator = std::make_shared<reg::TriangleLocator>(surface->points, surface->triangles);
    this->Cache.Surface = surface;
    this->Cache.PolyData = poly;
    this->Cache.MTime = poly->GetMTime();
  }
  return this->Cache;
}

std::vector<double> vtkSlicerRegistrationWorkflowLogic::DistancesFromModel(const reg::Points& modelPoints) const
{
  const ModelCache& cache = this->GetModelCache();
  std::vector<double> distances;
  for (const Eigen::Vector3d& p : modelPoints)
  {
    distances.push_back(std::sqrt(cache.Locator->Closest(p).squaredDistance));
  }
  return distances;
}

std::string vtkSlicerRegistrationWorkflowLogic::CheckConfiguration(
  const reg::Points& points, const std::vector<std::string>& labels, const std::string& what) const
{
  const Settings s = this->GetSettings();
  for (size_t i = 0; i < points.size(); ++i)
  {
    for (size_t j = 0; j < i; ++j)
    {
      double d = (points[i] - points[j]).norm();
      if (d < s.DuplicateTolerance)
      {
        return what + " '" + labels[i] + "' and '" + labels[j] + "' are " + Mm(d) +
          " apart: the same point twice (duplicate)";
      }
    }
  }
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  for (const Eigen::Vector3d& p : points)
  {
    centroid += p;
  }
  centroid /= static_cast<double>(points.size());
  Eigen::MatrixXd centred(points.size(), 3);
  for (size_t i = 0; i < points.size(); ++i)
  {
    centred.row(i) = (points[i] - centroid).transpose();
  }
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(centred);
  const Eigen::VectorXd sv = svd.singularValues();
  if (sv.size() < 2 || sv[1] < s.CollinearityTolerance * sv[0])
  {
    return "the " + what + "s are collinear (they leave their common line by " +
      Mm(sv.size() < 2 ? 0.0 : sv[1] / std::sqrt(static_cast<double>(points.size()))) +
      " RMS): the rotation about that line is undetermined; place them around the region instead";
  }
  return "";
}

std::string vtkSlicerRegistrationWorkflowLogic::CheckNotDuplicate(
  vtkMRMLMarkupsFiducialNode* list, const Eigen::Vector3d& point, const std::string& label) const
{
  const double tolerance = this->GetSettings().DuplicateTolerance;
  for (int i = 0; i < list->GetNumberOfControlPoints(); ++i)
  {
    if (list->GetNthControlPointPositionStatus(i) != vtkMRMLMarkupsNode::PositionDefined)
    {
      continue;
    }
    double d = (Position(list, i) - point).norm();
    if (d < tolerance)
    {
      return "'" + label + "' was recorded " + Mm(d) + " from '" + list->GetNthControlPointLabel(i) +
        "': the same point twice (duplicate); touch '" + label + "'";
    }
  }
  return "";
}

void vtkSlicerRegistrationWorkflowLogic::Highlight(vtkMRMLMarkupsFiducialNode* list, int index)
{
  for (int i = 0; i < list->GetNumberOfControlPoints(); ++i)
  {
    list->SetNthControlPointSelected(i, i == index);
  }
}

// --- 1. planning ---

vtkSlicerRegistrationWorkflowLogic::Result vtkSlicerRegistrationWorkflowLogic::PlanLandmarks(
  const reg::Points& modelPoints, const std::vector<std::string>& labels, double timestamp)
{
  std::string problem = this->CheckStep(Planning, "landmark planning");
  if (!problem.empty())
  {
    return this->Refuse(problem);
  }
  const Settings s = this->GetSettings();
  if (static_cast<int>(modelPoints.size()) < s.MinimumLandmarks)
  {
    return this->Refuse("landmark planning needs at least " + std::to_string(s.MinimumLandmarks) +
      " landmarks, got " + std::to_string(modelPoints.size()));
  }
  if (!labels.empty() && labels.size() != modelPoints.size())
  {
    return this->Refuse("landmark planning: " + std::to_string(labels.size()) + " labels for " +
      std::to_string(modelPoints.size()) + " landmarks");
  }
  std::vector<std::string> names = labels;
  for (size_t i = names.size(); i < modelPoints.size(); ++i)
  {
    names.push_back("L" + std::to_string(i + 1));
  }
  for (size_t i = 0; i < names.size(); ++i)
  {
    if (names[i].empty() || std::count(names.begin(), names.end(), names[i]) > 1)
    {
      return this->Refuse("landmark planning: every landmark needs its own non-empty label ('" + names[i] + "')");
    }
    if (!Finite(modelPoints[i]))
    {
      return this->Refuse("landmark planning: landmark '" + names[i] + "' has a NaN or infinite coordinate");
    }
  }
  if (!std::isfinite(timestamp))
  {
    return this->Refuse("landmark planning: the timestamp must be finite");
  }
  problem = this->CheckConfiguration(modelPoints, names, "planned landmark");
  if (!problem.empty())
  {
    return this->Refuse("landmark planning: " + problem);
  }
  std::vector<double> distances = this->DistancesFromModel(modelPoints);
  for (size_t i = 0; i < distances.size(); ++i)
  {
    if (distances[i] > s.MaximumDistanceFromSurface)
    {
      return this->Refuse("landmark planning: landmark '" + names[i] + "' is " + Mm(distances[i]) +
        " from the model surface (limit " + Mm(s.MaximumDistanceFromSurface) + "): pick it on the model");
    }
  }

  this->PushUndo(this->TakeSnapshot("plan landmarks"));
  vtkMRMLMarkupsFiducialNode* plan = this->GetMarkups(PlannedLandmarksRole());
  std::vector<vtkMRMLMarkupsNode::ControlPoint> points;
  for (size_t i = 0; i < modelPoints.size(); ++i)
  {
    vtkMRMLMarkupsNode::ControlPoint p;
    p.Label = names[i];
    std::copy(modelPoints[i].data(), modelPoints[i].data() + 3, p.Position);
    p.AssociatedNodeID = this->GetModelNode()->GetID();
    points.push_back(p);
  }
  plan->SetControlPoints(points);
  this->Highlight(plan, 0);
  double start = this->GetNumber("stepStart", std::numeric_limits<double>::quiet_NaN());
  if (!std::isfinite(start))
  {
    this->SetNumber("stepStart", timestamp);
  }
  this->CompleteStep(Planning, timestamp);
  return this->Accept(std::to_string(points.size()) + " landmarks planned; touch '" + names[0] + "' first");
}

// --- 2. landmark acquisition ---

const vtkSlicerRegistrationWorkflowLogic::OrderedAcquisition&
vtkSlicerRegistrationWorkflowLogic::LandmarkAcquisitionOrder()
{
  static const OrderedAcquisition order{ LandmarkAcquisition, PlannedLandmarksRole(), AcquiredLandmarksRole(),
    "landmark acquisition",
    "every planned landmark has been acquired; register the initial alignment (or undo the last landmark)",
    " (tool not seen?)", "acquire landmark", "acquired", "all landmarks acquired" };
  return order;
}

const vtkSlicerRegistrationWorkflowLogic::OrderedAcquisition&
vtkSlicerRegistrationWorkflowLogic::FiducialReacquisitionOrder()
{
  static const OrderedAcquisition order{ SecondaryRegistration, StoredFiducialsRole(), ReacquiredFiducialsRole(),
    "fiducial re-acquisition", "every stored fiducial has been handled; register (or undo)", "",
    "re-acquire fiducial", "re-acquired", "all handled" };
  return order;
}

int vtkSlicerRegistrationWorkflowLogic::GetNextIndex(const OrderedAcquisition& order) const
{
  vtkMRMLMarkupsFiducialNode* ordered = this->GetMarkups(order.OrderRole);
  vtkMRMLMarkupsFiducialNode* recorded = this->GetMarkups(order.RecordRole);
  if (!ordered || !recorded || this->GetCurrentStep() != order.AcquisitionStep)
  {
    return -1;
  }
  int n = recorded->GetNumberOfControlPoints();
  return n < ordered->GetNumberOfControlPoints() ? n : -1;
}

std::string vtkSlicerRegistrationWorkflowLogic::GetNextLabel(const OrderedAcquisition& order) const
{
  int i = this->GetNextIndex(order);
  return i < 0 ? std::string() : this->GetMarkups(order.OrderRole)->GetNthControlPointLabel(i);
}

vtkSlicerRegistrationWorkflowLogic::Result vtkSlicerRegistrationWorkflowLogic::RecordNextPoint(
  const OrderedAcquisition& order, const Eigen::Vector3d& trackerPoint, double timestamp)
{
  const std::string task = order.Task;
  std::string problem = this->CheckStep(order.AcquisitionStep, order.Task);
  if (!problem.empty())
  {
    return this->Refuse(problem);
  }
  if (this->GetNextIndex(order) < 0)
  {
    return this->Refuse(task + ": " + order.Exhausted);
  }
  const std::string label = this->GetNextLabel(order);
  if (!Finite(trackerPoint) || !std::isfinite(timestamp))
  {
    return this->Refuse(
      task + ": the pointer position for '" + label + "' is NaN or infinite" + order.NotSeen);
  }
  vtkMRMLMarkupsFiducialNode* recorded = this->GetMarkups(order.RecordRole);
  problem = this->CheckNotDuplicate(recorded, trackerPoint, label);
  if (!problem.empty())
  {
    return this->Refuse(task + ": " + problem);
  }
  this->PushUndo(this->TakeSnapshot(std::string(order.UndoVerb) + " '" + label + "'"));
  AddPoint(recorded, trackerPoint, label, vtkMRMLMarkupsNode::PositionDefined, timestamp);
  this->Highlight(this->GetMarkups(order.OrderRole), this->GetNextIndex(order));
  std::string next = this->GetNextLabel(order);
  return this->Accept(std::string(order.Done) + " '" + label + "'" +
    (next.empty() ? std::string("; ") + order.AllDone : "; next '" + next + "'"));
}

int vtkSlicerRegistrationWorkflowLogic::GetNextLandmarkIndex() const
{
  return this->GetNextIndex(LandmarkAcquisitionOrder());
}

std::string vtkSlicerRegistrationWorkflowLogic::GetNextLandmarkLabel() const
{
  return this->GetNextLabel(LandmarkAcquisitionOrder());
}

vtkSlicerRegistrationWorkflowLogic::Result vtkSlicerRegistrationWorkflowLogic::AcquireLandmark(
  const Eigen::Vector3d& trackerPoint, double timestamp)
{
  return this->RecordNextPoint(LandmarkAcquisitionOrder(), trackerPoint, timestamp);
}

std::string vtkSlicerRegistrationWorkflowLogic::ComputeInitialAlignment()
{
  vtkMRMLMarkupsFiducialNode* plan = this->GetMarkups(PlannedLandmarksRole());
  vtkMRMLMarkupsFiducialNode* acquired = this->GetMarkups(AcquiredLandmarksRole());
  vtkMRMLLinearTransformNode* ia = this->GetTransform(InitialAlignmentRole());
  const Settings s = this->GetSettings();
  if (acquired->GetNumberOfControlPoints() < plan->GetNumberOfControlPoints())
  {
    return "landmark '" + plan->GetNthControlPointLabel(acquired->GetNumberOfControlPoints()) +
      "' has not been acquired (" + std::to_string(acquired->GetNumberOfControlPoints()) + " of " +
      std::to_string(plan->GetNumberOfControlPoints()) + ")";
  }
  std::vector<std::string> labels;
  reg::Points points = DefinedPositions(acquired, &labels);
  std::string problem = this->CheckConfiguration(points, labels, "acquired landmark");
  if (!problem.empty())
  {
    return problem;
  }
  vtkSlicerRegistrationLogic::PairedPointOptions options;
  options.Algorithm.collinearityTolerance = s.CollinearityTolerance;
  vtkSlicerRegistrationLogic::PairedPointResult fit =
    this->RegistrationLogic->RegisterPairedPoints(plan, acquired, ia, options);
  if (!fit.Success)
  {
    return fit.ErrorMessage;
  }
  for (size_t i = 0; i < fit.Residuals.size(); ++i)
  {
    if (fit.Residuals[i] > s.MaximumLandmarkResidual)
    {
      return "landmark '" + fit.Labels[i] + "' misses its planned position by " + Mm(fit.Residuals[i]) +
        " after the alignment (limit " + Mm(s.MaximumLandmarkResidual) + "): undo it and touch it again";
    }
  }
  this->SetNumber("initialAlignmentFre", fit.Fre);
  this->GetModelNode()->SetAndObserveTransformNodeID(ia->GetID());
  return "";
}

vtkSlicerRegistrationWorkflowLogic::Result vtkSlicerRegistrationWorkflowLogic::RegisterInitialAlignment(double timestamp)
{
  std::string problem = this->CheckStep(LandmarkAcquisition, "initial alignment");
  if (!problem.empty())
  {
    return this->Refuse(problem);
  }
  if (!std::isfinite(timestamp))
  {
    return this->Refuse("initial alignment: the timestamp must be finite");
  }
  Snapshot before = this->TakeSnapshot("register the initial alignment");
  problem = this->ComputeInitialAlignment();
  if (!problem.empty())
  {
    this->RestoreSnapshot(before);
    return this->Refuse("initial alignment: " + problem);
  }
  this->PushUndo(std::move(before));
  this->Highlight(this->GetMarkups(PlannedLandmarksRole()), -1);
  this->CompleteStep(LandmarkAcquisition, timestamp);
  return this->Accept("initial alignment: FRE " + Mm(this->GetResult("initialAlignmentFre")));
}

// --- 3. surface acquisition ---

int vtkSlicerRegistrationWorkflowLogic::GetNumberOfSurfacePoints() const
{
  vtkMRMLPointCloudNode* cloud = this->GetSurfacePoints();
  return cloud ? static_cast<int>(cloud->GetNumberOfPoints()) : 0;
}

vtkSlicerRegistrationWorkflowLogic::Result vtkSlicerRegistrationWorkflowLogic::AddSurfaceStroke(
  const reg::Points& tips, const std::vector<double>& timestamps)
{
  std::string problem = this->CheckStep(SurfaceAcquisition, "surface acquisition");
  if (!problem.empty())
  {
    return this->Refuse(problem);
  }
  if (tips.empty())
  {
    return this->Refuse("surface acquisition: the stroke has no pointer positions");
  }
  if (timestamps.size() != tips.size())
  {
    return this->Refuse("surface acquisition: " + std::to_string(timestamps.size()) + " timestamps for " +
      std::to_string(tips.size()) + " pointer positions");
  }
  for (size_t i = 0; i < tips.size(); ++i)
  {
    if (!Finite(tips[i]) || !std::isfinite(timestamps[i]))
    {
      return this->Refuse("surface acquisition: pointer position " + std::to_string(i) + " of the stroke is NaN or "
        "infinite (tool not seen?); nothing was recorded");
    }
  }
  const Settings s = this->GetSettings();
  // One point per SurfacePointSpacing of travel (the first of each stroke always).
  std::vector<size_t> kept;
  for (size_t i = 0; i < tips.size(); ++i)
  {
    if (kept.empty() || (tips[i] - tips[kept.back()]).norm() >= s.SurfacePointSpacing)
    {
      kept.push_back(i);
    }
  }
  const Eigen::Matrix4d trackerToModel = this->GetInitialAlignment().inverse();
  reg::Points inModel;
  for (size_t i : kept)
  {
    inModel.push_back(reg::TransformPoint(trackerToModel, tips[i]));
  }
  std::vector<double> distances = this->DistancesFromModel(inModel);
  int far = 0;
  double farthest = 0.0;
  for (double d : distances)
  {
    far += d > s.MaximumDistanceFromSurface ? 1 : 0;
    farthest = std::max(farthest, d);
  }
  if (far > 0)
  {
    return this->Refuse("surface acquisition: " + std::to_string(far) + " of the stroke's " +
      std::to_string(kept.size()) + " points are more than " + Mm(s.MaximumDistanceFromSurface) +
      " from the model under the initial alignment (farthest " + Mm(farthest) +
      "): the tip left the surface or the alignment is wrong; nothing was recorded, trace again");
  }

  this->PushUndo(this->TakeSnapshot("surface stroke of " + std::to_string(kept.size()) + " points"));
  vtkMRMLPointCloudNode* cloud = this->GetSurfacePoints();
  int wasModifying = cloud->StartModify();
  for (size_t i : kept)
  {
    cloud->AddPoint(tips[i].x(), tips[i].y(), tips[i].z(), timestamps[i]);
  }
  cloud->EndModify(wasModifying);
  this->SetNumber("surfaceStrokes", this->GetNumber("surfaceStrokes", 0.0) + 1.0);
  int total = this->GetNumberOfSurfacePoints();
  return this->Accept("recorded " + std::to_string(kept.size()) + " surface points (" + std::to_string(total) +
    " in all" + (total >= s.MinimumSurfacePoints ? ": ICP possible)" :
    ", ICP from " + std::to_string(s.MinimumSurfacePoints) + ")"));
}

std::string vtkSlicerRegistrationWorkflowLogic::ComputePrimary()
{
  const Settings s = this->GetSettings();
  vtkMRMLPointCloudNode* cloud = this->GetSurfacePoints();
  int count = this->GetNumberOfSurfacePoints();
  if (count < s.MinimumSurfacePoints)
  {
    return "ICP needs at least " + std::to_string(s.MinimumSurfacePoints) + " surface points, got " +
      std::to_string(count) + ": trace more of the surface";
  }
  reg::Points moving;
  for (vtkIdType i = 0; i < cloud->GetNumberOfPoints(); ++i)
  {
    double p[3];
    cloud->GetPoint(i, p);
    moving.push_back(Eigen::Vector3d(p[0], p[1], p[2]));
  }
  const reg::Surface& surface = *this->GetModelCache().Surface;
  const Eigen::Matrix4d trackerToModel = this->GetInitialAlignment().inverse();
  reg::IcpOptions options;
  options.method = s.IcpMethod;
  options.initialTransform = trackerToModel;
  options.maximumIterations = s.MaximumIcpIterations;
  if (s.HiddenSurfaceRemoval)
  {
    options.visibleFrom = reg::TransformPoint(trackerToModel, s.Viewpoint);
  }
  reg::IcpResult icp;
  try
  {
    icp = reg::RegisterIcp(moving, surface, options);
  }
  catch (const std::exception& e)
  {
    return std::string("ICP refused its input: ") + e.what();
  }
  if (icp.stopReason == reg::IcpStopReason::TooFewInliers || icp.stopReason == reg::IcpStopReason::Degenerate)
  {
    return "ICP failed: " + icp.message;
  }
  SetMatrix(this->GetTransform(PrimaryRegistrationRole()), icp.transform.inverse());
  this->SetNumber("primaryRms", icp.rms);
  this->SetNumber("primaryIterations", icp.iterations);
  this->SetNumber("primaryInlierFraction", icp.inlierFraction);
  this->SetNumber("primarySurfacePoints", count);
  this->ParameterNode->SetParameter("primaryStopReason", reg::ToString(icp.stopReason));
  this->GetModelNode()->SetAndObserveTransformNodeID(this->GetTransform(PrimaryRegistrationRole())->GetID());
  return "";
}

vtkSlicerRegistrationWorkflowLogic::Result vtkSlicerRegistrationWorkflowLogic::RegisterPrimary(double timestamp)
{
  std::string problem = this->CheckStep(SurfaceAcquisition, "primary registration");
  if (!problem.empty())
  {
    return this->Refuse(problem);
  }
  if (!std::isfinite(timestamp))
  {
    return this->Refuse("primary registration: the timestamp must be finite");
  }
  Snapshot before = this->TakeSnapshot("register the primary registration (ICP)");
  problem = this->ComputePrimary();
  if (!problem.empty())
  {
    this->RestoreSnapshot(before);
    return this->Refuse("primary registration: " + problem);
  }
  this->PushUndo(std::move(before));
  this->CompleteStep(SurfaceAcquisition, timestamp);
  return this->Accept("primary registration: ICP RMS " + Mm(this->GetResult("primaryRms")) + " after " +
    Number(this->GetResult("primaryIterations"), 6) + " iterations");
}

// --- 4. fiducial placement and storage ---

vtkSlicerRegistrationWorkflowLogic::Result vtkSlicerRegistrationWorkflowLogic::AcquireFiducial(
  const Eigen::Vector3d& trackerPoint, double timestamp)
{
  std::string problem = this->CheckStep(FiducialStorage, "fiducial acquisition");
  if (!problem.empty())
  {
    return this->Refuse(problem);
  }
  vtkMRMLMarkupsFiducialNode* acquired = this->GetMarkups(AcquiredFiducialsRole());
  const Settings s = this->GetSettings();
  const std::string label = "F" + std::to_string(acquired->GetNumberOfControlPoints() + 1);
  if (acquired->GetNumberOfControlPoints() >= s.FiducialCount)
  {
    return this->Refuse("fiducial acquisition: all " + std::to_string(s.FiducialCount) +
      " fiducials are recorded; store them (or undo the last one)");
  }
  if (!Finite(trackerPoint) || !std::isfinite(timestamp))
  {
    return this->Refuse("fiducial acquisition: the pointer position for '" + label + "' is NaN or infinite");
  }
  problem = this->CheckNotDuplicate(acquired, trackerPoint, label);
  if (!problem.empty())
  {
    return this->Refuse("fiducial acquisition: " + problem);
  }
  const Eigen::Vector3d inModel = reg::TransformPoint(this->GetPrimaryRegistration().inverse(), trackerPoint);
  double distance = this->DistancesFromModel({ inModel })[0];
  if (distance > s.MaximumDistanceFromSurface)
  {
    return this->Refuse("fiducial acquisition: '" + label + "' is " + Mm(distance) +
      " from the model under the primary registration (limit " + Mm(s.MaximumDistanceFromSurface) +
      "): markers are stuck on the organ; touch the marker again");
  }
  this->PushUndo(this->TakeSnapshot("acquire fiducial '" + label + "'"));
  AddPoint(acquired, trackerPoint, label, vtkMRMLMarkupsNode::PositionDefined, timestamp);
  return this->Accept("acquired fiducial '" + label + "' (" + Mm(distance) + " from the model)");
}

std::string vtkSlicerRegistrationWorkflowLogic::ComputeStorage()
{
  vtkMRMLMarkupsFiducialNode* acquired = this->GetMarkups(AcquiredFiducialsRole());
  const Settings s = this->GetSettings();
  std::vector<std::string> labels;
  reg::Points points = DefinedPositions(acquired, &labels);
  if (static_cast<int>(points.size()) != s.FiducialCount)
  {
    return "fiducial storage needs " + std::to_string(s.FiducialCount) + " fiducials, got " +
      std::to_string(points.size());
  }
  std::string problem = this->CheckConfiguration(points, labels, "fiducial");
  if (!problem.empty())
  {
    return problem;
  }
  // Stored exactly as recorded, above or below the surface: the secondary
  // registration re-touches the same marker tops.
  const Eigen::Matrix4d trackerToModel = this->GetPrimaryRegistration().inverse();
  reg::Points stored = reg::TransformPoints(trackerToModel, points);
  std::vector<double> distances = this->DistancesFromModel(stored);
  for (size_t i = 0; i < distances.size(); ++i)
  {
    if (distances[i] > s.MaximumDistanceFromSurface)
    {
      return "fiducial '" + labels[i] + "' is " + Mm(distances[i]) + " from the model (limit " +
        Mm(s.MaximumDistanceFromSurface) + ")";
    }
  }
  vtkMRMLMarkupsFiducialNode* storedList = this->GetMarkups(StoredFiducialsRole());
  std::vector<vtkMRMLMarkupsNode::ControlPoint> controlPoints;
  for (size_t i = 0; i < stored.size(); ++i)
  {
    vtkMRMLMarkupsNode::ControlPoint p;
    p.Label = labels[i];
    std::copy(stored[i].data(), stored[i].data() + 3, p.Position);
    p.AssociatedNodeID = this->GetModelNode()->GetID();
    p.Description = "distance from the model " + Number(distances[i], 6) + " mm";
    controlPoints.push_back(p);
  }
  storedList->SetControlPoints(controlPoints);
  this->SetNumber("storedFiducialMaximumDistance", *std::max_element(distances.begin(), distances.end()));
  return "";
}

vtkSlicerRegistrationWorkflowLogic::Result vtkSlicerRegistrationWorkflowLogic::StoreAcquiredFiducials(double timestamp)
{
  std::string problem = this->CheckStep(FiducialStorage, "fiducial storage");
  if (!problem.empty())
  {
    return this->Refuse(problem);
  }
  if (!std::isfinite(timestamp))
  {
    return this->Refuse("fiducial storage: the timestamp must be finite");
  }
  Snapshot before = this->TakeSnapshot("store the fiducials");
  problem = this->ComputeStorage();
  if (!problem.empty())
  {
    this->RestoreSnapshot(before);
    return this->Refuse("fiducial storage: " + problem);
  }
  this->PushUndo(std::move(before));
  this->Highlight(this->GetMarkups(StoredFiducialsRole()), 0);
  this->CompleteStep(FiducialStorage, timestamp);
  return this->Accept(std::to_string(this->GetMarkups(StoredFiducialsRole())->GetNumberOfControlPoints()) +
    " fiducials stored in model coordinates");
}

// --- 5. secondary registration ---

int vtkSlicerRegistrationWorkflowLogic::GetNextFiducialIndex() const
{
  return this->GetNextIndex(FiducialReacquisitionOrder());
}

std::string vtkSlicerRegistrationWorkflowLogic::GetNextFiducialLabel() const
{
  return this->GetNextLabel(FiducialReacquisitionOrder());
}

vtkSlicerRegistrationWorkflowLogic::Result vtkSlicerRegistrationWorkflowLogic::ReacquireFiducial(
  const Eigen::Vector3d& trackerPoint, double timestamp)
{
  return this->RecordNextPoint(FiducialReacquisitionOrder(), trackerPoint, timestamp);
}

vtkSlicerRegistrationWorkflowLogic::Result vtkSlicerRegistrationWorkflowLogic::SkipFiducial(double timestamp)
{
  std::string problem = this->CheckStep(SecondaryRegistration, "skipping a fiducial");
  if (!problem.empty())
  {
    return this->Refuse(problem);
  }
  int index = this->GetNextFiducialIndex();
  if (index < 0)
  {
    return this->Refuse("skipping a fiducial: every stored fiducial has been handled");
  }
  const std::string label = this->GetNextFiducialLabel();
  this->PushUndo(this->TakeSnapshot("mark fiducial '" + label + "' missing"));
  AddPoint(this->GetMarkups(ReacquiredFiducialsRole()), Eigen::Vector3d::Zero(), label,
    vtkMRMLMarkupsNode::PositionMissing, timestamp);
  this->Highlight(this->GetMarkups(StoredFiducialsRole()), this->GetNextFiducialIndex());
  return this->Accept("fiducial '" + label + "' marked missing");
}

std::string vtkSlicerRegistrationWorkflowLogic::ComputeSecondary()
{
  vtkMRMLMarkupsFiducialNode* stored = this->GetMarkups(StoredFiducialsRole());
  vtkMRMLMarkupsFiducialNode* reacquired = this->GetMarkups(ReacquiredFiducialsRole());
  if (reacquired->GetNumberOfControlPoints() < stored->GetNumberOfControlPoints())
  {
    return "fiducial '" + stored->GetNthControlPointLabel(reacquired->GetNumberOfControlPoints()) +
      "' has neither been re-acquired nor marked missing (" + std::to_string(reacquired->GetNumberOfControlPoints()) +
      " of " + std::to_string(stored->GetNumberOfControlPoints()) + ")";
  }
  std::vector<std::string> labels;
  reg::Points points = DefinedPositions(reacquired, &labels);
  if (points.size() < 3)
  {
    return "a rigid registration needs at least 3 re-acquired fiducials, got " + std::to_string(points.size()) +
      " (the others are missing)";
  }
  std::string problem = this->CheckConfiguration(points, labels, "re-acquired fiducial");
  if (!problem.empty())
  {
    return problem;
  }
  vtkSlicerRegistrationLogic::PairedPointOptions options;
  options.Algorithm.collinearityTolerance = this->GetSettings().CollinearityTolerance;
  vtkSlicerRegistrationLogic::PairedPointResult fit = this->RegistrationLogic->RegisterPairedPoints(
    stored, reacquired, this->GetTransform(SecondaryRegistrationRole()), options);
  if (!fit.Success)
  {
    return fit.ErrorMessage;
  }
  this->SetNumber("secondaryFre", fit.Fre);
  this->SetNumber("secondaryFiducialsUsed", static_cast<double>(fit.Labels.size()));
  this->GetModelNode()->SetAndObserveTransformNodeID(this->GetTransform(SecondaryRegistrationRole())->GetID());
  return "";
}

vtkSlicerRegistrationWorkflowLogic::Result vtkSlicerRegistrationWorkflowLogic::RegisterSecondary(double timestamp)
{
  std::string problem = this->CheckStep(SecondaryRegistration, "secondary registration");
  if (!problem.empty())
  {
    return this->Refuse(problem);
  }
  if (!std::isfinite(timestamp))
  {
    return this->Refuse("secondary registration: the timestamp must be finite");
  }
  Snapshot before = this->TakeSnapshot("register the secondary registration");
  problem = this->ComputeSecondary();
  if (!problem.empty())
  {
    this->RestoreSnapshot(before);
    return this->Refuse("secondary registration: " + problem);
  }
  this->PushUndo(std::move(before));
  this->Highlight(this->GetMarkups(StoredFiducialsRole()), -1);
  this->CompleteStep(SecondaryRegistration, timestamp);
  return this->Accept("secondary registration: FRE " + Mm(this->GetResult("secondaryFre")) + " on " +
    Number(this->GetResult("secondaryFiducialsUsed"), 3) + " fiducials");
}

vtkSlicerRegistrationWorkflowLogic::Result vtkSlicerRegistrationWorkflowLogic::Recompute(Step lastStep)
{
  if (!this->ParameterNode || !this->GetModelNode())
  {
    return this->Refuse("recompute: no workflow");
  }
  if (lastStep < LandmarkAcquisition || lastStep > SecondaryRegistration)
  {
    return this->Refuse(std::string("recompute: nothing is computed in the step '") + GetStepName(lastStep) + "'");
  }
  if (this->GetCurrentStep() <= lastStep)
  {
    return this->Refuse(std::string("recompute: the step '") + GetStepName(lastStep) +
      "' has not been completed (the workflow is at '" + GetStepName(this->GetCurrentStep()) + "')");
  }
  Snapshot before = this->TakeSnapshot(std::string("recompute up to ") + GetStepName(lastStep));
  const std::pair<Step, std::string (Logic::*)()> computations[] = { { LandmarkAcquisition, &Logic::ComputeInitialAlignment },
    { SurfaceAcquisition, &Logic::ComputePrimary }, { FiducialStorage, &Logic::ComputeStorage },
    { SecondaryRegistration, &Logic::ComputeSecondary } };
  for (const auto& c : computations)
  {
    if (c.first > lastStep)
    {
      break;
    }
    std::string problem = (this->*c.second)();
    if (!problem.empty())
    {
      this->RestoreSnapshot(before);
      return this->Refuse(std::string("recompute (") + GetStepName(c.first) + "): " + problem);
    }
  }
  // The model sits under the newest registration of the workflow, not of the rerun.
  Step current = this->GetCurrentStep();
  const char* role = current > SecondaryRegistration ? SecondaryRegistrationRole() :
    current > SurfaceAcquisition                         ? PrimaryRegistrationRole() :
                                                       InitialAlignmentRole();
  this->GetModelNode()->SetAndObserveTransformNodeID(this->GetTransform(role)->GetID());
  this->PushUndo(std::move(before));
  return this->Accept(std::string("recomputed up to ") + GetStepName(lastStep));
}

Eigen::Matrix4d vtkSlicerRegistrationWorkflowLogic::GetInitialAlignment() const
{
  return MatrixOf(this->GetTransform(InitialAlignmentRole()));
}

Eigen::Matrix4d vtkSlicerRegistrationWorkflowLogic::GetPrimaryRegistration() const
{
  return MatrixOf(this->GetTransform(PrimaryRegistrationRole()));
}

Eigen::Matrix4d vtkSlicerRegistrationWorkflowLogic::GetSecondaryRegistration() const
{
  return MatrixOf(this->GetTransform(SecondaryRegistrationRole()));
}

vtkSlicerRegistrationWorkflowLogic::SessionReport vtkSlicerRegistrationWorkflowLogic::PlaySimulatedSession(
  const lapnav::simulation::Session& session, Step lastStep)
{
  SessionReport report;
  lapnav::simulation::SimulatedToolSource source;
  const std::string tool = "StylusTipToTracker";
  // Queues the samples and reads them back as a tracker client would.
  auto play = [&](const std::vector<lapnav::simulation::PointerSample>& samples, reg::Points& tips,
                std::vector<double>& times) {
    source.Reset();
    source.Queue(samples);
    tips.clear();
    times.clear();
    while (source.Advance())
    {
      std::optional<lapnav::tracking::ToolPose> pose = source.LatestPose(tool);
      if (pose && pose->Valid)
      {
        tips.push_back(pose->Matrix.topRightCorner<3, 1>());
        times.push_back(pose->Timestamp);
      }
    }
  };
  auto stop = [&](const Result& r) {
    report.Message = r.Message;
    report.Refusals.push_back(r.Message);
    return report;
  };
  reg::Points tips;
  std::vector<double> times;
  if (this->GetCurrentStep() != LandmarkAcquisition)
  {
    report.Message = std::string("the workflow must be at landmark acquisition, not '") +
      GetStepName(this->GetCurrentStep()) + "'";
    return report;
  }
  Result r = this->StartStep(session.LandmarkStart);
  play(session.Landmarks, tips, times);
  for (size_t i = 0; i < tips.size() && r.Success; ++i)
  {
    r = this->AcquireLandmark(tips[i], times[i]);
  }
  if (r.Success)
  {
    r = this->RegisterInitialAlignment(times.empty() ? session.SurfaceStart : times.back());
  }
  if (!r.Success)
  {
    return stop(r);
  }
  if (lastStep >= SurfaceAcquisition)
  {
    double last = session.SurfaceStart;
    for (const auto& stroke : session.Strokes)
    {
      play(stroke, tips, times);
      if (tips.empty())
      {
        continue;
      }
      Result added = this->AddSurfaceStroke(tips, times);
      if (!added.Success)
      {
        ++report.RefusedStrokes;
        report.Refusals.push_back(added.Message);
      }
      last = times.back();
    }
    // A participant whose strokes were refused traces again.
    const int needed = this->GetSettings().MinimumSurfacePoints;
    for (size_t k = 0; k < session.SpareStrokes.size() && this->GetNumberOfSurfacePoints() < needed; ++k)
    {
      play(session.SpareStrokes[k], tips, times);
      if (tips.empty())
      {
        continue;
      }
      Result added = this->AddSurfaceStroke(tips, times);
      if (!added.Success)
      {
        ++report.RefusedStrokes;
        report.Refusals.push_back(added.Message);
      }
      last = times.back();
    }
    r = this->RegisterPrimary(last);
    if (!r.Success)
    {
      return stop(r);
    }
  }
  if (lastStep >= FiducialStorage)
  {
    // Fiducial placement starts after the last stroke traced, spare or not.
    r = this->StartStep(session.FiducialStart);
    play(session.FiducialRecordings, tips, times);
    for (size_t i = 0; i < tips.size() && r.Success; ++i)
    {
      r = this->AcquireFiducial(tips[i], times[i]);
    }
    if (r.Success)
    {
      r = this->StoreAcquiredFiducials(times.empty() ? session.SecondaryStart : times.back());
    }
    if (!r.Success)
    {
      return stop(r);
    }
  }
  if (lastStep >= SecondaryRegistration)
  {
    r = this->StartStep(session.SecondaryStart);
    play(session.FiducialReacquisitions, tips, times);
    for (size_t i = 0; i < tips.size() && r.Success; ++i)
    {
      r = this->ReacquireFiducial(tips[i], times[i]);
    }
    if (r.Success)
    {
      r = this->RegisterSecondary(times.empty() ? session.SecondaryStart : times.back());
    }
    if (!r.Success)
    {
      return stop(r);
    }
  }
  report.Success = true;
  report.Message = "session played up to " + std::string(GetStepName(lastStep));
  return report;
}
