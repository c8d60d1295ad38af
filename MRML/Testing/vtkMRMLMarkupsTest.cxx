// Markups: the fiducial node's control points and events, world positions
// through the transform hierarchy, and Slicer's .mrk.json and .fcsv files
// (round trips, files in the exact form Slicer writes, refused broken files).
#include "MRMLTestUtilities.h"

#include "vtkMRMLDisplayNode.h"
#include "vtkMRMLLinearTransformNode.h"
#include "vtkMRMLMarkupsFiducialNode.h"
#include "vtkMRMLMarkupsFiducialStorageNode.h"
#include "vtkMRMLMarkupsJsonStorageNode.h"
#include "vtkMRMLScene.h"

#include <vtkCallbackCommand.h>
#include <vtkMath.h>
#include <vtkMatrix4x4.h>
#include <vtkNew.h>
#include <vtkPoints.h>
#include <vtkThinPlateSplineTransform.h>
#include <vtkTransform.h>

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <string>
#include <vector>

namespace
{
// Records (event, index) pairs; index -1 stands for "no index" (nullptr).
struct PointEventLog
{
  std::vector<std::pair<unsigned long, int>> Events;
  vtkNew<vtkCallbackCommand> Command;
  explicit PointEventLog(vtkObject* observed)
  {
    this->Command->SetClientData(this);
    this->Command->SetCallback([](vtkObject*, unsigned long event, void* clientData, void* callData) {
      auto* self = static_cast<PointEventLog*>(clientData);
      int index = -1;
      if (callData && event != vtkCommand::ModifiedEvent)
      {
        index = *static_cast<int*>(callData);
      }
      self->Events.emplace_back(event, index);
    });
    for (unsigned long e : { static_cast<unsigned long>(vtkCommand::ModifiedEvent),
           static_cast<unsigned long>(vtkMRMLMarkupsNode::PointAddedEvent),
           static_cast<unsigned long>(vtkMRMLMarkupsNode::PointRemovedEvent),
           static_cast<unsigned long>(vtkMRMLMarkupsNode::PointModifiedEvent),
           static_cast<unsigned long>(vtkMRMLMarkupsNode::PointPositionUndefinedEvent),
           static_cast<unsigned long>(vtkMRMLMarkupsNode::LockModifiedEvent) })
    {
      observed->AddObserver(e, this->Command);
    }
  }
  int Count(unsigned long event) const
  {
    int n = 0;
    for (const auto& e : this->Events)
    {
      n += e.first == event ? 1 : 0;
    }
    return n;
  }
  bool Has(unsigned long event, int index) const
  {
    for (const auto& e : this->Events)
    {
      if (e.first == event && e.second == index)
      {
        return true;
      }
    }
    return false;
  }
};

// VTK reports refused calls through vtkErrorMacro; tests that provoke them
// listen for the error instead of printing it.
struct ErrorCatcher
{
  int Count = 0;
  vtkNew<vtkCallbackCommand> Command;
  explicit ErrorCatcher(vtkObject* observed)
  {
    this->Command->SetClientData(this);
    this->Command->SetCallback(
      [](vtkObject*, unsigned long, void* clientData, void*) { ++static_cast<ErrorCatcher*>(clientData)->Count; });
    observed->AddObserver(vtkCommand::ErrorEvent, this->Command);
  }
};

void ExpectPosition(vtkMRMLMarkupsNode* node, int n, double x, double y, double z, double tolerance = 1e-6)
{
  double p[3];
  ASSERT_TRUE(node->GetNthControlPointPosition(n, p)) << "point " << n;
  EXPECT_NEAR(p[0], x, tolerance) << "point " << n;
  EXPECT_NEAR(p[1], y, tolerance) << "point " << n;
  EXPECT_NEAR(p[2], z, tolerance) << "point " << n;
}

// Three points with every property set, one of them not placed.
void FillSamplePoints(vtkMRMLMarkupsFiducialNode* node)
{
  double a[3] = { 12.5, -3.25, 40.125 };
  double b[3] = { -7.0, 8.5, -1.5 };
  double c[3] = { 0.1, 0.2, 0.3 };
  node->AddControlPoint(a, "upper pole");
  node->AddControlPoint(b, "hilum, \"anterior\"");
  node->AddControlPoint(c, "not yet");
  node->SetNthControlPointDescription(0, "adhesive fiducial 1");
  node->SetNthControlPointAssociatedNodeID(0, "vtkMRMLModelNode7");
  node->SetNthControlPointSelected(1, false);
  node->SetNthControlPointLocked(1, true);
  node->SetNthControlPointVisibility(2, false);
  // 30 degrees about an oblique axis for point 1.
  vtkNew<vtkTransform> rotation;
  rotation->RotateWXYZ(30, 1, 2, 2);
  double m[9];
  for (int r = 0; r < 3; ++r)
  {
    for (int col = 0; col < 3; ++col)
    {
      m[3 * r + col] = rotation->GetMatrix()->GetElement(r, col);
    }
  }
  node->SetNthControlPointOrientationMatrix(1, m);
  node->UnsetNthControlPointPosition(2);
}

void ExpectSamePoints(vtkMRMLMarkupsNode* expected, vtkMRMLMarkupsNode* actual, bool statusKept)
{
  ASSERT_EQ(actual->GetNumberOfControlPoints(), expected->GetNumberOfControlPoints());
  for (int i = 0; i < expected->GetNumberOfControlPoints(); ++i)
  {
    SCOPED_TRACE("point " + std::to_string(i));
    const auto* e = expected->GetNthControlPoint(i);
    const auto* a = actual->GetNthControlPoint(i);
    EXPECT_EQ(a->ID, e->ID);
    EXPECT_EQ(a->Label, e->Label);
    EXPECT_EQ(a->Description, e->Description);
    EXPECT_EQ(a->AssociatedNodeID, e->AssociatedNodeID);
    EXPECT_EQ(a->Selected, e->Selected);
    EXPECT_EQ(a->Locked, e->Locked);
    EXPECT_EQ(a->Visibility, e->Visibility);
    if (statusKept)
    {
      EXPECT_EQ(a->PositionStatus, e->PositionStatus);
    }
    if (!statusKept || e->PositionStatus == vtkMRMLMarkupsNode::PositionDefined)
    {
      for (int k = 0; k < 3; ++k)
      {
        EXPECT_NEAR(a->Position[k], e->Position[k], 1e-6);
      }
    }
    for (int k = 0; k < 9; ++k)
    {
      EXPECT_NEAR(a->OrientationMatrix[k], e->OrientationMatrix[k], 1e-9);
    }
  }
}
} // namespace

// --- the node ---

