#include "vtkSlicerRegistrationWorkflowLogic.h"

#include "vtkSlicerDeformableRegistrationLogic.h"
#include "vtkSlicerRegistrationLogic.h"

#include "ClosestPointLocators.h"
#include "RegistrationVtk.h"
#include "SamplePlayer.h"

#include "vtkMRMLBSplineTransformNode.h"
#include "vtkMRMLDisplayNode.h"
#include "vtkMRMLLinearTransformNode.h"
#include "vtkMRMLMarkupsFiducialNode.h"
#include "vtkMRMLModelNode.h"
#include "vtkMRMLPointCloudNode.h"
#include "vtkMRMLScene.h"
#include "vtkMRMLScriptedModuleNode.h"

#include <vtkGeneralTransform.h>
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
// The same in words, for what people read (undo descriptions).
const char* const StepTitles[] = { "planning", "landmark acquisition", "surface acquisition", "fiducial storage",
  "secondary registration", "complete" };

// How many distances exceed `limit`, and the largest of them all.
int CountBeyond(const std::vector<double>& distances, double limit, double& largest)
{
  int count = 0;
  largest = 0.0;
  for (double d : distances)
  {
    count += d > limit ? 1 : 0;
    largest = std::max(largest, d);
  }
  return count;
}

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

// Removes a node the workflow created, with its display nodes.
void RemoveCreatedNode(vtkMRMLScene* scene, vtkMRMLNode* node)
{
  std::vector<vtkMRMLNode*> displays;
  if (auto* displayable = vtkMRMLDisplayableNode::SafeDownCast(node))
  {
    for (int i = 0; i < displayable->GetNumberOfDisplayNodes(); ++i)
    {
      if (vtkMRMLNode* d = displayable->GetNthDisplayNode(i))
      {
        displays.push_back(d);
      }
    }
  }
  scene->RemoveNode(node);
  for (vtkMRMLNode* d : displays)
  {
    scene->RemoveNode(d);
  }
}
} // namespace

vtkSlicerRegistrationWorkflowLogic::vtkSlicerRegistrationWorkflowLogic()
  : RegistrationLogic(vtkSmartPointer<vtkSlicerRegistrationLogic>::New())
  , DeformableLogic(vtkSmartPointer<vtkSlicerDeformableRegistrationLogic>::New())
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
  ++this->Revision;
  this->RegistrationLogic->SetMRMLScene(scene);
  this->DeformableLogic->SetMRMLScene(scene);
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
  ++this->Revision;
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
  for (const char* optional : { SecondaryRefinementRole(), RefinementSurfacePointsRole() })
  {
    nodes.push_back(this->GetNode(optional));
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
  vtkMRMLLinearTransformNode* secondary = this->GetTransform(SecondaryRegistrationRole());
  vtkMRMLTransformNode* secondaryParent = secondary ? secondary->GetParentTransformNode() : nullptr;
  snapshot.SecondaryParentID = secondaryParent ? secondaryParent->GetID() : "";
  return snapshot;
}

