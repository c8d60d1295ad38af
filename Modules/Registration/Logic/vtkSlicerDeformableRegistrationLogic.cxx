#include "vtkSlicerDeformableRegistrationLogic.h"

#include "RegistrationVtk.h"

#include "vtkLapNavBSplineTransform.h"
#include "vtkMRMLBSplineTransformNode.h"
#include "vtkMRMLMarkupsNode.h"
#include "vtkMRMLModelNode.h"
#include "vtkMRMLScene.h"
#include "vtkMRMLTransformNode.h"

#include <vtkCommand.h>
#include <vtkGeneralTransform.h>
#include <vtkNew.h>
#include <vtkObjectFactory.h>
#include <vtkPolyData.h>

#include <stdexcept>

namespace def = lapnav::deformable;

vtkStandardNewMacro(vtkSlicerDeformableRegistrationLogic);

namespace
{
std::string NodeName(vtkMRMLNode* node)
{
  if (!node)
  {
    return "";
  }
  return node->GetName() ? node->GetName() : (node->GetID() ? node->GetID() : "");
}

bool IsUnder(vtkMRMLNode* node, vtkMRMLTransformNode* transform)
{
  auto* transformable = vtkMRMLTransformableNode::SafeDownCast(node);
  for (vtkMRMLTransformNode* parent = transformable ? transformable->GetParentTransformNode() : nullptr; parent;
       parent = parent->GetParentTransformNode())
  {
    if (parent == transform)
    {
      return true;
    }
  }
  return false;
}

// World (RAS) positions of a model's points or a markups list's defined points.
def::Points3 WorldPoints(vtkMRMLNode* node)
{
  def::Points3 points;
  if (auto* markups = vtkMRMLMarkupsNode::SafeDownCast(node))
  {
    for (int i = 0; i < markups->GetNumberOfControlPoints(); ++i)
    {
      const vtkMRMLMarkupsNode::ControlPoint* point = markups->GetNthControlPoint(i);
      if (point && point->PositionStatus == vtkMRMLMarkupsNode::PositionDefined)
      {
        double p[3];
        markups->GetNthControlPointPositionWorld(i, p);
        points.emplace_back(p[0], p[1], p[2]);
      }
    }
    return points;
  }
  auto* model = vtkMRMLModelNode::SafeDownCast(node);
  if (!model || !model->GetPolyData())
  {
    return points;
  }
  points = lapnav::registration::PointsFromPolyData(model->GetPolyData());
  if (model->GetParentTransformNode())
  {
    vtkNew<vtkGeneralTransform> toWorld;
    model->GetParentTransformToWorld(toWorld);
    for (Eigen::Vector3d& p : points)
    {
      double in[3] = { p.x(), p.y(), p.z() };
      double out[3];
      toWorld->TransformPoint(in, out);
      p = Eigen::Vector3d(out[0], out[1], out[2]);
    }
  }
  return points;
}
} // namespace

vtkSlicerDeformableRegistrationLogic::vtkSlicerDeformableRegistrationLogic() = default;
vtkSlicerDeformableRegistrationLogic::~vtkSlicerDeformableRegistrationLogic() = default;

void vtkSlicerDeformableRegistrationLogic::PrintSelf(ostream& os, vtkIndent indent)
{
  this->Superclass::PrintSelf(os, indent);
  os << indent << "Scene: " << this->Scene.GetPointer() << "\n";
}

void vtkSlicerDeformableRegistrationLogic::SetMRMLScene(vtkMRMLScene* scene)
{
  this->Scene = scene;
  this->Modified();
}

vtkMRMLScene* vtkSlicerDeformableRegistrationLogic::GetMRMLScene() const
{
  return this->Scene;
}

vtkSlicerDeformableRegistrationLogic::FfdResult vtkSlicerDeformableRegistrationLogic::RegisterFfd(
  vtkMRMLNode* moving, vtkMRMLNode* fixed, vtkMRMLBSplineTransformNode* output)
{
  return this->RegisterFfd(moving, fixed, output, def::FfdOptions());
}