TEST(MarkupsFiducialNode, AddRemoveAndModifyFireSlicersEvents)
{
  vtkNew<vtkMRMLScene> scene;
  vtkNew<vtkMRMLMarkupsFiducialNode> node;
  node->SetName("F");
  scene->AddNode(node);
  PointEventLog log(node);

  double p0[3] = { 1, 2, 3 };
  double p1[3] = { 4, 5, 6 };
  EXPECT_EQ(node->AddControlPoint(p0), 0);
  EXPECT_EQ(node->AddControlPoint(p1, "target"), 1);
  EXPECT_EQ(node->GetNumberOfControlPoints(), 2);
  // Slicer's numbering: IDs "1", "2"; labels from "%N-%d".
  EXPECT_EQ(node->GetNthControlPointID(0), "1");
  EXPECT_EQ(node->GetNthControlPointID(1), "2");
  EXPECT_EQ(node->GetNthControlPointLabel(0), "F-1");
  EXPECT_EQ(node->GetNthControlPointLabel(1), "target");
  EXPECT_TRUE(log.Has(vtkMRMLMarkupsNode::PointAddedEvent, 0));
  EXPECT_TRUE(log.Has(vtkMRMLMarkupsNode::PointAddedEvent, 1));
  EXPECT_GE(log.Count(vtkCommand::ModifiedEvent), 2);
  EXPECT_EQ(node->GetNthControlPointPositionStatus(0), vtkMRMLMarkupsNode::PositionDefined);

  log.Events.clear();
  node->SetNthControlPointPosition(1, 7, 8, 9);
  EXPECT_TRUE(log.Has(vtkMRMLMarkupsNode::PointModifiedEvent, 1));
  EXPECT_EQ(log.Count(vtkCommand::ModifiedEvent), 1);
  ExpectPosition(node, 1, 7, 8, 9, 0);
  log.Events.clear();
  node->SetNthControlPointPosition(1, 7, 8, 9); // no change, no event
  EXPECT_TRUE(log.Events.empty());

  node->SetNthControlPointLabel(0, "upper pole");
  node->SetNthControlPointDescription(0, "first landmark");
  node->SetNthControlPointSelected(0, false);
  node->SetNthControlPointLocked(0, true);
  node->SetNthControlPointVisibility(0, false);
  EXPECT_EQ(log.Count(vtkMRMLMarkupsNode::PointModifiedEvent), 5);
  EXPECT_EQ(node->GetControlPointIndexByLabel("upper pole"), 0);
  EXPECT_EQ(node->GetControlPointIndexByLabel("nowhere"), -1);
  EXPECT_FALSE(node->GetNthControlPointSelected(0));
  EXPECT_TRUE(node->GetNthControlPointLocked(0));
  EXPECT_FALSE(node->GetNthControlPointVisibility(0));
  EXPECT_EQ(node->GetNthControlPointDescription(0), "first landmark");

  log.Events.clear();
  node->UnsetNthControlPointPosition(1);
  EXPECT_EQ(node->GetNthControlPointPositionStatus(1), vtkMRMLMarkupsNode::PositionUndefined);
  EXPECT_TRUE(log.Has(vtkMRMLMarkupsNode::PointPositionUndefinedEvent, 1));
  EXPECT_EQ(node->GetNumberOfDefinedControlPoints(), 1);
  node->SetNthControlPointPositionMissing(1);
  EXPECT_EQ(node->GetNthControlPointPositionStatus(1), vtkMRMLMarkupsNode::PositionMissing);

  log.Events.clear();
  node->RemoveNthControlPoint(0);
  EXPECT_TRUE(log.Has(vtkMRMLMarkupsNode::PointRemovedEvent, 0));
  EXPECT_GE(log.Count(vtkCommand::ModifiedEvent), 1);
  ASSERT_EQ(node->GetNumberOfControlPoints(), 1);
  EXPECT_EQ(node->GetNthControlPointLabel(0), "target");
  // Numbers are never reused, so IDs stay unique after a removal.
  EXPECT_EQ(node->AddControlPoint(p0), 1);
  EXPECT_EQ(node->GetNthControlPointID(1), "3");
  EXPECT_EQ(node->GetNthControlPointLabel(1), "F-3");

  log.Events.clear();
  node->SetLocked(true);
  EXPECT_TRUE(node->GetLocked());
  EXPECT_EQ(log.Count(vtkMRMLMarkupsNode::LockModifiedEvent), 1);

  log.Events.clear();
  node->RemoveAllControlPoints();
  EXPECT_EQ(node->GetNumberOfControlPoints(), 0);
  EXPECT_TRUE(log.Has(vtkMRMLMarkupsNode::PointRemovedEvent, -1));
}

TEST(MarkupsFiducialNode, RefusesNonFinitePositionsAndAFullList)
{
  vtkNew<vtkMRMLMarkupsFiducialNode> node;
  ErrorCatcher errors(node);
  double ok[3] = { 1, 2, 3 };
  double bad[3] = { 1, std::nan(""), 3 };
  double inf[3] = { HUGE_VAL, 0, 0 };
  EXPECT_EQ(node->AddControlPoint(bad), -1);
  EXPECT_EQ(node->AddControlPoint(inf), -1);
  EXPECT_EQ(node->GetNumberOfControlPoints(), 0);

  node->SetMaximumNumberOfControlPoints(2);
  EXPECT_EQ(node->AddControlPoint(ok), 0);
  EXPECT_EQ(node->AddControlPoint(ok), 1);
  EXPECT_EQ(node->AddControlPoint(ok), -1);
  EXPECT_EQ(node->GetNumberOfControlPoints(), 2);

  node->SetNthControlPointPosition(0, bad);
  ExpectPosition(node, 0, 1, 2, 3, 0);
  node->SetNthControlPointPosition(5, ok); // out of range
  EXPECT_EQ(errors.Count, 5);

  // A bulk replacement with two equal IDs changes nothing.
  std::vector<vtkMRMLMarkupsNode::ControlPoint> twins(2);
  twins[0].ID = twins[1].ID = "same";
  EXPECT_FALSE(node->SetControlPoints(twins));
  EXPECT_EQ(node->GetNthControlPointID(0), "1");

  node->SetMaximumNumberOfControlPoints(0);
  EXPECT_EQ(node->AddControlPoint(ok), 2);
}

TEST(MarkupsFiducialNode, LabelFormatExpandsNameAndNumberOnly)
{
  vtkNew<vtkMRMLMarkupsFiducialNode> node;
  node->SetName("Target");
  struct Case
  {
    const char* Format;
    int Number;
    const char* Expected;
  };
  const Case cases[] = {
    { "%N-%d", 4, "Target-4" },
    { "%N_%03d", 7, "Target_007" },
    { "P%d%%", 12, "P12%" },
    { "%s %x %n", 1, "%s %x %n" }, // never handed to printf
    { "", 3, "" },
  };
  for (const Case& c : cases)
  {
    SCOPED_TRACE(c.Format);
    node->SetControlPointLabelFormat(c.Format);
    EXPECT_EQ(node->GenerateControlPointLabel(c.Number), c.Expected);
  }
}

TEST(MarkupsFiducialNode, WorldPositionsFollowTheParentTransform)
{
  vtkNew<vtkMRMLScene> scene;
  vtkNew<vtkMRMLLinearTransformNode> modelToRas;
  vtkNew<vtkTransform> t;
  t->Translate(10, 0, 0);
  t->RotateZ(90);
  modelToRas->SetMatrixTransformToParent(t->GetMatrix());
  scene->AddNode(modelToRas);
  vtkNew<vtkMRMLMarkupsFiducialNode> node;
  scene->AddNode(node);
  double p[3] = { 1, 2, 3 };
  node->AddControlPoint(p);
  ASSERT_TRUE(node->SetAndObserveTransformNodeID(modelToRas->GetID()));

  // Local (1,2,3) -> rotated (-2,1,3) -> translated (8,1,3).
  double w[3];
  ASSERT_TRUE(node->GetNthControlPointPositionWorld(0, w));
  EXPECT_NEAR(w[0], 8, 1e-12);
  EXPECT_NEAR(w[1], 1, 1e-12);
  EXPECT_NEAR(w[2], 3, 1e-12);
  ExpectPosition(node, 0, 1, 2, 3, 0); // local coordinates are untouched

  // Setting a world position stores the local one.
  double target[3] = { 10, 5, -1 };
  node->SetNthControlPointPositionWorld(0, target);
  ExpectPosition(node, 0, 5, 0, -1, 1e-12);

  // The world position follows a change of the transform.
  vtkNew<vtkMatrix4x4> shifted;
  shifted->DeepCopy(t->GetMatrix());
  shifted->SetElement(2, 3, 100);
  modelToRas->SetMatrixTransformToParent(shifted);
  ASSERT_TRUE(node->GetNthControlPointPositionWorld(0, w));
  EXPECT_NEAR(w[2], 99, 1e-12);

  // Hardening moves the points to world and keeps the world position.
  ASSERT_TRUE(node->HardenTransform());
  EXPECT_EQ(node->GetParentTransformNode(), nullptr);
  ExpectPosition(node, 0, 10, 5, 99, 1e-12);
  // The point's x axis turned with the 90 degree rotation: it now points along y.
  double m[9];
  node->GetNthControlPointOrientationMatrix(0, m);
  EXPECT_NEAR(m[0], 0, 1e-12);
  EXPECT_NEAR(m[3], 1, 1e-12);
  EXPECT_NEAR(m[6], 0, 1e-12);
}

