#include "vtkMRMLModelNode.h"

#include "vtkMRMLDisplayNode.h"

#include <iomanip>
#include <sstream>
#include <vtkPointData.h>
#include <vtkCallbackCommand.h>
#include <vtkGeneralTransform.h>
#include <vtkLinearTransform.h>
#include <vtkMatrix4x4.h>
#include <vtkNew.h>
#include <vtkObjectFactory.h>
#include <vtkPoints.h>
#include <vtkPolyData.h>
#include <vtkReverseSense.h>
#include <vtkTransformPolyDataFilter.h>

#include <algorithm>
#include <limits>

vtkStandardNewMacro(vtkMRMLModelNode);

vtkMRMLModelNode::vtkMRMLModelNode()
{
  this->PolyDataCallbackCommand = vtkCallbackCommand::New();
  this->PolyDataCallbackCommand->SetClientData(this);
  this->PolyDataCallbackCommand->SetCallback(&vtkMRMLModelNode::PolyDataCallback);
}

vtkMRMLModelNode::~vtkMRMLModelNode()
{
  if (this->PolyData)
  {
    this->PolyData->RemoveObserver(this->PolyDataObserverTag);
  }
  this->PolyDataCallbackCommand->Delete();
}

vtkMRMLNode* vtkMRMLModelNode::CreateNodeInstance()
{
  return vtkMRMLModelNode::New();
}

void vtkMRMLModelNode::SetAndObservePolyData(vtkPolyData* polyData)
{
  if (this->PolyData == polyData)
  {
    return;
  }
  if (this->PolyData)
  {
    this->PolyData->RemoveObserver(this->PolyDataObserverTag);
    this->PolyDataObserverTag = 0;
  }
  this->PolyData = polyData;
  if (this->PolyData)
  {
    this->PolyDataObserverTag = this->PolyData->AddObserver(vtkCommand::ModifiedEvent, this->PolyDataCallbackCommand);
  }
  this->InvokeEvent(MeshModifiedEvent, this->PolyData.GetPointer());
  this->Modified();
}

void vtkMRMLModelNode::PolyDataCallback(vtkObject*, unsigned long, void* clientData, void*)
{
  static_cast<vtkMRMLModelNode*>(clientData)->OnPolyDataModified();
}

void vtkMRMLModelNode::OnPolyDataModified()
{
  this->InvokeEvent(MeshModifiedEvent, this->PolyData.GetPointer());
  this->Modified();
}

vtkPolyData* vtkMRMLModelNode::GetPolyData() const
{
  return this->PolyData;
}

vtkIdType vtkMRMLModelNode::GetNumberOfPoints() const
{
  return this->PolyData ? this->PolyData->GetNumberOfPoints() : 0;
}

vtkIdType vtkMRMLModelNode::GetNumberOfCells() const
{
  return this->PolyData ? this->PolyData->GetNumberOfCells() : 0;
}

bool vtkMRMLModelNode::GetBounds(double bounds[6]) const
{
  if (this->GetNumberOfPoints() == 0)
  {
    return false;
  }
  this->PolyData->GetPoints()->GetBounds(bounds);
  return true;
}

bool vtkMRMLModelNode::GetRASBounds(double bounds[6]) const
{
  if (this->GetNumberOfPoints() == 0)
  {
    return false;
  }
  // Every point, since a non-linear transform can bend the box's inside outwards.
  vtkNew<vtkGeneralTransform> toWorld;
  this->GetParentTransformToWorld(toWorld);
  for (int i = 0; i < 3; ++i)
  {
    bounds[2 * i] = std::numeric_limits<double>::max();
    bounds[2 * i + 1] = -std::numeric_limits<double>::max();
  }
  vtkPoints* points = this->PolyData->GetPoints();
  for (vtkIdType k = 0; k < points->GetNumberOfPoints(); ++k)
  {
    double p[3];
    double q[3];
    points->GetPoint(k, p);
    toWorld->TransformPoint(p, q);
    for (int i = 0; i < 3; ++i)
    {
      bounds[2 * i] = std::min(bounds[2 * i], q[i]);
      bounds[2 * i + 1] = std::max(bounds[2 * i + 1], q[i]);
    }
  }
  return true;
}

vtkMRMLModelDisplayNode* vtkMRMLModelNode::GetModelDisplayNode() const
{
  return vtkMRMLModelDisplayNode::SafeDownCast(this->GetDisplayNode());
}

bool vtkMRMLModelNode::ApplyTransform(vtkAbstractTransform* transform)
{
  if (!transform)
  {
    return false;
  }
  if (!this->PolyData || !this->PolyData->GetPoints())
  {
    return true; // nothing to move
  }
  vtkNew<vtkTransformPolyDataFilter> filter;
  filter->SetInputData(this->PolyData);
  filter->SetTransform(transform);
  // Hardening must not round coordinates to float precision.
  filter->SetOutputPointsPrecision(vtkAlgorithm::DOUBLE_PRECISION);
  filter->Update();
  vtkSmartPointer<vtkPolyData> result = filter->GetOutput();

  auto* linear = vtkLinearTransform::SafeDownCast(transform);
  if (linear && linear->GetMatrix()->Determinant() < 0)
  {
    vtkNew<vtkReverseSense> reverse;
    reverse->SetInputData(result);
    reverse->ReverseCellsOn();
    reverse->ReverseNormalsOff();
    reverse->Update();
    result = reverse->GetOutput();
  }
  // In place, so that whoever holds the poly data sees the new geometry.
  int wasModifying = this->StartModify();
  this->PolyData->DeepCopy(result);
  this->PolyData->Modified();
  this->EndModify(wasModifying);
  return true;
}

void vtkMRMLModelNode::Copy(vtkMRMLNode* node)
{
  int wasModifying = this->StartModify();
  this->Superclass::Copy(node);
  if (auto* other = vtkMRMLModelNode::SafeDownCast(node))
  {
    if (other->PolyData)
    {
      vtkNew<vtkPolyData> copy;
      copy->DeepCopy(other->PolyData);
      this->SetAndObservePolyData(copy);
    }
    else
    {
      this->SetAndObservePolyData(nullptr);
    }
  }
  this->EndModify(wasModifying);
}

void vtkMRMLModelNode::PrintSelf(ostream& os, vtkIndent indent)
{
  this->Superclass::PrintSelf(os, indent);
  os << indent << "NumberOfPoints: " << this->GetNumberOfPoints() << "\n";
  os << indent << "NumberOfCells: " << this->GetNumberOfCells() << "\n";
}

std::string vtkMRMLModelNode::GetContentSummary()
{
  vtkPolyData* poly = this->GetPolyData();
  if (!poly)
  {
    return "no data";
  }
  std::string s = std::to_string(poly->GetNumberOfPoints()) + " points";
  if (poly->GetNumberOfPolys() > 0)
  {
    s += ", " + std::to_string(poly->GetNumberOfPolys()) + " polygons";
  }
  if (poly->GetNumberOfLines() > 0)
  {
    s += ", " + std::to_string(poly->GetNumberOfLines()) + " lines";
  }
  for (const char* array : { "Normals", "RGB", "Timestamp" })
  {
    if (poly->GetPointData()->GetArray(array) || (std::string(array) == "Normals" && poly->GetPointData()->GetNormals()))
    {
      s += std::string(", ") + (std::string(array) == "RGB" ? "colours" : array == std::string("Normals") ? "normals" : "timestamps");
    }
  }
  return s;
}