void vtkSlicerRegistrationWorkflowLogic::RestoreSnapshot(const Snapshot& snapshot)
{
  // Nodes created after the snapshot (the refinement's) leave the scene.
  std::vector<vtkMRMLNode*> created;
  for (const char* optional : { SecondaryRefinementRole(), RefinementSurfacePointsRole() })
  {
    vtkMRMLNode* n = this->GetNode(optional);
    if (n && n->GetID() && !snapshot.Nodes.count(n->GetID()))
    {
      created.push_back(n);
    }
  }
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
  if (vtkMRMLLinearTransformNode* secondary = this->GetTransform(SecondaryRegistrationRole()))
  {
    secondary->SetAndObserveTransformNodeID(snapshot.SecondaryParentID);
  }
  for (vtkMRMLNode* n : created)
  {
    RemoveCreatedNode(this->Scene, n);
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
  ++this->Revision;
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
  ++this->Revision;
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
  this->PushUndo(this->TakeSnapshot(std::string("start timing ") + StepTitles[this->GetCurrentStep()]));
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

vtkSlicerRegistrationWorkflowLogic::Result vtkSlicerRegistrationWorkflowLogic::RegisterPairedPointStep(Step step,
  const std::string& task, std::string (vtkSlicerRegistrationWorkflowLogic::*compute)(), const char* orderRole,
  double timestamp, const std::function<std::string()>& describe)
{
  std::string problem = this->CheckStep(step, task.c_str());
  if (!problem.empty())
  {
    return this->Refuse(problem);
  }
  if (!std::isfinite(timestamp))
  {
    return this->Refuse(task + ": the timestamp must be finite");
  }
  Snapshot before = this->TakeSnapshot("register the " + task);
  problem = (this->*compute)();
  if (!problem.empty())
  {
    this->RestoreSnapshot(before);
    return this->Refuse(task + ": " + problem);
  }
  this->PushUndo(std::move(before));
  this->Highlight(this->GetMarkups(orderRole), -1);
  this->CompleteStep(step, timestamp);
  return this->Accept(task + ": " + describe());
}

vtkSlicerRegistrationWorkflowLogic::Result vtkSlicerRegistrationWorkflowLogic::RegisterInitialAlignment(double timestamp)
{
  return this->RegisterPairedPointStep(LandmarkAcquisition, "initial alignment",
    &vtkSlicerRegistrationWorkflowLogic::ComputeInitialAlignment, PlannedLandmarksRole(), timestamp,
    [this] { return "FRE " + Mm(this->GetResult("initialAlignmentFre")); });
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
  double farthest = 0.0;
  const int far = CountBeyond(distances, s.MaximumDistanceFromSurface, farthest);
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

std::vector<vtkMTimeType> vtkSlicerRegistrationWorkflowLogic::PrimaryInputTimes() const
{
  // Direct edits (a GUI moving a surface point, changing a parameter) bypass
  // the revision counter; these modification times catch them. The model
  // node itself is left out: showing or hiding it must not void a job.
  vtkMRMLModelNode* model = this->GetModelNode();
  vtkMRMLPointCloudNode* cloud = this->GetSurfacePoints();
  return { this->ParameterNode ? this->ParameterNode->GetMTime() : 0, cloud ? cloud->GetMTime() : 0,
    cloud && cloud->GetPolyData() ? cloud->GetPolyData()->GetMTime() : 0,
    this->GetTransform(InitialAlignmentRole()) ? this->GetTransform(InitialAlignmentRole())->GetMTime() : 0,
    model && model->GetPolyData() ? model->GetPolyData()->GetMTime() : 0 };
}

std::string vtkSlicerRegistrationWorkflowLogic::GatherPrimaryInputs(PrimaryJob& job) const
{
  const Settings s = this->GetSettings();
  vtkMRMLPointCloudNode* cloud = this->GetSurfacePoints();
  int count = this->GetNumberOfSurfacePoints();
  if (count < s.MinimumSurfacePoints)
  {
    return "ICP needs at least " + std::to_string(s.MinimumSurfacePoints) + " surface points, got " +
      std::to_string(count) + ": trace more of the surface";
  }
  job.SurfacePoints.clear();
  job.SurfacePoints.reserve(static_cast<size_t>(count));
  for (vtkIdType i = 0; i < cloud->GetNumberOfPoints(); ++i)
  {
    double p[3];
    cloud->GetPoint(i, p);
    job.SurfacePoints.push_back(Eigen::Vector3d(p[0], p[1], p[2]));
  }
  job.ModelSurface = this->GetModelCache().Surface;
  const Eigen::Matrix4d trackerToModel = this->GetInitialAlignment().inverse();
  job.Options = reg::IcpOptions();
  job.Options.method = s.IcpMethod;
  job.Options.initialTransform = trackerToModel;
  job.Options.maximumIterations = s.MaximumIcpIterations;
  if (s.HiddenSurfaceRemoval)
  {
    job.Options.visibleFrom = reg::TransformPoint(trackerToModel, s.Viewpoint);
  }
  job.Computed = false;
  job.Error.clear();
  job.Icp = reg::IcpResult();
  job.Owner = this;
  job.ParameterNodeID = this->ParameterNode->GetID() ? this->ParameterNode->GetID() : "";
  job.Revision = this->Revision;
  job.InputTimes = this->PrimaryInputTimes();
  return "";
}

void vtkSlicerRegistrationWorkflowLogic::ComputePrimaryJob(
  PrimaryJob& job, const std::function<void(double fraction)>& progress)
{
  if (progress)
  {
    progress(0.0);
  }
  job.Error.clear();
  if (!job.ModelSurface)
  {
    job.Error = "the job has no model surface (it was not prepared by PreparePrimary)";
  }
  else
  {
    try
    {
      reg::IcpOptions options = job.Options;
      if (progress)
      {
        // The ICP usually converges well before its iteration limit: the
        // fraction is a lower bound that reaches 1 when the job ends.
        const int limit = std::max(1, options.maximumIterations);
        options.iterationCallback = [&progress, limit](int iterations, double) {
          progress(std::min(0.99, static_cast<double>(iterations) / limit));
        };
      }
      job.Icp = reg::RegisterIcp(job.SurfacePoints, *job.ModelSurface, options);
      if (job.Icp.stopReason == reg::IcpStopReason::TooFewInliers ||
        job.Icp.stopReason == reg::IcpStopReason::Degenerate)
      {
        job.Error = "ICP failed: " + job.Icp.message;
      }
    }
    catch (const std::exception& e)
    {
      job.Error = std::string("ICP refused its input: ") + e.what();
    }
  }
  job.Computed = true;
  if (progress)
  {
    progress(1.0);
  }
}

std::string vtkSlicerRegistrationWorkflowLogic::WritePrimary(const PrimaryJob& job)
{
  if (!job.Error.empty())
  {
    return job.Error;
  }
  const reg::IcpResult& icp = job.Icp;
  SetMatrix(this->GetTransform(PrimaryRegistrationRole()), icp.transform.inverse());
  this->SetNumber("primaryRms", icp.rms);
  this->SetNumber("primaryIterations", icp.iterations);
  this->SetNumber("primaryInlierFraction", icp.inlierFraction);
  this->SetNumber("primarySurfacePoints", static_cast<double>(job.SurfacePoints.size()));
  this->ParameterNode->SetParameter("primaryStopReason", reg::ToString(icp.stopReason));
  this->GetModelNode()->SetAndObserveTransformNodeID(this->GetTransform(PrimaryRegistrationRole())->GetID());
  return "";
}

std::string vtkSlicerRegistrationWorkflowLogic::ComputePrimary()
{
  PrimaryJob job;
  std::string problem = this->GatherPrimaryInputs(job);
  if (!problem.empty())
  {
    return problem;
  }
  ComputePrimaryJob(job, nullptr);
  return this->WritePrimary(job);
}

std::shared_ptr<vtkSlicerRegistrationWorkflowLogic::PrimaryJob> vtkSlicerRegistrationWorkflowLogic::PreparePrimary(
  double timestamp, Result& refusal)
{
  std::string problem = this->CheckStep(SurfaceAcquisition, "primary registration");
  if (problem.empty() && !std::isfinite(timestamp))
  {
    problem = "primary registration: the timestamp must be finite";
  }
  auto job = std::make_shared<PrimaryJob>();
  if (problem.empty())
  {
    problem = this->GatherPrimaryInputs(*job);
    if (!problem.empty())
    {
      problem = "primary registration: " + problem;
    }
  }
  if (!problem.empty())
  {
    refusal = this->Refuse(problem);
    return nullptr;
  }
  job->Timestamp = timestamp;
  refusal = Result{ true, "primary registration prepared: ICP of " + std::to_string(job->SurfacePoints.size()) +
      " surface points" };
  return job;
}

vtkSlicerRegistrationWorkflowLogic::Result vtkSlicerRegistrationWorkflowLogic::ApplyPrimary(const PrimaryJob& job)
{
  std::string problem = this->CheckStep(SurfaceAcquisition, "primary registration");
  if (!problem.empty())
  {
    return this->Refuse(problem);
  }
  if (job.Owner != this || job.ParameterNodeID != (this->ParameterNode->GetID() ? this->ParameterNode->GetID() : ""))
  {
    return this->Refuse("primary registration: the job was prepared for another workflow; prepare it again");
  }
  if (job.Revision != this->Revision || job.InputTimes != this->PrimaryInputTimes())
  {
    return this->Refuse("primary registration: the workflow changed since the ICP was prepared (an undo, a new "
                        "surface stroke, new settings or an edited input); nothing was applied, prepare it again");
  }
  if (!job.Computed)
  {
    return this->Refuse("primary registration: the ICP job has not been computed (call ComputePrimaryJob)");
  }
  if (!job.Error.empty())
  {
    // Refused before any node is touched, so the job's inputs stay current.
    return this->Refuse("primary registration: " + job.Error);
  }
  Snapshot before = this->TakeSnapshot("register the primary registration (ICP)");
  problem = this->WritePrimary(job);
  if (!problem.empty())
  {
    this->RestoreSnapshot(before);
    return this->Refuse("primary registration: " + problem);
  }
  this->PushUndo(std::move(before));
  this->CompleteStep(SurfaceAcquisition, job.Timestamp);
  return this->Accept("primary registration: ICP RMS " + Mm(this->GetResult("primaryRms")) + " after " +
    Number(this->GetResult("primaryIterations"), 6) + " iterations");
}

vtkSlicerRegistrationWorkflowLogic::Result vtkSlicerRegistrationWorkflowLogic::RegisterPrimary(double timestamp)
{
  Result refusal;
  std::shared_ptr<PrimaryJob> job = this->PreparePrimary(timestamp, refusal);
  if (!job)
  {
    return refusal;
  }
  ComputePrimaryJob(*job, nullptr);
  return this->ApplyPrimary(*job);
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
  return this->RegisterPairedPointStep(SecondaryRegistration, "secondary registration",
    &vtkSlicerRegistrationWorkflowLogic::ComputeSecondary, StoredFiducialsRole(), timestamp, [this] {
      return "FRE " + Mm(this->GetResult("secondaryFre")) + " on " +
        Number(this->GetResult("secondaryFiducialsUsed"), 3) + " fiducials";
    });
}

vtkSlicerRegistrationWorkflowLogic::Result vtkSlicerRegistrationWorkflowLogic::RefineSecondary(
  const reg::Points& trackerSurfacePoints, double timestamp)
{
  std::string problem = this->CheckStep(Complete, "secondary refinement");
  if (!problem.empty())
  {
    return this->Refuse(problem + " (the refinement follows the secondary registration)");
  }
  if (this->GetNode(SecondaryRefinementRole()))
  {
    return this->Refuse("secondary refinement: the secondary registration is refined already; undo the refinement "
                        "to refine it again");
  }
  const int count = static_cast<int>(trackerSurfacePoints.size());
  if (count < MinimumRefinementPoints())
  {
    return this->Refuse("secondary refinement (FFD) needs at least " + std::to_string(MinimumRefinementPoints()) +
      " surface points, got " + std::to_string(count) + ": trace more of the organ after the resection");
  }
  for (int i = 0; i < count; ++i)
  {
    if (!Finite(trackerSurfacePoints[i]))
    {
      return this->Refuse("secondary refinement: surface point " + std::to_string(i) +
        " is NaN or infinite (tool not seen?); nothing was changed");
    }
  }
  if (!std::isfinite(timestamp))
  {
    return this->Refuse("secondary refinement: the timestamp must be finite");
  }
  const Settings s = this->GetSettings();
  std::vector<double> distances =
    this->DistancesFromModel(reg::TransformPoints(this->GetSecondaryRegistration().inverse(), trackerSurfacePoints));
  double farthest = 0.0;
  const int far = CountBeyond(distances, s.MaximumDistanceFromSurface, farthest);
  if (far > 0)
  {
    return this->Refuse("secondary refinement: " + std::to_string(far) + " of the " + std::to_string(count) +
      " surface points are more than " + Mm(s.MaximumDistanceFromSurface) +
      " from the model under the secondary registration (farthest " + Mm(farthest) +
      "): the tip left the surface or the secondary registration is wrong; nothing was changed");
  }

  Snapshot before = this->TakeSnapshot("refine the secondary registration (FFD)");
  auto* cloud = vtkMRMLPointCloudNode::SafeDownCast(
    this->Scene->AddNewNodeByClass("vtkMRMLPointCloudNode", "RefinementSurfacePoints"));
  for (const Eigen::Vector3d& p : trackerSurfacePoints)
  {
    cloud->AddPoint(p.x(), p.y(), p.z(), timestamp);
  }
  cloud->CreateDefaultDisplayNodes();
  auto* refinement = vtkMRMLBSplineTransformNode::SafeDownCast(
    this->Scene->AddNewNodeByClass("vtkMRMLBSplineTransformNode", "SecondaryRefinement"));
  problem = this->ComputeRefinement(refinement, cloud);
  if (!problem.empty())
  {
    RemoveCreatedNode(this->Scene, refinement);
    RemoveCreatedNode(this->Scene, cloud);
    this->RestoreSnapshot(before);
    return this->Refuse("secondary refinement: " + problem);
  }
  this->ParameterNode->SetNodeReferenceID(SecondaryRefinementRole(), refinement->GetID());
  this->ParameterNode->SetNodeReferenceID(RefinementSurfacePointsRole(), cloud->GetID());
  this->GetTransform(SecondaryRegistrationRole())->SetAndObserveTransformNodeID(refinement->GetID());
  const double start = this->GetNumber("stepStart", std::numeric_limits<double>::quiet_NaN());
  this->SetNumber("tct.secondaryRefinement", std::isfinite(start) ? timestamp - start : 0.0);
  this->PushUndo(std::move(before));
  return this->Accept("secondary refinement (FFD): surface RMSE " + Mm(this->GetResult("refinementRmseBefore")) +
    " -> " + Mm(this->GetResult("refinementRmseAfter")) + " on " + std::to_string(count) + " points, min det J " +
    Number(this->GetResult("refinementMinimumJacobian"), 3));
}

std::string vtkSlicerRegistrationWorkflowLogic::ComputeRefinement(
  vtkMRMLBSplineTransformNode* refinement, vtkMRMLPointCloudNode* cloud)
{
  // The secondary registration must not be under the result while it is fitted.
  vtkMRMLLinearTransformNode* secondary = this->GetTransform(SecondaryRegistrationRole());
  secondary->SetAndObserveTransformNodeID("");
  lapnav::deformable::FfdOptions options;
  // A trace covers part of the organ: every traced point must find the
  // model, not every model vertex the trace.
  options.correspondence = lapnav::deformable::Correspondence::FixedToMoving;
  vtkSlicerDeformableRegistrationLogic::FfdResult ffd =
    this->DeformableLogic->RegisterFfd(this->GetModelNode(), cloud, refinement, options);
  if (!ffd.Success)
  {
    return ffd.ErrorMessage;
  }
  // The trace's RMSE to the model surface before and after (trace -> model:
  // the FFD's own RMSE runs model -> trace, which a partial trace inflates).
  reg::Points trace;
  for (vtkIdType i = 0; i < cloud->GetNumberOfPoints(); ++i)
  {
    double p[3];
    cloud->GetPoint(i, p);
    trace.push_back(Eigen::Vector3d(p[0], p[1], p[2]));
  }
  const reg::Surface& surface = *this->GetModelCache().Surface;
  const reg::Points rigid = reg::TransformPoints(this->GetSecondaryRegistration(), surface.points);
  const reg::Points deformed = lapnav::deformable::TransformPoints(ffd.Ffd.grid, rigid);
  const reg::TriangleLocator rigidLocator(rigid, surface.triangles);
  const reg::TriangleLocator deformedLocator(deformed, surface.triangles);
  double before2 = 0.0;
  double after2 = 0.0;
  for (const Eigen::Vector3d& p : trace)
  {
    before2 += rigidLocator.Closest(p).squaredDistance;
    after2 += deformedLocator.Closest(p).squaredDistance;
  }
  const double n = static_cast<double>(std::max<size_t>(1, trace.size()));
  this->SetNumber("refinementRmseBefore", std::sqrt(before2 / n));
  this->SetNumber("refinementRmseAfter", std::sqrt(after2 / n));
  this->SetNumber("refinementMinimumJacobian", ffd.Ffd.minimumJacobianDeterminant);
  this->SetNumber("refinementIterations", ffd.Ffd.iterations);
  this->SetNumber("refinementSurfacePoints", static_cast<double>(trace.size()));
  secondary->SetAndObserveTransformNodeID(refinement->GetID());
  return "";
}

reg::Points vtkSlicerRegistrationWorkflowLogic::GetModelPointsInTracker(const reg::Points& modelPoints) const
{
  vtkMRMLModelNode* model = this->GetModelNode();
  if (!model || !model->GetParentTransformNode())
  {
    return modelPoints;
  }
  vtkNew<vtkGeneralTransform> toWorld;
  model->GetParentTransformToWorld(toWorld);
  reg::Points placed;
  for (const Eigen::Vector3d& p : modelPoints)
  {
    double in[3] = { p.x(), p.y(), p.z() };
    double out[3];
    toWorld->TransformPoint(in, out);
    placed.push_back(Eigen::Vector3d(out[0], out[1], out[2]));
  }
  return placed;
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
  auto* refinement = vtkMRMLBSplineTransformNode::SafeDownCast(this->GetNode(SecondaryRefinementRole()));
  auto* refinementPoints = vtkMRMLPointCloudNode::SafeDownCast(this->GetNode(RefinementSurfacePointsRole()));
  const bool refit = lastStep >= SecondaryRegistration && refinement && refinementPoints;
  if (refit)
  {
    // The paired-point registration writes a top-level transform; the refit puts it back under the FFD.
    this->GetTransform(SecondaryRegistrationRole())->SetAndObserveTransformNodeID("");
  }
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
  // A refined secondary registration is refined again from its stored trace.
  if (refit)
  {
    std::string problem = this->ComputeRefinement(refinement, refinementPoints);
    if (!problem.empty())
    {
      this->RestoreSnapshot(before);
      return this->Refuse("recompute (secondary refinement): " + problem);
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
  lapnav::simulation::SimulatedSamplePlayer player;
  return this->PlaySession(session, player, lastStep);
}

vtkSlicerRegistrationWorkflowLogic::SessionReport vtkSlicerRegistrationWorkflowLogic::PlaySession(
  const lapnav::simulation::Session& session, lapnav::simulation::SamplePlayer& player, Step lastStep)
{
  try
  {
    return this->PlaySessionSteps(session, player, lastStep);
  }
  catch (const std::runtime_error& e)
  {
    // The steps accepted so far stay (and can be undone), as in an OR where
    // the tracker drops out mid-session.
    SessionReport report;
    report.Message = std::string("the tracker connection failed: ") + e.what();
    report.Refusals.push_back(report.Message);
    return report;
  }
}

vtkSlicerRegistrationWorkflowLogic::SessionReport vtkSlicerRegistrationWorkflowLogic::PlaySessionSteps(
  const lapnav::simulation::Session& session, lapnav::simulation::SamplePlayer& player, Step lastStep)
{
  SessionReport report;
  using Acquisition = lapnav::simulation::SamplePlayer::Acquisition;
  auto play = [&](const std::vector<lapnav::simulation::PointerSample>& samples, reg::Points& tips,
                std::vector<double>& times, Acquisition kind = Acquisition::Points) {
    player.Play(samples, kind, tips, times);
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
      play(stroke, tips, times, Acquisition::Stroke);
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
      play(session.SpareStrokes[k], tips, times, Acquisition::Stroke);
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