vtkSlicerDeformableRegistrationLogic::FfdResult vtkSlicerDeformableRegistrationLogic::RegisterFfd(
  vtkMRMLNode* moving, vtkMRMLNode* fixed, vtkMRMLBSplineTransformNode* output, const def::FfdOptions& options)
{
  FfdResult result;
  double fraction = 0.0;
  this->InvokeEvent(vtkCommand::ProgressEvent, &fraction);
  auto refuse = [&](const std::string& message) {
    result.ErrorMessage = message;
    fraction = 1.0;
    this->InvokeEvent(vtkCommand::ProgressEvent, &fraction);
    return result;
  };
  if (!this->Scene)
  {
    return refuse("FFD: the logic has no scene");
  }
  if (!moving || !fixed)
  {
    return refuse("FFD needs a moving and a fixed node");
  }
  if (!vtkMRMLModelNode::SafeDownCast(moving) && !vtkMRMLMarkupsNode::SafeDownCast(moving))
  {
    return refuse(std::string("the moving node must be a model, point cloud or markups node, not ") +
      moving->GetClassName());
  }
  if (!vtkMRMLModelNode::SafeDownCast(fixed))
  {
    return refuse(std::string("the fixed node must be a model or point cloud node, not ") + fixed->GetClassName());
  }
  if (moving->GetScene() != this->Scene.GetPointer() || fixed->GetScene() != this->Scene.GetPointer())
  {
    return refuse("the moving and fixed nodes must be in the logic's scene");
  }
  if (output)
  {
    if (output->GetScene() != this->Scene.GetPointer())
    {
      return refuse("output transform '" + NodeName(output) + "' is not in the logic's scene");
    }
    if (output->GetParentTransformNode())
    {
      return refuse("output transform '" + NodeName(output) +
        "' has a parent transform: the result is a world-to-world deformation, put it at the top of the hierarchy");
    }
    if (IsUnder(moving, output) || IsUnder(fixed, output))
    {
      return refuse("the moving or fixed node is under the output transform '" + NodeName(output) +
        "': its world coordinates would change with the result; place nodes under it after registering");
    }
  }

  def::FfdOptions algorithm = options;
  algorithm.progress = [&](double f, const std::string& stage) {
    double value = 0.05 + 0.9 * f;
    this->InvokeEvent(vtkCommand::ProgressEvent, &value);
    return options.progress ? options.progress(f, stage) : true;
  };
  try
  {
    const def::Points3 movingPoints = WorldPoints(moving);
    const def::Points3 fixedPoints = WorldPoints(fixed);
    result.NumberOfMovingPoints = static_cast<int>(movingPoints.size());
    result.NumberOfFixedPoints = static_cast<int>(fixedPoints.size());
    if (movingPoints.empty())
    {
      return refuse("FFD: the moving node '" + NodeName(moving) + "' has no points");
    }
    if (fixedPoints.empty())
    {
      return refuse("FFD: the fixed node '" + NodeName(fixed) + "' has no points");
    }
    result.Ffd = def::RegisterFfd(movingPoints, fixedPoints, algorithm);
  }
  catch (const std::exception& e)
  {
    return refuse(e.what());
  }

  const def::BSplineGrid3& grid = result.Ffd.grid;
  vtkNew<vtkLapNavBSplineTransform> transform;
  double origin[3];
  double spacing[3];
  double direction[3][3];
  int size[3];
  for (int a = 0; a < 3; ++a)
  {
    origin[a] = grid.origin[a];
    spacing[a] = grid.spacing[a];
    size[a] = grid.size[static_cast<size_t>(a)];
    for (int b = 0; b < 3; ++b)
    {
      direction[a][b] = grid.direction(a, b);
    }
  }
  if (!transform->SetGrid(origin, spacing, direction, size) || !transform->SetCoefficients(grid.coefficients))
  {
    return refuse("FFD: the result grid was refused by the B-spline transform");
  }
  if (!output)
  {
    output = vtkMRMLBSplineTransformNode::SafeDownCast(
      this->Scene->AddNewNodeByClass("vtkMRMLBSplineTransformNode", NodeName(moving) + "ToFixedFFD"));
    if (!output)
    {
      return refuse("could not add a B-spline transform node to the scene");
    }
    result.OutputTransformCreated = true;
  }
  int wasModifying = output->StartModify();
  output->SetGridTransform(transform, false);
  output->SetNodeReferenceID("spatialRegistrationMoving", moving->GetID() ? moving->GetID() : "");
  output->SetNodeReferenceID("spatialRegistrationFixed", fixed->GetID() ? fixed->GetID() : "");
  output->EndModify(wasModifying);
  result.OutputTransform = output;
  result.Success = true;
  fraction = 1.0;
  this->InvokeEvent(vtkCommand::ProgressEvent, &fraction);
  return result;
}