TEST(MarkupsFiducialNode, AppliesNonLinearTransformsToPositions)
{
  vtkNew<vtkPoints> source;
  vtkNew<vtkPoints> target;
  const double s[6][3] = { { 0, 0, 0 }, { 50, 0, 0 }, { 0, 50, 0 }, { 0, 0, 50 }, { 50, 50, 50 }, { 25, 25, 0 } };
  for (const auto& q : s)
  {
    source->InsertNextPoint(q);
    // A smooth bulge towards +z in the middle of the volume.
    target->InsertNextPoint(q[0], q[1], q[2] + (q[0] == 25 ? 4.0 : 0.0));
  }
  vtkNew<vtkThinPlateSplineTransform> warp;
  warp->SetSourceLandmarks(source);
  warp->SetTargetLandmarks(target);
  warp->SetBasisToR();

  vtkNew<vtkMRMLMarkupsFiducialNode> node;
  EXPECT_TRUE(node->CanApplyNonLinearTransforms());
  const double points[3][3] = { { 25, 25, 0 }, { 10, 20, 30 }, { 40, 5, 12 } };
  for (const auto& q : points)
  {
    node->AddControlPoint(q);
  }
  node->ApplyTransform(warp);
  for (int i = 0; i < 3; ++i)
  {
    double expected[3];
    warp->TransformPoint(points[i], expected);
    SCOPED_TRACE(i);
    ExpectPosition(node, i, expected[0], expected[1], expected[2], 1e-9);
    // Orientations stay rotations (orthonormal, determinant 1).
    double m[9];
    node->GetNthControlPointOrientationMatrix(i, m);
    double a[3][3] = { { m[0], m[1], m[2] }, { m[3], m[4], m[5] }, { m[6], m[7], m[8] } };
    EXPECT_NEAR(vtkMath::Determinant3x3(a), 1.0, 1e-9);
  }
  ExpectPosition(node, 0, 25, 25, 4, 1e-6); // the landmark itself lands on its target
}

TEST(MarkupsFiducialNode, CopyIsDeep)
{
  vtkNew<vtkMRMLMarkupsFiducialNode> a;
  a->SetName("F");
  FillSamplePoints(a);
  a->SetLocked(true);
  vtkNew<vtkMRMLMarkupsFiducialNode> b;
  b->Copy(a);
  ExpectSamePoints(a, b, true);
  EXPECT_TRUE(b->GetLocked());
  a->SetNthControlPointPosition(0, 0, 0, 0);
  ExpectPosition(b, 0, 12.5, -3.25, 40.125, 0);
}

// --- .mrk.json ---

TEST(MarkupsJson, RoundTripsInLpsAndRas)
{
  for (int system : { vtkMRMLMarkupsStorageNode::CoordinateSystemLPS, vtkMRMLMarkupsStorageNode::CoordinateSystemRAS })
  {
    SCOPED_TRACE(vtkMRMLMarkupsStorageNode::GetCoordinateSystemAsString(system));
    mrmltest::TemporaryDirectory dir;
    vtkNew<vtkMRMLMarkupsFiducialNode> node;
    node->SetName("F");
    FillSamplePoints(node);
    node->SetLocked(true);
    node->SetControlPointLabelFormat("L%02d");
    vtkNew<vtkMRMLMarkupsJsonStorageNode> storage;
    storage->SetCoordinateSystem(system);
    storage->SetFileName(dir.File("points.mrk.json"));
    ASSERT_TRUE(storage->WriteData(node)) << storage->GetErrorMessage();

    std::string text = mrmltest::ReadFile(dir.File("points.mrk.json"));
    bool lps = system == vtkMRMLMarkupsStorageNode::CoordinateSystemLPS;
    EXPECT_NE(text.find(lps ? "\"coordinateSystem\": \"LPS\"" : "\"coordinateSystem\": \"RAS\""), std::string::npos);
    EXPECT_NE(text.find(lps ? "-12.5" : "12.5"), std::string::npos);
    EXPECT_NE(text.find("markups-schema-v1.0.3.json#"), std::string::npos);

    vtkNew<vtkMRMLMarkupsFiducialNode> read;
    vtkNew<vtkMRMLMarkupsJsonStorageNode> reader;
    reader->SetCoordinateSystem(lps ? vtkMRMLMarkupsStorageNode::CoordinateSystemRAS
                                    : vtkMRMLMarkupsStorageNode::CoordinateSystemLPS);
    reader->SetFileName(dir.File("points.mrk.json"));
    ASSERT_TRUE(reader->ReadData(read)) << reader->GetErrorMessage();
    ExpectSamePoints(node, read, true);
    EXPECT_EQ(read->GetNthControlPointPositionStatus(2), vtkMRMLMarkupsNode::PositionUndefined);
    EXPECT_TRUE(read->GetLocked());
    EXPECT_EQ(read->GetControlPointLabelFormat(), "L%02d");
    EXPECT_EQ(read->GetLastUsedControlPointNumber(), 3);
    // The reader takes the file's convention, so saving again keeps it.
    EXPECT_EQ(reader->GetCoordinateSystem(), system);
  }
}

