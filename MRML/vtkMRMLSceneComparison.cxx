#include "vtkMRMLSceneComparison.h"

#include "vtkMRMLDisplayNode.h"
#include "vtkMRMLMarkupsNode.h"
#include "vtkMRMLModelNode.h"
#include "vtkMRMLScalarVolumeNode.h"
#include "vtkMRMLScene.h"
#include "vtkMRMLSegmentationNode.h"
#include "vtkMRMLStorageNode.h"
#include "vtkMRMLTransformNode.h"

#include <vtkAbstractTransform.h>
#include <vtkGeneralTransform.h>
#include <vtkImageData.h>
#include <vtkMath.h>
#include <vtkMatrix4x4.h>
#include <vtkNew.h>
#include <vtkPointData.h>
#include <vtkPoints.h>
#include <vtkPolyData.h>

#include <algorithm>
#include <cmath>
#include <sstream>

namespace mrmlcompare
{
namespace
{
std::string Label(vtkMRMLNode* n)
{
  return std::string(n->GetNodeTagName()) + " '" + (n->GetName() ? n->GetName() : "") + "' (" + n->GetID() + ")";
}

std::string Str(double v)
{
  std::ostringstream s;
  s << v;
  return s.str();
}

// World transform of a transformable node's data: probe points on a cube
// around `centre` mapped by both and compared.
void CompareWorldTransforms(vtkMRMLTransformableNode* e, vtkMRMLTransformableNode* a, const double centre[3],
  double tolerance, Report& r)
{
  vtkNew<vtkGeneralTransform> te;
  vtkNew<vtkGeneralTransform> ta;
  e->GetParentTransformToWorld(te);
  a->GetParentTransformToWorld(ta);
  if (auto* et = vtkMRMLTransformNode::SafeDownCast(e))
  {
    et->GetTransformToWorld(te);
    vtkMRMLTransformNode::SafeDownCast(a)->GetTransformToWorld(ta);
  }
  double worst = 0;
  for (int i = -1; i <= 1; ++i)
  {
    for (int j = -1; j <= 1; ++j)
    {
      for (int k = -1; k <= 1; ++k)
      {
        double p[3] = { centre[0] + 40.0 * i, centre[1] + 40.0 * j, centre[2] + 40.0 * k };
        double qe[3], qa[3];
        te->TransformPoint(p, qe);
        ta->TransformPoint(p, qa);
        worst = std::max(worst, std::sqrt(vtkMath::Distance2BetweenPoints(qe, qa)));
      }
    }
  }
  r.MaxCoordinateDifference = std::max(r.MaxCoordinateDifference, worst);
  if (!(worst <= tolerance))
  {
    r.Differences.push_back(Label(e) + ": transform to world differs by " + Str(worst) + " mm");
  }
}

void ComparePoints(vtkPoints* pe, vtkPoints* pa, const std::string& what, double tolerance, Report& r)
{
  if (!pe || !pa || pe->GetNumberOfPoints() != pa->GetNumberOfPoints())
  {
    r.Differences.push_back(what + ": point counts differ (" + std::to_string(pe ? pe->GetNumberOfPoints() : 0) +
      " vs " + std::to_string(pa ? pa->GetNumberOfPoints() : 0) + ")");
    return;
  }
  double worst = 0;
  for (vtkIdType i = 0; i < pe->GetNumberOfPoints(); ++i)
  {
    double a[3], b[3];
    pe->GetPoint(i, a);
    pa->GetPoint(i, b);
    worst = std::max(worst, std::sqrt(vtkMath::Distance2BetweenPoints(a, b)));
  }
  r.MaxCoordinateDifference = std::max(r.MaxCoordinateDifference, worst);
  if (!(worst <= tolerance))
  {
    r.Differences.push_back(what + ": points differ by up to " + Str(worst) + " mm");
  }
}

void CompareImages(vtkImageData* ie, vtkImageData* ia, vtkMatrix4x4* me, vtkMatrix4x4* ma, const std::string& what,
  double tolerance, Report& r)
{
  if (!ie || !ia)
  {
    if (ie != ia)
    {
      r.Differences.push_back(what + ": image missing");
    }
    return;
  }
  int de[3], da[3];
  ie->GetDimensions(de);
  ia->GetDimensions(da);
  if (de[0] != da[0] || de[1] != da[1] || de[2] != da[2])
  {
    r.Differences.push_back(what + ": dimensions differ");
    return;
  }
  // Voxel-centre positions: corners of the grid mapped by both IJK-to-RAS matrices.
  double worst = 0;
  for (int c = 0; c < 8; ++c)
  {
    double ijk[4] = { (c & 1) ? de[0] - 1.0 : 0.0, (c & 2) ? de[1] - 1.0 : 0.0, (c & 4) ? de[2] - 1.0 : 0.0, 1.0 };
    double pe[4], pa[4];
    me->MultiplyPoint(ijk, pe);
    ma->MultiplyPoint(ijk, pa);
    worst = std::max(worst, std::sqrt(vtkMath::Distance2BetweenPoints(pe, pa)));
  }
  r.MaxCoordinateDifference = std::max(r.MaxCoordinateDifference, worst);
  if (!(worst <= tolerance))
  {
    r.Differences.push_back(what + ": voxel positions differ by up to " + Str(worst) + " mm");
  }
  if (ie->GetScalarType() != ia->GetScalarType())
  {
    r.Differences.push_back(what + ": voxel types differ (" + std::string(ie->GetScalarTypeAsString()) + " vs " +
      ia->GetScalarTypeAsString() + ")");
  }
  vtkDataArray* se = ie->GetPointData()->GetScalars();
  vtkDataArray* sa = ia->GetPointData()->GetScalars();
  if (!se || !sa || se->GetNumberOfTuples() != sa->GetNumberOfTuples())
  {
    r.Differences.push_back(what + ": voxel arrays differ in size");
    return;
  }
  double worstValue = 0;
  for (vtkIdType i = 0; i < se->GetNumberOfTuples(); ++i)
  {
    worstValue = std::max(worstValue, std::abs(se->GetComponent(i, 0) - sa->GetComponent(i, 0)));
  }
  r.MaxVoxelDifference = std::max(r.MaxVoxelDifference, worstValue);
  if (worstValue != 0)
  {
    r.Differences.push_back(what + ": voxel values differ by up to " + Str(worstValue));
  }
}

void CompareDisplay(vtkMRMLDisplayNode* e, vtkMRMLDisplayNode* a, Report& r)
{
  std::string what = Label(e);
  for (int i = 0; i < 3; ++i)
  {
    if (e->GetColor()[i] != a->GetColor()[i])
    {
      r.Differences.push_back(what + ": colour differs");
      break;
    }
  }
  if (e->GetOpacity() != a->GetOpacity() || e->GetVisibility() != a->GetVisibility())
  {
    r.Differences.push_back(what + ": opacity or visibility differs");
  }
}
} // namespace

Report CompareScenes(vtkMRMLScene* expected, vtkMRMLScene* actual, double tolerance)
{
  Report r;
  for (int i = 0; i < expected->GetNumberOfNodes(); ++i)
  {
    vtkMRMLNode* e = expected->GetNthNode(i);
    if (vtkMRMLStorageNode::SafeDownCast(e))
    {
      continue;
    }
    vtkMRMLNode* a = actual->GetNodeByID(e->GetID());
    if (!a)
    {
      r.Differences.push_back(Label(e) + ": missing");
      continue;
    }
    ++r.NodesCompared;
    std::string what = Label(e);
    if (std::string(e->GetClassName()) != a->GetClassName())
    {
      r.Differences.push_back(what + ": class differs (" + a->GetClassName() + ")");
      continue;
    }
    if (std::string(e->GetName() ? e->GetName() : "") != (a->GetName() ? a->GetName() : ""))
    {
      r.Differences.push_back(what + ": name differs");
    }
    for (const std::string& role : e->GetNodeReferenceRoles())
    {
      if (role == "storage")
      {
        continue;
      }
      for (int k = 0; k < e->GetNumberOfNodeReferences(role); ++k)
      {
        const char* ra = a->GetNodeReferenceID(role, k);
        if (!ra || std::string(ra) != e->GetNodeReferenceID(role, k))
        {
          r.Differences.push_back(what + ": reference '" + role + "' differs");
        }
      }
    }
    for (const std::string& key : e->GetAttributeNames())
    {
      const char* va = a->GetAttribute(key);
      if (!va || std::string(va) != e->GetAttribute(key))
      {
        r.Differences.push_back(what + ": attribute '" + key + "' differs");
      }
    }

    double centre[3] = { 0, 0, 0 };
    if (auto* me = vtkMRMLModelNode::SafeDownCast(e))
    {
      auto* ma = vtkMRMLModelNode::SafeDownCast(a);
      vtkPolyData* pe = me->GetPolyData();
      vtkPolyData* pa = ma->GetPolyData();
      ComparePoints(pe ? pe->GetPoints() : nullptr, pa ? pa->GetPoints() : nullptr, what, tolerance, r);
      if (pe && pa && pe->GetNumberOfCells() != pa->GetNumberOfCells())
      {
        r.Differences.push_back(what + ": cell counts differ");
      }
      if (pe && pe->GetNumberOfPoints() > 0)
      {
        pe->GetCenter(centre);
      }
    }
    else if (auto* ve = vtkMRMLScalarVolumeNode::SafeDownCast(e))
    {
      auto* va = vtkMRMLScalarVolumeNode::SafeDownCast(a);
      vtkNew<vtkMatrix4x4> me, ma;
      ve->GetIJKToRASMatrix(me);
      va->GetIJKToRASMatrix(ma);
      CompareImages(ve->GetImageData(), va->GetImageData(), me, ma, what, tolerance, r);
    }
    else if (auto* se = vtkMRMLSegmentationNode::SafeDownCast(e))
    {
      auto* sa = vtkMRMLSegmentationNode::SafeDownCast(a);
      vtkNew<vtkMatrix4x4> me, ma;
      se->GetIJKToRASMatrix(me);
      sa->GetIJKToRASMatrix(ma);
      CompareImages(se->GetLabelMap(), sa->GetLabelMap(), me, ma, what, tolerance, r);
      if (se->GetNumberOfSegments() != sa->GetNumberOfSegments())
      {
        r.Differences.push_back(what + ": segment counts differ");
      }
      for (int k = 0; k < std::min(se->GetNumberOfSegments(), sa->GetNumberOfSegments()); ++k)
      {
        const auto* s1 = se->GetNthSegment(k);
        const auto* s2 = sa->GetNthSegment(k);
        if (s1->Name != s2->Name || s1->LabelValue != s2->LabelValue || s1->ID != s2->ID ||
          std::abs(s1->Color[0] - s2->Color[0]) + std::abs(s1->Color[1] - s2->Color[1]) +
              std::abs(s1->Color[2] - s2->Color[2]) > 1e-6)
        {
          r.Differences.push_back(what + ": segment " + s1->ID + " differs");
        }
      }
    }
    else if (auto* ke = vtkMRMLMarkupsNode::SafeDownCast(e))
    {
      auto* ka = vtkMRMLMarkupsNode::SafeDownCast(a);
      if (ke->GetNumberOfControlPoints() != ka->GetNumberOfControlPoints())
      {
        r.Differences.push_back(what + ": control point counts differ");
      }
      else
      {
        double worst = 0;
        for (int k = 0; k < ke->GetNumberOfControlPoints(); ++k)
        {
          const auto* c1 = ke->GetNthControlPoint(k);
          const auto* c2 = ka->GetNthControlPoint(k);
          worst = std::max(worst, std::sqrt(vtkMath::Distance2BetweenPoints(c1->Position, c2->Position)));
          if (c1->Label != c2->Label || c1->PositionStatus != c2->PositionStatus || c1->ID != c2->ID)
          {
            r.Differences.push_back(what + ": control point " + std::to_string(k) + " label, ID or status differs");
          }
        }
        r.MaxCoordinateDifference = std::max(r.MaxCoordinateDifference, worst);
        if (!(worst <= tolerance))
        {
          r.Differences.push_back(what + ": control points differ by up to " + Str(worst) + " mm");
        }
      }
    }
    else if (auto* de = vtkMRMLDisplayNode::SafeDownCast(e))
    {
      CompareDisplay(de, vtkMRMLDisplayNode::SafeDownCast(a), r);
    }
    if (auto* te = vtkMRMLTransformableNode::SafeDownCast(e))
    {
      CompareWorldTransforms(te, vtkMRMLTransformableNode::SafeDownCast(a), centre, tolerance, r);
    }
  }
  for (int i = 0; i < actual->GetNumberOfNodes(); ++i)
  {
    vtkMRMLNode* a = actual->GetNthNode(i);
    if (!vtkMRMLStorageNode::SafeDownCast(a) && !expected->GetNodeByID(a->GetID()))
    {
      r.Differences.push_back(Label(a) + ": unexpected extra node");
    }
  }
  return r;
}
} // namespace mrmlcompare