TEST(MarkupsJson, ReadsTheFileSlicer5Writes)
{
  // Saved by Slicer 5.2 (LPS): point (1, 2, 3) is RAS (-1, -2, 3).
  const char* slicerFile = R"({
    "@schema": "https://raw.githubusercontent.com/slicer/slicer/master/Modules/Loadable/Markups/Resources/Schema/markups-schema-v1.0.3.json#",
    "markups": [
        {
            "type": "Fiducial",
            "coordinateSystem": "LPS",
            "coordinateUnits": "mm",
            "locked": false,
            "fixedNumberOfControlPoints": false,
            "labelFormat": "%N-%d",
            "lastUsedControlPointNumber": 2,
            "controlPoints": [
                {
                    "id": "1",
                    "label": "F-1",
                    "description": "",
                    "associatedNodeID": "vtkMRMLModelNode4",
                    "position": [1.0, 2.0, 3.0],
                    "orientation": [-1.0, -0.0, -0.0, -0.0, -1.0, -0.0, 0.0, 0.0, 1.0],
                    "selected": true,
                    "locked": false,
                    "visibility": true,
                    "positionStatus": "defined"
                },
                {
                    "id": "2",
                    "label": "F-2",
                    "description": "lower pole",
                    "associatedNodeID": "",
                    "position": [-10.5, 20.25, -30.125],
                    "orientation": [-1.0, -0.0, -0.0, -0.0, -1.0, -0.0, 0.0, 0.0, 1.0],
                    "selected": false,
                    "locked": true,
                    "visibility": false,
                    "positionStatus": "defined"
                }
            ],
            "measurements": [],
            "display": {
                "visibility": true,
                "opacity": 0.75,
                "color": [0.4, 1.0, 1.0],
                "selectedColor": [1.0, 0.5000076295109484, 0.5000076295109484],
                "activeColor": [0.4, 1.0, 0.0],
                "propertiesLabelVisibility": false,
                "pointLabelsVisibility": true,
                "textScale": 3.5,
                "glyphType": "Sphere3D",
                "glyphScale": 2.0,
                "glyphSize": 5.0,
                "useGlyphScale": true,
                "sliceProjection": false,
                "sliceProjectionUseFiducialColor": true,
                "sliceProjectionOutlinedBehindSlicePlane": false,
                "sliceProjectionColor": [1.0, 1.0, 1.0],
                "sliceProjectionOpacity": 0.6,
                "lineThickness": 0.2,
                "lineColorFadingStart": 1.0,
                "lineColorFadingEnd": 10.0,
                "lineColorFadingSaturation": 1.0,
                "lineColorFadingHueOffset": 0.0,
                "handlesInteractive": false,
                "snapMode": "toVisibleSurface"
            }
        }
    ]
}
)";
  mrmltest::TemporaryDirectory dir;
  mrmltest::WriteFile(dir.File("F.mrk.json"), slicerFile);
  vtkNew<vtkMRMLScene> scene;
  vtkNew<vtkMRMLMarkupsFiducialNode> node;
  scene->AddNode(node);
  node->CreateDefaultDisplayNodes();
  ASSERT_NE(node->GetMarkupsDisplayNode(), nullptr);
  vtkNew<vtkMRMLMarkupsJsonStorageNode> storage;
  storage->SetFileName(dir.File("F.mrk.json"));
  ASSERT_TRUE(storage->ReadData(node)) << storage->GetErrorMessage();

  ASSERT_EQ(node->GetNumberOfControlPoints(), 2);
  ExpectPosition(node, 0, -1, -2, 3, 0);
  ExpectPosition(node, 1, 10.5, -20.25, -30.125, 0);
  double m[9];
  node->GetNthControlPointOrientationMatrix(0, m);
  const double identity[9] = { 1, 0, 0, 0, 1, 0, 0, 0, 1 };
  for (int k = 0; k < 9; ++k)
  {
    EXPECT_EQ(m[k], identity[k]) << k;
  }
  EXPECT_EQ(node->GetNthControlPointAssociatedNodeID(0), "vtkMRMLModelNode4");
  EXPECT_EQ(node->GetNthControlPointDescription(1), "lower pole");
  EXPECT_FALSE(node->GetNthControlPointSelected(1));
  EXPECT_TRUE(node->GetNthControlPointLocked(1));
  EXPECT_FALSE(node->GetNthControlPointVisibility(1));
  EXPECT_EQ(node->GetLastUsedControlPointNumber(), 2);
  EXPECT_EQ(storage->GetCoordinateSystem(), vtkMRMLMarkupsStorageNode::CoordinateSystemLPS);

  vtkMRMLMarkupsDisplayNode* display = node->GetMarkupsDisplayNode();
  EXPECT_DOUBLE_EQ(display->GetOpacity(), 0.75);
  EXPECT_DOUBLE_EQ(display->GetColor()[0], 0.4);
  EXPECT_DOUBLE_EQ(display->GetSelectedColor()[1], 0.5000076295109484);
  EXPECT_DOUBLE_EQ(display->GetGlyphScale(), 2.0);
  EXPECT_DOUBLE_EQ(display->GetTextScale(), 3.5);

  // A new point continues Slicer's numbering.
  double p[3] = { 0, 0, 0 };
  node->SetName("F");
  node->AddControlPoint(p);
  EXPECT_EQ(node->GetNthControlPointID(2), "3");
  EXPECT_EQ(node->GetNthControlPointLabel(2), "F-3");
}

TEST(MarkupsJson, ReadsRasFilesUnplacedAndMissingPoints)
{
  const char* file = R"({"@schema": "https://raw.githubusercontent.com/slicer/slicer/main/Modules/Loadable/Markups/Resources/Schema/markups-schema-v1.0.0.json#",
 "markups": [{"type": "Fiducial", "coordinateSystem": "RAS",
   "coordinateUnits": ["mm", "UCUM", "millimeter"],
   "controlPoints": [
     {"id": "a", "label": "placed", "position": [1, 2, 3]},
     {"id": "b", "label": "to place", "position": "", "positionStatus": "undefined"},
     {"id": "c", "label": "covered by cloth", "positionStatus": "missing"},
     {"label": "no id", "position": [4, 5, 6], "positionStatus": "preview"}]}]})";
  mrmltest::TemporaryDirectory dir;
  mrmltest::WriteFile(dir.File("ras.json"), file);
  vtkNew<vtkMRMLMarkupsFiducialNode> node;
  vtkNew<vtkMRMLMarkupsJsonStorageNode> storage;
  storage->SetFileName(dir.File("ras.json"));
  ASSERT_TRUE(storage->ReadData(node)) << storage->GetErrorMessage();
  ASSERT_EQ(node->GetNumberOfControlPoints(), 4);
  ExpectPosition(node, 0, 1, 2, 3, 0); // RAS: no sign change
  EXPECT_EQ(node->GetNthControlPointPositionStatus(0), vtkMRMLMarkupsNode::PositionDefined);
  EXPECT_EQ(node->GetNthControlPointPositionStatus(1), vtkMRMLMarkupsNode::PositionUndefined);
  EXPECT_EQ(node->GetNthControlPointPositionStatus(2), vtkMRMLMarkupsNode::PositionMissing);
  EXPECT_EQ(node->GetNthControlPointPositionStatus(3), vtkMRMLMarkupsNode::PositionPreview);
  EXPECT_FALSE(node->GetNthControlPointID(3).empty());
  EXPECT_EQ(node->GetNumberOfDefinedControlPoints(), 1);
  EXPECT_EQ(node->GetContentSummary(), "4 control points (1 defined)");
  EXPECT_EQ(storage->GetCoordinateSystem(), vtkMRMLMarkupsStorageNode::CoordinateSystemRAS);
}

// A table of broken files: each is refused with a message naming the problem,
// and the node keeps its two points.
TEST(MarkupsJson, BrokenFilesAreRefusedAndTheNodeIsUnchanged)
{
  const std::string schema =
    "\"@schema\": \"https://raw.githubusercontent.com/slicer/slicer/master/Modules/Loadable/Markups/Resources/Schema/"
    "markups-schema-v1.0.3.json#\"";
  auto markup = [&](const std::string& body) { return "{" + schema + ", \"markups\": [{" + body + "}]}"; };
  auto points = [&](const std::string& cps) {
    return markup("\"type\": \"Fiducial\", \"coordinateSystem\": \"LPS\", \"controlPoints\": [" + cps + "]");
  };
  struct Case
  {
    const char* Name;
    std::string Content;
    const char* Phrase;
  };
  const std::string deep = std::string(200, '[') + std::string(200, ']');
  const std::vector<Case> cases = {
    { "invalid JSON", "{" + schema + ", \"markups\": [ {\"type\": \"Fiducial\",\n \"controlPoints\": [ }", "invalid JSON" },
    { "error position", "{\n\"@schema\": \"x\",\n  oops }", "line 3, column" },
    { "empty file", "", "invalid JSON" },
    { "NaN literal", points("{\"position\": [NaN, 0, 0]}"), "invalid JSON" },
    { "number too large", points("{\"position\": [1e999, 0, 0]}"), "number overflow parsing '1e999'" },
    { "not an object", "[1, 2, 3]", "top level is not a JSON object" },
    { "no schema", "{\"markups\": []}", "no \"@schema\"" },
    { "foreign schema", "{\"@schema\": \"https://example.org/other-schema-v2.json\", \"markups\": []}",
      "expected markups-schema-v1.x.y.json" },
    { "no markups", "{" + schema + "}", "no \"markups\" array" },
    { "empty markups", "{" + schema + ", \"markups\": []}", "no \"markups\" array" },
    { "no type", markup("\"controlPoints\": []"), "has no \"type\"" },
    { "line markup", markup("\"type\": \"Line\", \"controlPoints\": []"), "markups type 'Line'" },
    { "missing controlPoints", markup("\"type\": \"Fiducial\""), "\"controlPoints\" is missing or not an array" },
    { "controlPoints not array", markup("\"type\": \"Fiducial\", \"controlPoints\": {}"),
      "\"controlPoints\" is missing or not an array" },
    { "two coordinates", points("{\"position\": [1, 2]}"), "control point 1: position must be 3 finite numbers" },
    { "text coordinate", points("{\"position\": [1, 2, 3]}, {\"position\": [1, \"2\", 3]}"),
      "control point 2: position must be 3 finite numbers" },
    { "defined without position", points("{\"id\": \"1\"}"), "the position is missing" },
    { "duplicate ids", points("{\"id\": \"7\", \"position\": [1, 2, 3]}, {\"id\": \"7\", \"position\": [4, 5, 6]}"),
      "id '7' is used twice" },
    { "unknown status", points("{\"position\": [1, 2, 3], \"positionStatus\": \"sometimes\"}"),
      "unknown positionStatus 'sometimes'" },
    { "short orientation", points("{\"position\": [1, 2, 3], \"orientation\": [1, 0, 0, 0, 1, 0, 0, 0]}"),
      "orientation must be 9 finite numbers" },
    { "label not a string", points("{\"position\": [1, 2, 3], \"label\": 5}"), "\"label\" must be a string" },
    { "selected not a bool", points("{\"position\": [1, 2, 3], \"selected\": \"yes\"}"),
      "\"selected\" must be true or false" },
    { "IJK", markup("\"type\": \"Fiducial\", \"coordinateSystem\": \"IJK\", \"controlPoints\": []"),
      "coordinateSystem 'IJK'" },
    { "micrometres", markup("\"type\": \"Fiducial\", \"coordinateUnits\": \"um\", \"controlPoints\": []"),
      "coordinateUnits 'um'" },
    { "colour out of range",
      markup("\"type\": \"Fiducial\", \"controlPoints\": [], \"display\": {\"color\": [2, 0, 0]}"),
      "display: \"color\" must be 3 numbers in [0, 1]" },
    { "deep nesting", "{" + schema + ", \"markups\": " + deep + "}", "nested deeper" },
  };
  mrmltest::TemporaryDirectory dir;
  vtkNew<vtkMRMLScene> scene;
  vtkNew<vtkMRMLMarkupsFiducialNode> node;
  scene->AddNode(node);
  node->CreateDefaultDisplayNodes();
  node->GetMarkupsDisplayNode()->SetColor(0.1, 0.2, 0.3);
  double a[3] = { 1, 2, 3 };
  double b[3] = { 4, 5, 6 };
  node->AddControlPoint(a, "keep-1");
  node->AddControlPoint(b, "keep-2");
  for (const Case& c : cases)
  {
    SCOPED_TRACE(c.Name);
    std::string file = dir.File("broken.mrk.json");
    mrmltest::WriteFile(file, c.Content);
    vtkNew<vtkMRMLMarkupsJsonStorageNode> storage;
    storage->SetFileName(file);
    EXPECT_FALSE(storage->ReadData(node));
    EXPECT_NE(storage->GetErrorMessage().find("broken.mrk.json"), std::string::npos) << storage->GetErrorMessage();
    EXPECT_NE(storage->GetErrorMessage().find(c.Phrase), std::string::npos) << storage->GetErrorMessage();
    ASSERT_EQ(node->GetNumberOfControlPoints(), 2);
    EXPECT_EQ(node->GetNthControlPointLabel(0), "keep-1");
    ExpectPosition(node, 1, 4, 5, 6, 0);
    EXPECT_DOUBLE_EQ(node->GetMarkupsDisplayNode()->GetColor()[0], 0.1);
  }
  vtkNew<vtkMRMLMarkupsJsonStorageNode> missing;
  missing->SetFileName(dir.File("nowhere.mrk.json"));
  EXPECT_FALSE(missing->ReadData(node));
  EXPECT_NE(missing->GetErrorMessage().find("does not exist"), std::string::npos) << missing->GetErrorMessage();
  EXPECT_EQ(node->GetNumberOfControlPoints(), 2);
}

TEST(MarkupsJson, ManyPointsAreFine)
{
  mrmltest::TemporaryDirectory dir;
  vtkNew<vtkMRMLMarkupsFiducialNode> node;
  std::vector<vtkMRMLMarkupsNode::ControlPoint> many(20000);
  for (size_t i = 0; i < many.size(); ++i)
  {
    many[i].Position[0] = 0.5 * static_cast<double>(i);
    many[i].Position[2] = -1.0 / (1.0 + static_cast<double>(i));
  }
  ASSERT_TRUE(node->SetControlPoints(many));
  vtkNew<vtkMRMLMarkupsJsonStorageNode> storage;
  storage->SetFileName(dir.File("surface-trace.mrk.json"));
  ASSERT_TRUE(storage->WriteData(node)) << storage->GetErrorMessage();
  vtkNew<vtkMRMLMarkupsFiducialNode> read;
  ASSERT_TRUE(storage->ReadData(read)) << storage->GetErrorMessage();
  ASSERT_EQ(read->GetNumberOfControlPoints(), 20000);
  ExpectPosition(read, 19999, 0.5 * 19999, 0, -1.0 / 20000.0, 0);
}

// --- .fcsv ---

TEST(MarkupsFcsv, RoundTripsInLpsAndRas)
{
  for (int system : { vtkMRMLMarkupsStorageNode::CoordinateSystemLPS, vtkMRMLMarkupsStorageNode::CoordinateSystemRAS })
  {
    SCOPED_TRACE(vtkMRMLMarkupsStorageNode::GetCoordinateSystemAsString(system));
    mrmltest::TemporaryDirectory dir;
    vtkNew<vtkMRMLMarkupsFiducialNode> node;
    node->SetName("F");
    FillSamplePoints(node);
    node->SetNthControlPointPosition(2, 0.1, 0.2, 0.3); // .fcsv has no status column
    node->SetNthControlPointDescription(2, "line\nbreak");
    vtkNew<vtkMRMLMarkupsFiducialStorageNode> storage;
    storage->SetCoordinateSystem(system);
    storage->SetFileName(dir.File("points.fcsv"));
    ASSERT_TRUE(storage->WriteData(node)) << storage->GetErrorMessage();

    std::string text = mrmltest::ReadFile(dir.File("points.fcsv"));
    bool lps = system == vtkMRMLMarkupsStorageNode::CoordinateSystemLPS;
    EXPECT_EQ(text.rfind("# Markups fiducial file version = 4.11\n", 0), 0u) << text;
    EXPECT_NE(text.find(lps ? "# CoordinateSystem = LPS\n" : "# CoordinateSystem = RAS\n"), std::string::npos);
    EXPECT_NE(text.find("# columns = id,x,y,z,ow,ox,oy,oz,vis,sel,lock,label,desc,associatedNodeID\n"), std::string::npos);
    EXPECT_NE(text.find(lps ? "1,-12.5,3.25,40.125," : "1,12.5,-3.25,40.125,"), std::string::npos) << text;
    EXPECT_NE(text.find("\"hilum, \"\"anterior\"\"\""), std::string::npos) << text;

    vtkNew<vtkMRMLMarkupsFiducialNode> read;
    vtkNew<vtkMRMLMarkupsFiducialStorageNode> reader;
    reader->SetFileName(dir.File("points.fcsv"));
    ASSERT_TRUE(reader->ReadData(read)) << reader->GetErrorMessage();
    node->SetNthControlPointDescription(2, "line break"); // written as a space
    ExpectSamePoints(node, read, false);
    EXPECT_EQ(reader->GetCoordinateSystem(), system);
  }
}

TEST(MarkupsFcsv, ReadsTheFilesSlicerVersionsWrote)
{
  struct Case
  {
    const char* Name;
    const char* Content;
    int Points;
    double First[3]; // RAS
    const char* FirstLabel;
    double Second[3];
    const char* SecondLabel;
    bool SecondVisible;
    bool SecondLocked;
  };
  const Case cases[] = {
    { "Slicer 5 (LPS, quoted fields)",
      "# Markups fiducial file version = 5.2\n"
      "# CoordinateSystem = LPS\n"
      "# columns = id,x,y,z,ow,ox,oy,oz,vis,sel,lock,label,desc,associatedNodeID\n"
      "1,1,2,3,0,0,0,1,1,1,0,F-1,,vtkMRMLModelNode4\n"
      "2,-10.5,20.25,-30.125,0,0,0,1,1,0,1,\"kidney, upper pole\",\"a \"\"quoted\"\" note\",\n",
      2, { -1, -2, 3 }, "F-1", { 10.5, -20.25, -30.125 }, "kidney, upper pole", true, true },
    { "Slicer 4.4 (RAS as 0, old IDs)",
      "# Markups fiducial file version = 4.4\n"
      "# CoordinateSystem = 0\n"
      "# columns = id,x,y,z,ow,ox,oy,oz,vis,sel,lock,label,desc,associatedNodeID\n"
      "vtkMRMLMarkupsFiducialNode_0,12.5,-3.25,40,0,0,0,1,1,1,0,F-1,,vtkMRMLScalarVolumeNode1\n"
      "vtkMRMLMarkupsFiducialNode_1,-7,8.5,-1.5,0,0,0,1,0,1,1,F-2,lower pole,\n",
      2, { 12.5, -3.25, 40 }, "F-1", { -7, 8.5, -1.5 }, "F-2", false, true },
    { "Slicer 4.10 (LPS as 1, CRLF)",
      "# Markups fiducial file version = 4.10\r\n"
      "# CoordinateSystem = 1\r\n"
      "# columns = id,x,y,z,ow,ox,oy,oz,vis,sel,lock,label,desc,associatedNodeID\r\n"
      "vtkMRMLMarkupsFiducialNode_0,1,2,3,0,0,0,1,1,1,0,A,,\r\n"
      "vtkMRMLMarkupsFiducialNode_1,4,5,6,0,0,0,1,1,1,0,B,,\r\n",
      2, { -1, -2, 3 }, "A", { -4, -5, 6 }, "B", true, false },
    { "extra trailing columns",
      "# Markups fiducial file version = 4.11\n"
      "# CoordinateSystem = LPS\n"
      "# columns = id,x,y,z,ow,ox,oy,oz,vis,sel,lock,label,desc,associatedNodeID,tre,pedal\n"
      "1,5,6,7,0,0,0,1,1,1,0,P-1,,,0.82,down\n"
      "2,8,9,10,0,0,0,1,1,1,0,P-2,,vtkMRMLModelNode1,1.5,up,and,more\n",
      2, { -5, -6, 7 }, "P-1", { -8, -9, 10 }, "P-2", true, false },
    { "4.10 without a CoordinateSystem line is RAS",
      "# Markups fiducial file version = 4.10\n"
      "1,1,2,3\n"
      "2,4,5,6\n",
      2, { 1, 2, 3 }, "", { 4, 5, 6 }, "", true, false },
    { "5.0 without a CoordinateSystem line is LPS",
      "# Markups fiducial file version = 5.0\n"
      "# a comment\n"
      "\n"
      "1,1,2,3\n"
      "2,4,5,6\n",
      2, { -1, -2, 3 }, "", { -4, -5, 6 }, "", true, false },
  };
  mrmltest::TemporaryDirectory dir;
  for (const Case& c : cases)
  {
    SCOPED_TRACE(c.Name);
    mrmltest::WriteFile(dir.File("slicer.fcsv"), c.Content);
    vtkNew<vtkMRMLMarkupsFiducialNode> node;
    vtkNew<vtkMRMLMarkupsFiducialStorageNode> storage;
    storage->SetFileName(dir.File("slicer.fcsv"));
    ASSERT_TRUE(storage->ReadData(node)) << storage->GetErrorMessage();
    ASSERT_EQ(node->GetNumberOfControlPoints(), c.Points);
    ExpectPosition(node, 0, c.First[0], c.First[1], c.First[2], 0);
    ExpectPosition(node, 1, c.Second[0], c.Second[1], c.Second[2], 0);
    EXPECT_EQ(node->GetNthControlPointLabel(0), c.FirstLabel);
    EXPECT_EQ(node->GetNthControlPointLabel(1), c.SecondLabel);
    EXPECT_EQ(node->GetNthControlPointVisibility(1), c.SecondVisible);
    EXPECT_EQ(node->GetNthControlPointLocked(1), c.SecondLocked);
    EXPECT_EQ(node->GetNumberOfDefinedControlPoints(), c.Points);
  }
  // Details of the Slicer 5 file.
  mrmltest::WriteFile(dir.File("slicer.fcsv"), cases[0].Content);
  vtkNew<vtkMRMLMarkupsFiducialNode> node;
  vtkNew<vtkMRMLMarkupsFiducialStorageNode> storage;
  storage->SetFileName(dir.File("slicer.fcsv"));
  ASSERT_TRUE(storage->ReadData(node));
  EXPECT_EQ(node->GetNthControlPointDescription(1), "a \"quoted\" note");
  EXPECT_EQ(node->GetNthControlPointAssociatedNodeID(0), "vtkMRMLModelNode4");
  EXPECT_FALSE(node->GetNthControlPointSelected(1));
  EXPECT_EQ(node->GetNthControlPointID(1), "2");
}

TEST(MarkupsFcsv, OrientationIsAngleAxisInDegrees)
{
  mrmltest::TemporaryDirectory dir;
  mrmltest::WriteFile(dir.File("o.fcsv"), "# Markups fiducial file version = 4.11\n# CoordinateSystem = RAS\n"
                                          "1,0,0,0,90,0,0,1,1,1,0,turned,,\n2,0,0,0,0,0,0,1,1,1,0,straight,,\n");
  vtkNew<vtkMRMLMarkupsFiducialNode> node;
  vtkNew<vtkMRMLMarkupsFiducialStorageNode> storage;
  storage->SetFileName(dir.File("o.fcsv"));
  ASSERT_TRUE(storage->ReadData(node)) << storage->GetErrorMessage();
  double m[9];
  node->GetNthControlPointOrientationMatrix(0, m);
  const double rotZ90[9] = { 0, -1, 0, 1, 0, 0, 0, 0, 1 };
  for (int k = 0; k < 9; ++k)
  {
    EXPECT_NEAR(m[k], rotZ90[k], 1e-12) << k;
  }
  double wxyz[4];
  vtkMRMLMarkupsFiducialStorageNode::OrientationMatrixToWXYZ(m, wxyz);
  EXPECT_NEAR(wxyz[0], 90, 1e-9);
  EXPECT_NEAR(wxyz[3], 1, 1e-12);
  node->GetNthControlPointOrientationMatrix(1, m);
  vtkMRMLMarkupsFiducialStorageNode::OrientationMatrixToWXYZ(m, wxyz);
  EXPECT_EQ(wxyz[0], 0); // Slicer writes the identity as 0,0,0,1
  EXPECT_EQ(wxyz[3], 1);
}

TEST(MarkupsFcsv, BrokenFilesAreRefusedAndTheNodeIsUnchanged)
{
  const std::string header = "# Markups fiducial file version = 4.11\n# CoordinateSystem = LPS\n"
                             "# columns = id,x,y,z,ow,ox,oy,oz,vis,sel,lock,label,desc,associatedNodeID\n";
  struct Case
  {
    const char* Name;
    std::string Content;
    const char* Phrase;
  };
  const std::vector<Case> cases = {
    { "too few columns", header + "1,1,2,3,0,0,0,1,1,1,0,a,,\n2,1,2\n", "line 5: expected at least 4 fields" },
    { "text coordinate", header + "1,abc,2,3\n", "line 4: x is not a number ('abc')" },
    { "NaN", header + "1,1,nan,3\n", "line 4: y is not finite" },
    { "overflow", header + "1,1,2,1e999\n", "line 4: z is not finite" },
    { "empty coordinate", header + "1,1,,3\n", "line 4: y is empty" },
    { "bad flag", header + "1,1,2,3,0,0,0,1,yes,1,0,a,,\n", "line 4: vis must be an integer ('yes')" },
    { "bad orientation", header + "1,1,2,3,zero,0,0,1\n", "line 4: ow is not a number" },
    { "duplicate id", header + "7,1,2,3\n7,4,5,6\n", "line 5: id '7' is used twice" },
    { "IJK", "# Markups fiducial file version = 4.6\n# CoordinateSystem = 2\n1,1,2,3\n",
      "line 2: CoordinateSystem IJK" },
    { "unknown system", "# Markups fiducial file version = 5.0\n# CoordinateSystem = XYZ\n",
      "line 2: unknown CoordinateSystem 'XYZ'" },
    { "Slicer 3 file", "F1,1,2,3,1,1\n", "line 1: a control point before the '# Markups fiducial file version' line" },
    { "empty file", "", "no '# Markups fiducial file version' line" },
    { "bad version", "# Markups fiducial file version = latest\n", "line 1: unreadable file version 'latest'" },
  };
  mrmltest::TemporaryDirectory dir;
  vtkNew<vtkMRMLMarkupsFiducialNode> node;
  double a[3] = { 1, 2, 3 };
  double b[3] = { 4, 5, 6 };
  node->AddControlPoint(a, "keep-1");
  node->AddControlPoint(b, "keep-2");
  for (const Case& c : cases)
  {
    SCOPED_TRACE(c.Name);
    std::string file = dir.File("broken.fcsv");
    mrmltest::WriteFile(file, c.Content);
    vtkNew<vtkMRMLMarkupsFiducialStorageNode> storage;
    storage->SetFileName(file);
    EXPECT_FALSE(storage->ReadData(node));
    EXPECT_NE(storage->GetErrorMessage().find("broken.fcsv"), std::string::npos) << storage->GetErrorMessage();
    EXPECT_NE(storage->GetErrorMessage().find(c.Phrase), std::string::npos) << storage->GetErrorMessage();
    ASSERT_EQ(node->GetNumberOfControlPoints(), 2);
    EXPECT_EQ(node->GetNthControlPointLabel(0), "keep-1");
    ExpectPosition(node, 1, 4, 5, 6, 0);
  }
}

// --- in a scene ---

TEST(MarkupsScene, FiducialsWithDisplayAndTransformSurviveSaveAndLoad)
{
  mrmltest::TemporaryDirectory dir;
  vtkNew<vtkMRMLScene> scene;
  vtkNew<vtkMRMLLinearTransformNode> modelToTracker;
  vtkNew<vtkTransform> t;
  t->Translate(1, 2, 3);
  modelToTracker->SetMatrixTransformToParent(t->GetMatrix());
  modelToTracker->SetName("ModelToTracker");
  scene->AddNode(modelToTracker);

  vtkNew<vtkMRMLMarkupsFiducialNode> landmarks;
  landmarks->SetName("Landmarks");
  scene->AddNode(landmarks);
  landmarks->CreateDefaultDisplayNodes();
  landmarks->GetMarkupsDisplayNode()->SetColor(1.0, 0.25, 0.0);
  landmarks->GetMarkupsDisplayNode()->SetGlyphScale(1.5);
  landmarks->SetAndObserveTransformNodeID(modelToTracker->GetID());
  FillSamplePoints(landmarks);
  landmarks->SetMaximumNumberOfControlPoints(4);

  // A second list saved as .fcsv on request.
  vtkNew<vtkMRMLMarkupsFiducialNode> targets;
  targets->SetName("Targets");
  scene->AddNode(targets);
  double p[3] = { -20, 30.5, 7 };
  targets->AddControlPoint(p, "T1");
  vtkNew<vtkMRMLMarkupsFiducialStorageNode> fcsv;
  scene->AddNode(fcsv);
  targets->SetAndObserveStorageNodeID(fcsv->GetID());

  std::string file = dir.File("registration.mrml");
  ASSERT_TRUE(scene->Commit(file)) << scene->GetErrorMessage();
  EXPECT_TRUE(std::filesystem::exists(dir.File("Landmarks.mrk.json")));
  EXPECT_TRUE(std::filesystem::exists(dir.File("Targets.fcsv")));
  std::string xml = mrmltest::ReadFile(file);
  EXPECT_NE(xml.find("<MarkupsFiducial"), std::string::npos);
  EXPECT_NE(xml.find("<MarkupsJsonStorage"), std::string::npos);
  EXPECT_NE(xml.find("coordinateSystem=\"LPS\""), std::string::npos);

  vtkNew<vtkMRMLScene> loaded;
  ASSERT_TRUE(loaded->Connect(file)) << loaded->GetErrorMessage();
  auto* l = vtkMRMLMarkupsFiducialNode::SafeDownCast(loaded->GetFirstNodeByName("Landmarks"));
  ASSERT_NE(l, nullptr);
  ExpectSamePoints(landmarks, l, true);
  EXPECT_EQ(l->GetMaximumNumberOfControlPoints(), 4);
  ASSERT_NE(l->GetMarkupsDisplayNode(), nullptr);
  EXPECT_DOUBLE_EQ(l->GetMarkupsDisplayNode()->GetColor()[1], 0.25);
  EXPECT_DOUBLE_EQ(l->GetMarkupsDisplayNode()->GetGlyphScale(), 1.5);
  ASSERT_NE(l->GetParentTransformNode(), nullptr);
  double w[3];
  ASSERT_TRUE(l->GetNthControlPointPositionWorld(0, w));
  EXPECT_NEAR(w[0], 13.5, 1e-9);
  EXPECT_NEAR(w[1], -1.25, 1e-9);
  EXPECT_NEAR(w[2], 43.125, 1e-9);

  auto* tl = vtkMRMLMarkupsFiducialNode::SafeDownCast(loaded->GetFirstNodeByName("Targets"));
  ASSERT_NE(tl, nullptr);
  ASSERT_EQ(tl->GetNumberOfControlPoints(), 1);
  ExpectPosition(tl, 0, -20, 30.5, 7, 0);
  EXPECT_EQ(tl->GetNthControlPointLabel(0), "T1");
  EXPECT_TRUE(vtkMRMLMarkupsFiducialStorageNode::SafeDownCast(tl->GetStorageNode()) != nullptr);
}

TEST(MarkupsScene, ABrokenMarkupsFileFailsTheLoadWithItsName)
{
  mrmltest::TemporaryDirectory dir;
  vtkNew<vtkMRMLScene> scene;
  vtkNew<vtkMRMLMarkupsFiducialNode> node;
  node->SetName("F");
  scene->AddNode(node);
  double p[3] = { 1, 2, 3 };
  node->AddControlPoint(p);
  std::string file = dir.File("s.mrml");
  ASSERT_TRUE(scene->Commit(file)) << scene->GetErrorMessage();
  mrmltest::WriteFile(dir.File("F.mrk.json"), "{ \"@schema\": 3 ");
  vtkNew<vtkMRMLScene> loaded;
  EXPECT_FALSE(loaded->Connect(file));
  EXPECT_NE(loaded->GetErrorMessage().find("F.mrk.json"), std::string::npos) << loaded->GetErrorMessage();
  EXPECT_NE(loaded->GetErrorMessage().find("invalid JSON"), std::string::npos) << loaded->GetErrorMessage();
  EXPECT_EQ(loaded->GetNumberOfNodes(), 0);
}

TEST(MarkupsScene, LoadsAPointListSceneSavedBySlicer5)
{
  mrmltest::TemporaryDirectory dir;
  // The elements Slicer 5.2 writes for one point list (attributes abridged
  // only where they repeat display properties LapNav does not use).
  mrmltest::WriteFile(dir.File("Scene.mrml"),
    "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"
    "<MRML  version=\"Slicer4.4.0\" userTags=\"\">\n"
    " <Selection\n  id=\"vtkMRMLSelectionNodeSingleton\"  name=\"Selection\"  hideFromEditors=\"true\"  "
    "activeVolumeID=\"\"  ></Selection>\n"
    " <MarkupsFiducialDisplay\n  id=\"vtkMRMLMarkupsFiducialDisplayNode1\"  name=\"MarkupsFiducialDisplay\"  "
    "hideFromEditors=\"true\"  selectable=\"true\"  selected=\"false\"  color=\"0.4 1 1\"  edgeColor=\"0 0 0\"  "
    "selectedColor=\"1 0.500008 0.500008\"  opacity=\"0.8\"  lineWidth=\"1\"  visibility=\"true\"  visibility2D=\"true\"  "
    "visibility3D=\"true\"  textScale=\"4\"  glyphScale=\"2.5\"  glyphSize=\"5\"  useGlyphScale=\"true\"  "
    "glyphType=\"Sphere3D\"  snapMode=\"toVisibleSurface\"  activeColor=\"0.4 1 0\"  ></MarkupsFiducialDisplay>\n"
    " <MarkupsFiducial\n  id=\"vtkMRMLMarkupsFiducialNode1\"  name=\"F\"  hideFromEditors=\"false\"  selectable=\"true\"  "
    "selected=\"false\"  attributes=\"Markups.MovingInSliceView:;Markups.MovingMarkupIndex:\"  "
    "references=\"display:vtkMRMLMarkupsFiducialDisplayNode1;storage:vtkMRMLMarkupsJsonStorageNode1;\"  userTags=\"\"  "
    "locked=\"false\"  controlPointLabelFormat=\"%N-%d\"  "
    "interactionHandleToWorldMatrix=\"1 0 0 0 0 1 0 0 0 0 1 0 0 0 0 1\"  ></MarkupsFiducial>\n"
    " <MarkupsJsonStorage\n  id=\"vtkMRMLMarkupsJsonStorageNode1\"  name=\"MarkupsJsonStorage\"  hideFromEditors=\"true\"  "
    "selectable=\"true\"  selected=\"false\"  fileName=\"F.mrk.json\"  useCompression=\"1\"  "
    "defaultWriteFileExtension=\"mrk.json\"  readState=\"0\"  writeState=\"0\"  coordinateSystem=\"LPS\"  "
    "></MarkupsJsonStorage>\n"
    "</MRML>\n");
  mrmltest::WriteFile(dir.File("F.mrk.json"),
    "{\n    \"@schema\": \"https://raw.githubusercontent.com/slicer/slicer/master/Modules/Loadable/Markups/Resources/"
    "Schema/markups-schema-v1.0.3.json#\",\n"
    "    \"markups\": [\n        {\n            \"type\": \"Fiducial\",\n            \"coordinateSystem\": \"LPS\",\n"
    "            \"coordinateUnits\": \"mm\",\n            \"locked\": false,\n"
    "            \"fixedNumberOfControlPoints\": false,\n            \"labelFormat\": \"%N-%d\",\n"
    "            \"lastUsedControlPointNumber\": 1,\n            \"controlPoints\": [\n                {\n"
    "                    \"id\": \"1\",\n                    \"label\": \"F-1\",\n                    \"description\": \"\",\n"
    "                    \"associatedNodeID\": \"\",\n                    \"position\": [1.0, 2.0, 3.0],\n"
    "                    \"orientation\": [-1.0, -0.0, -0.0, -0.0, -1.0, -0.0, 0.0, 0.0, 1.0],\n"
    "                    \"selected\": true,\n                    \"locked\": false,\n                    \"visibility\": true,\n"
    "                    \"positionStatus\": \"defined\"\n                }\n            ],\n"
    "            \"measurements\": [],\n            \"display\": {\n                \"visibility\": true,\n"
    "                \"opacity\": 0.8,\n                \"color\": [0.4, 1.0, 1.0],\n"
    "                \"selectedColor\": [1.0, 0.5000076295109484, 0.5000076295109484],\n"
    "                \"textScale\": 4.0,\n                \"glyphType\": \"Sphere3D\",\n                \"glyphScale\": 2.5\n"
    "            }\n        }\n    ]\n}\n");
  vtkNew<vtkMRMLScene> scene;
  ASSERT_TRUE(scene->Connect(dir.File("Scene.mrml"))) << scene->GetErrorMessage();
  auto* node = vtkMRMLMarkupsFiducialNode::SafeDownCast(scene->GetNodeByID("vtkMRMLMarkupsFiducialNode1"));
  ASSERT_NE(node, nullptr);
  ASSERT_EQ(node->GetNumberOfControlPoints(), 1);
  ExpectPosition(node, 0, -1, -2, 3, 0);
  vtkMRMLMarkupsDisplayNode* display = node->GetMarkupsDisplayNode();
  ASSERT_NE(display, nullptr);
  EXPECT_STREQ(display->GetClassName(), "vtkMRMLMarkupsFiducialDisplayNode");
  EXPECT_DOUBLE_EQ(display->GetOpacity(), 0.8);
  EXPECT_DOUBLE_EQ(display->GetGlyphScale(), 2.5);
  auto* storage = vtkMRMLMarkupsJsonStorageNode::SafeDownCast(node->GetStorageNode());
  ASSERT_NE(storage, nullptr);
  EXPECT_EQ(storage->GetCoordinateSystem(), vtkMRMLMarkupsStorageNode::CoordinateSystemLPS);

  // Saved again by LapNav and reloaded, the point is where it was.
  ASSERT_TRUE(scene->Commit(dir.File("again.mrml"))) << scene->GetErrorMessage();
  vtkNew<vtkMRMLScene> again;
  ASSERT_TRUE(again->Connect(dir.File("again.mrml"))) << again->GetErrorMessage();
  auto* reloaded = vtkMRMLMarkupsFiducialNode::SafeDownCast(again->GetFirstNodeByName("F"));
  ASSERT_NE(reloaded, nullptr);
  ExpectPosition(reloaded, 0, -1, -2, 3, 0);
}
