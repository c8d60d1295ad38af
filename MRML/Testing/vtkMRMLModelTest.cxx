// Models: the model node (poly data, events, copy, transforms), the model
// storage node's formats with Slicer's LPS/RAS convention, real data sets,
// scene save/load, and refusal of corrupt files.
#include "MRMLTestUtilities.h"

#include "vtkMRMLDisplayNode.h"
#include "vtkMRMLLinearTransformNode.h"
#include "vtkMRMLModelNode.h"
#include "vtkMRMLModelStorageNode.h"
#include "vtkMRMLScene.h"

#include <vtkCallbackCommand.h>
#include <vtkCellArray.h>
#include <vtkCellArrayIterator.h>
#include <vtkFloatArray.h>
#include <vtkGeneralTransform.h>
#include <vtkMatrix4x4.h>
#include <vtkNew.h>
#include <vtkPointData.h>
#include <vtkPoints.h>
#include <vtkPolyData.h>
#include <vtkPolyDataReader.h>
#include <vtkPolyDataWriter.h>
#include <vtkThinPlateSplineTransform.h>
#include <vtkTransform.h>

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <vector>

namespace fs = std::filesystem;

namespace
{
using Triangle = std::array<std::array<double, 3>, 3>;

// An octahedron around an off-centre point, outward normals, counter-clockwise
// faces seen from outside. Coordinates are exact in float (for STL) but the
// centre has many digits, so that text writers must keep full precision.
vtkSmartPointer<vtkPolyData> MakeOctahedron(bool doublePrecision = false)
{
  const double c[3] = { 10.5, -20.25, 30.125 };
  const double r = 8.0;
  const double dirs[6][3] = { { 1, 0, 0 }, { -1, 0, 0 }, { 0, 1, 0 }, { 0, -1, 0 }, { 0, 0, 1 }, { 0, 0, -1 } };
  vtkNew<vtkPoints> points;
  points->SetDataType(doublePrecision ? VTK_DOUBLE : VTK_FLOAT);
  vtkNew<vtkFloatArray> normals;
  normals->SetName("Normals");
  normals->SetNumberOfComponents(3);
  for (const auto& d : dirs)
  {
    double offset = doublePrecision ? 0.1234567890123 : 0.0;
    points->InsertNextPoint(c[0] + r * d[0] + offset, c[1] + r * d[1] + offset, c[2] + r * d[2] + offset);
    normals->InsertNextTuple(d);
  }
  // +x=0 -x=1 +y=2 -y=3 +z=4 -z=5
  const vtkIdType faces[8][3] = { { 0, 2, 4 }, { 2, 1, 4 }, { 1, 3, 4 }, { 3, 0, 4 }, { 2, 0, 5 }, { 1, 2, 5 },
    { 3, 1, 5 }, { 0, 3, 5 } };
  vtkNew<vtkCellArray> polys;
  for (const auto& f : faces)
  {
    polys->InsertNextCell(3, f);
  }
  vtkSmartPointer<vtkPolyData> pd = vtkSmartPointer<vtkPolyData>::New();
  pd->SetPoints(points);
  pd->SetPolys(polys);
  pd->GetPointData()->SetNormals(normals);
  return pd;
}

std::vector<Triangle> Triangles(vtkPolyData* pd)
{
  std::vector<Triangle> out;
  auto it = vtk::TakeSmartPointer(pd->GetPolys()->NewIterator());
  for (it->GoToFirstCell(); !it->IsDoneWithTraversal(); it->GoToNextCell())
  {
    vtkIdType n;
    const vtkIdType* ids;
    it->GetCurrentCell(n, ids);
    EXPECT_EQ(n, 3);
    Triangle t;
    for (int k = 0; k < 3 && k < n; ++k)
    {
      pd->GetPoint(ids[k], t[static_cast<size_t>(k)].data());
    }
    out.push_back(t);
  }
  return out;
}

void ExpectSameTriangles(vtkPolyData* expected, vtkPolyData* actual, double tolerance)
{
  std::vector<Triangle> a = Triangles(expected);
  std::vector<Triangle> b = Triangles(actual);
  ASSERT_EQ(a.size(), b.size());
  for (size_t i = 0; i < a.size(); ++i)
  {
    for (size_t k = 0; k < 3; ++k)
    {
      for (size_t c = 0; c < 3; ++c)
      {
        EXPECT_NEAR(a[i][k][c], b[i][k][c], tolerance) << "triangle " << i << " vertex " << k << " axis " << c;
      }
    }
  }
}

vtkSmartPointer<vtkMRMLModelNode> NewModel(vtkPolyData* pd)
{
  vtkSmartPointer<vtkMRMLModelNode> model = vtkSmartPointer<vtkMRMLModelNode>::New();
  model->SetAndObservePolyData(pd);
  return model;
}

struct ReadOutcome
{
  bool Ok;
  std::string Error;
};

ReadOutcome ReadInto(vtkMRMLModelNode* model, const std::string& path, vtkMRMLModelStorageNode* storage = nullptr)
{
  vtkNew<vtkMRMLModelStorageNode> fresh;
  vtkMRMLModelStorageNode* s = storage ? storage : fresh.GetPointer();
  s->SetFileName(path);
  bool ok = s->ReadData(model);
  return { ok, s->GetErrorMessage() };
}

uint32_t LittleUInt32(const std::string& s, size_t at)
{
  uint32_t v = 0;
  for (int i = 0; i < 4; ++i)
  {
    v |= static_cast<uint32_t>(static_cast<unsigned char>(s[at + static_cast<size_t>(i)])) << (8 * i);
  }
  return v;
}

float LittleFloat(const std::string& s, size_t at)
{
  uint32_t u = LittleUInt32(s, at);
  float f;
  std::memcpy(&f, &u, 4);
  return f;
}

void ExpectBoundsNegatedXY(const double raw[6], const double model[6], double tolerance)
{
  EXPECT_NEAR(model[0], -raw[1], tolerance);
  EXPECT_NEAR(model[1], -raw[0], tolerance);
  EXPECT_NEAR(model[2], -raw[3], tolerance);
  EXPECT_NEAR(model[3], -raw[2], tolerance);
  EXPECT_NEAR(model[4], raw[4], tolerance);
  EXPECT_NEAR(model[5], raw[5], tolerance);
}

// Bounds of a legacy VTK file read by VTK directly, independent of LapNav's reader.
void RawLegacyBounds(const std::string& path, double bounds[6], vtkIdType& points)
{
  vtkNew<vtkPolyDataReader> reader;
  reader->SetFileName(path.c_str());
  reader->Update();
  reader->GetOutput()->GetPoints()->GetBounds(bounds);
  points = reader->GetOutput()->GetNumberOfPoints();
}
} // namespace

// --- the node ---------------------------------------------------------------

TEST(ModelNode, HoldsPolyDataAndFiresModifiedEvents)
{
  vtkNew<vtkMRMLModelNode> model;
  EXPECT_STREQ(model->GetNodeTagName(), "Model");
  EXPECT_FALSE(model->HasDataToStore());
  EXPECT_EQ(model->GetDefaultStorageNodeClassName(), "vtkMRMLModelStorageNode");
  EXPECT_EQ(model->GetDefaultDisplayNodeClassName(), "vtkMRMLModelDisplayNode");
  EXPECT_TRUE(model->CanApplyNonLinearTransforms());

  int modified = 0;
  int meshModified = 0;
  vtkNew<vtkCallbackCommand> countModified;
  countModified->SetClientData(&modified);
  countModified->SetCallback([](vtkObject*, unsigned long, void* c, void*) { ++*static_cast<int*>(c); });
  vtkNew<vtkCallbackCommand> countMesh;
  countMesh->SetClientData(&meshModified);
  countMesh->SetCallback([](vtkObject*, unsigned long, void* c, void*) { ++*static_cast<int*>(c); });
  model->AddObserver(vtkCommand::ModifiedEvent, countModified);
  model->AddObserver(vtkMRMLModelNode::MeshModifiedEvent, countMesh);

  vtkSmartPointer<vtkPolyData> pd = MakeOctahedron();
  model->SetAndObservePolyData(pd);
  EXPECT_EQ(modified, 1);
  EXPECT_EQ(meshModified, 1);
  EXPECT_TRUE(model->HasDataToStore());
  EXPECT_EQ(model->GetNumberOfPoints(), 6);
  EXPECT_EQ(model->GetNumberOfCells(), 8);

  // Changes to the held poly data reach the node's observers.
  pd->GetPoints()->SetPoint(0, 1, 2, 3);
  pd->Modified();
  EXPECT_EQ(modified, 2);
  EXPECT_EQ(meshModified, 2);

  // Setting the same object again is not a change.
  model->SetAndObservePolyData(pd);
  EXPECT_EQ(modified, 2);

  // A replaced poly data is no longer followed.
  vtkSmartPointer<vtkPolyData> other = MakeOctahedron();
  model->SetAndObservePolyData(other);
  EXPECT_EQ(modified, 3);
  pd->Modified();
  EXPECT_EQ(modified, 3);
}

TEST(ModelNode, CopyIsDeep)
{
  vtkSmartPointer<vtkMRMLModelNode> source = NewModel(MakeOctahedron());
  source->SetName("kidney");
  vtkNew<vtkMRMLModelNode> copy;
  copy->Copy(source);
  EXPECT_STREQ(copy->GetName(), "kidney");
  ASSERT_NE(copy->GetPolyData(), nullptr);
  EXPECT_NE(copy->GetPolyData(), source->GetPolyData());
  double before[3];
  copy->GetPolyData()->GetPoint(0, before);
  source->GetPolyData()->GetPoints()->SetPoint(0, 100, 200, 300);
  double after[3];
  copy->GetPolyData()->GetPoint(0, after);
  for (int i = 0; i < 3; ++i)
  {
    EXPECT_EQ(before[i], after[i]);
  }
  EXPECT_EQ(copy->GetNumberOfCells(), 8);

  // Copying an empty model empties the target.
  vtkNew<vtkMRMLModelNode> empty;
  copy->Copy(empty);
  EXPECT_EQ(copy->GetPolyData(), nullptr);
}

TEST(ModelNode, HardenLinearTransformKeepsWorldCoordinates)
{
  vtkNew<vtkMRMLScene> scene;
  vtkNew<vtkMRMLLinearTransformNode> modelToTracker;
  vtkNew<vtkTransform> tr;
  tr->Translate(12.5, -3.25, 40);
  tr->RotateWXYZ(37, 0.3, -0.5, 0.8);
  modelToTracker->SetMatrixTransformToParent(tr->GetMatrix());
  scene->AddNode(modelToTracker);
  vtkNew<vtkMRMLLinearTransformNode> trackerToRas;
  vtkNew<vtkTransform> tr2;
  tr2->RotateZ(90);
  tr2->Translate(-5, 0, 2);
  trackerToRas->SetMatrixTransformToParent(tr2->GetMatrix());
  scene->AddNode(trackerToRas);
  ASSERT_TRUE(modelToTracker->SetAndObserveTransformNodeID(trackerToRas->GetID()));

  vtkSmartPointer<vtkMRMLModelNode> model = NewModel(MakeOctahedron());
  scene->AddNode(model);
  ASSERT_TRUE(model->SetAndObserveTransformNodeID(modelToTracker->GetID()));

  vtkNew<vtkGeneralTransform> toWorld;
  model->GetParentTransformToWorld(toWorld);
  std::vector<std::array<double, 3>> world;
  std::vector<std::array<double, 3>> worldNormals;
  vtkNew<vtkMatrix4x4> m;
  ASSERT_TRUE(modelToTracker->GetMatrixTransformToWorld(m));
  for (vtkIdType i = 0; i < model->GetNumberOfPoints(); ++i)
  {
    std::array<double, 3> p;
    toWorld->TransformPoint(model->GetPolyData()->GetPoint(i), p.data());
    world.push_back(p);
    double n[3];
    model->GetPolyData()->GetPointData()->GetNormals()->GetTuple(i, n);
    std::array<double, 3> rn;
    for (int r = 0; r < 3; ++r)
    {
      rn[static_cast<size_t>(r)] = m->GetElement(r, 0) * n[0] + m->GetElement(r, 1) * n[1] + m->GetElement(r, 2) * n[2];
    }
    worldNormals.push_back(rn);
  }

  ASSERT_TRUE(model->HardenTransform());
  EXPECT_EQ(model->GetParentTransformNode(), nullptr);
  for (vtkIdType i = 0; i < model->GetNumberOfPoints(); ++i)
  {
    double p[3];
    model->GetPolyData()->GetPoint(i, p);
    double n[3];
    model->GetPolyData()->GetPointData()->GetNormals()->GetTuple(i, n);
    for (int c = 0; c < 3; ++c)
    {
      EXPECT_NEAR(p[c], world[static_cast<size_t>(i)][static_cast<size_t>(c)], 1e-9) << "point " << i;
      EXPECT_NEAR(n[c], worldNormals[static_cast<size_t>(i)][static_cast<size_t>(c)], 1e-6) << "normal " << i;
    }
  }
  // Double precision after hardening: no rounding to the file's float.
  EXPECT_EQ(model->GetPolyData()->GetPoints()->GetDataType(), VTK_DOUBLE);
  EXPECT_EQ(model->GetNumberOfCells(), 8);
}

TEST(ModelNode, MirroringReversesWindingToMatchNormals)
{
  vtkSmartPointer<vtkMRMLModelNode> model = NewModel(MakeOctahedron());
  vtkNew<vtkTransform> mirror;
  mirror->Scale(-1, 1, 1);
  model->ApplyTransform(mirror);
  vtkPolyData* pd = model->GetPolyData();
  auto it = vtk::TakeSmartPointer(pd->GetPolys()->NewIterator());
  int checked = 0;
  for (it->GoToFirstCell(); !it->IsDoneWithTraversal(); it->GoToNextCell())
  {
    vtkIdType n;
    const vtkIdType* ids;
    it->GetCurrentCell(n, ids);
    double a[3], b[3], c[3];
    pd->GetPoint(ids[0], a);
    pd->GetPoint(ids[1], b);
    pd->GetPoint(ids[2], c);
    double e1[3] = { b[0] - a[0], b[1] - a[1], b[2] - a[2] };
    double e2[3] = { c[0] - a[0], c[1] - a[1], c[2] - a[2] };
    double face[3] = { e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2], e1[0] * e2[1] - e1[1] * e2[0] };
    double sum[3] = { 0, 0, 0 };
    for (int k = 0; k < 3; ++k)
    {
      double nn[3];
      pd->GetPointData()->GetNormals()->GetTuple(ids[k], nn);
      for (int j = 0; j < 3; ++j)
      {
        sum[j] += nn[j];
      }
    }
    EXPECT_GT(face[0] * sum[0] + face[1] * sum[1] + face[2] * sum[2], 0) << "face winding disagrees with its normals";
    ++checked;
  }
  EXPECT_EQ(checked, 8);
  // The +x vertex went to -x, and its normal with it.
  double p[3];
  pd->GetPoint(0, p);
  EXPECT_DOUBLE_EQ(p[0], -18.5);
  double n0[3];
  pd->GetPointData()->GetNormals()->GetTuple(0, n0);
  EXPECT_NEAR(n0[0], -1, 1e-6);
}

TEST(ModelNode, ApplyNonLinearTransformMovesEveryPoint)
{
  vtkSmartPointer<vtkMRMLModelNode> model = NewModel(MakeOctahedron());
  vtkNew<vtkPoints> source;
  vtkNew<vtkPoints> target;
  const double landmarks[5][3] = { { 0, 0, 0 }, { 40, 0, 0 }, { 0, -40, 0 }, { 0, 0, 60 }, { 20, -30, 40 } };
  for (const auto& l : landmarks)
  {
    source->InsertNextPoint(l);
    target->InsertNextPoint(l[0] + 0.05 * l[1] * l[1] / 40, l[1], l[2] + 3);
  }
  vtkNew<vtkThinPlateSplineTransform> warp;
  warp->SetSourceLandmarks(source);
  warp->SetTargetLandmarks(target);
  warp->SetBasisToR();
  vtkNew<vtkGeneralTransform> general;
  general->Concatenate(warp);

  vtkSmartPointer<vtkPolyData> original = MakeOctahedron();
  model->ApplyTransform(general);
  for (vtkIdType i = 0; i < original->GetNumberOfPoints(); ++i)
  {
    double expected[3];
    warp->TransformPoint(original->GetPoint(i), expected);
    double p[3];
    model->GetPolyData()->GetPoint(i, p);
    for (int c = 0; c < 3; ++c)
    {
      EXPECT_NEAR(p[c], expected[c], 1e-9);
    }
  }
  EXPECT_EQ(model->GetNumberOfCells(), 8);
}

// --- formats ------------------------------------------------------------------

struct RoundTripCase
{
  const char* Extension;
  bool Binary;
  bool KeepsNormals;
  bool DoublePrecision; // false: the format stores float only
};

class ModelRoundTrip : public ::testing::TestWithParam<RoundTripCase>
{
};

TEST_P(ModelRoundTrip, CoordinatesTrianglesAndNormalsSurvive)
{
  const RoundTripCase& c = GetParam();
  mrmltest::TemporaryDirectory dir;
  std::string path = dir.File(std::string("octahedron") + c.Extension);
  vtkSmartPointer<vtkPolyData> original = MakeOctahedron(c.DoublePrecision);
  vtkSmartPointer<vtkMRMLModelNode> model = NewModel(original);
  vtkNew<vtkMRMLModelStorageNode> writer;
  writer->SetFileName(path);
  writer->SetUseCompression(c.Binary);
  ASSERT_TRUE(writer->WriteData(model)) << writer->GetErrorMessage();

  vtkNew<vtkMRMLModelNode> back;
  ReadOutcome r = ReadInto(back, path);
  ASSERT_TRUE(r.Ok) << r.Error;
  ExpectSameTriangles(original, back->GetPolyData(), 1e-6);
  EXPECT_EQ(back->GetNumberOfPoints(), 6);
  vtkDataArray* normals = back->GetPolyData()->GetPointData()->GetNormals();
  if (c.KeepsNormals)
  {
    ASSERT_NE(normals, nullptr);
    // Same point order in these formats: compare normals point by point.
    for (vtkIdType i = 0; i < 6; ++i)
    {
      double a[3], b[3];
      original->GetPointData()->GetNormals()->GetTuple(i, a);
      normals->GetTuple(i, b);
      for (int k = 0; k < 3; ++k)
      {
        EXPECT_NEAR(a[k], b[k], 1e-6);
      }
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Formats, ModelRoundTrip,
  ::testing::Values(RoundTripCase{ ".vtk", true, true, true }, RoundTripCase{ ".vtk", false, true, true },
    RoundTripCase{ ".vtp", true, true, true }, RoundTripCase{ ".vtp", false, true, true },
    RoundTripCase{ ".stl", true, false, false }, RoundTripCase{ ".stl", false, false, false },
    RoundTripCase{ ".ply", true, true, true }, RoundTripCase{ ".ply", false, true, true },
    RoundTripCase{ ".ply", true, true, false }, RoundTripCase{ ".obj", true, true, true }),
  [](const ::testing::TestParamInfo<RoundTripCase>& info) {
    return std::string(info.param.Extension + 1) + (info.param.Binary ? "Binary" : "Text") +
      (info.param.DoublePrecision ? "Double" : "Float");
  });

// The marker decides, whatever the reading node's own setting.
class ModelCoordinateMarker : public ::testing::TestWithParam<const char*>
{
};

TEST_P(ModelCoordinateMarker, WrittenSystemIsMarkedAndHonoured)
{
  mrmltest::TemporaryDirectory dir;
  // STL keeps float only.
  vtkSmartPointer<vtkPolyData> original = MakeOctahedron(std::string(GetParam()) != ".stl");
  vtkSmartPointer<vtkMRMLModelNode> model = NewModel(original);
  for (int system : { vtkMRMLModelStorageNode::CoordinateSystemRAS, vtkMRMLModelStorageNode::CoordinateSystemLPS })
  {
    std::string path = dir.File(std::string("m") + std::to_string(system) + GetParam());
    vtkNew<vtkMRMLModelStorageNode> writer;
    writer->SetFileName(path);
    writer->SetCoordinateSystem(system);
    ASSERT_TRUE(writer->WriteData(model)) << writer->GetErrorMessage();
    std::string raw = mrmltest::ReadFile(path);
    if (std::string(GetParam()) == ".vtp")
    {
      // Compressed: only the field array's name is readable text.
      EXPECT_NE(raw.find("Name=\"SPACE\""), std::string::npos);
    }
    else
    {
      const char* marker = system == vtkMRMLModelStorageNode::CoordinateSystemRAS ? "SPACE=RAS" : "SPACE=LPS";
      EXPECT_NE(raw.find(marker), std::string::npos) << marker;
    }

    // Read with the opposite default: the file's marker must win.
    vtkNew<vtkMRMLModelStorageNode> reader;
    reader->SetCoordinateSystem(1 - system);
    vtkNew<vtkMRMLModelNode> back;
    ReadOutcome r = ReadInto(back, path, reader);
    ASSERT_TRUE(r.Ok) << r.Error;
    ExpectSameTriangles(original, back->GetPolyData(), 1e-6);
    // The node now knows the file's system, so saving again keeps it.
    EXPECT_EQ(reader->GetCoordinateSystem(), system);
  }
}

INSTANTIATE_TEST_SUITE_P(Formats, ModelCoordinateMarker, ::testing::Values(".vtk", ".vtp", ".stl", ".ply", ".obj"),
  [](const ::testing::TestParamInfo<const char*>& info) { return std::string(info.param + 1); });

TEST(ModelStorage, StlOnDiskIsLpsWithSlicerHeader)
{
  mrmltest::TemporaryDirectory dir;
  std::string path = dir.File("octahedron.stl");
  vtkSmartPointer<vtkPolyData> ras = MakeOctahedron();
  vtkSmartPointer<vtkMRMLModelNode> model = NewModel(ras);
  vtkNew<vtkMRMLModelStorageNode> storage;
  storage->SetFileName(path);
  EXPECT_EQ(storage->GetCoordinateSystem(), vtkMRMLModelStorageNode::CoordinateSystemLPS);
  ASSERT_TRUE(storage->WriteData(model)) << storage->GetErrorMessage();

  // Parse the binary STL by hand: 80-byte header, count, 50 bytes per triangle.
  std::string raw = mrmltest::ReadFile(path);
  ASSERT_GE(raw.size(), 84u);
  std::string header = raw.substr(0, 80);
  EXPECT_EQ(header.rfind("3D Slicer output. SPACE=LPS", 0), 0u) << header;
  uint32_t n = LittleUInt32(raw, 80);
  ASSERT_EQ(n, 8u);
  ASSERT_EQ(raw.size(), 84u + 50u * n);
  std::vector<Triangle> expected = Triangles(ras);
  for (uint32_t t = 0; t < n; ++t)
  {
    for (int v = 0; v < 3; ++v)
    {
      size_t at = 84 + 50 * t + 12 + 12 * static_cast<size_t>(v);
      const auto& e = expected[t][static_cast<size_t>(v)];
      EXPECT_EQ(LittleFloat(raw, at), static_cast<float>(-e[0]));
      EXPECT_EQ(LittleFloat(raw, at + 4), static_cast<float>(-e[1]));
      EXPECT_EQ(LittleFloat(raw, at + 8), static_cast<float>(e[2]));
    }
    // The facet normal is that of the LPS triangle.
    double lps[3][3];
    for (int v = 0; v < 3; ++v)
    {
      const auto& e = expected[t][static_cast<size_t>(v)];
      lps[v][0] = -e[0];
      lps[v][1] = -e[1];
      lps[v][2] = e[2];
    }
    double e1[3] = { lps[1][0] - lps[0][0], lps[1][1] - lps[0][1], lps[1][2] - lps[0][2] };
    double e2[3] = { lps[2][0] - lps[0][0], lps[2][1] - lps[0][1], lps[2][2] - lps[0][2] };
    double nrm[3] = { e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2], e1[0] * e2[1] - e1[1] * e2[0] };
    double len = std::sqrt(nrm[0] * nrm[0] + nrm[1] * nrm[1] + nrm[2] * nrm[2]);
    for (int k = 0; k < 3; ++k)
    {
      EXPECT_NEAR(LittleFloat(raw, 84 + 50 * t + 4 * static_cast<size_t>(k)), nrm[k] / len, 1e-6);
    }
  }

  vtkNew<vtkMRMLModelNode> back;
  ReadOutcome r = ReadInto(back, path);
  ASSERT_TRUE(r.Ok) << r.Error;
  ExpectSameTriangles(ras, back->GetPolyData(), 0.0);
}

TEST(ModelStorage, UnmarkedFileFollowsTheNodeSetting)
{
  mrmltest::TemporaryDirectory dir;
  std::string path = dir.File("plain.vtk");
  mrmltest::WriteFile(path,
    "# vtk DataFile Version 3.0\nno marker here\nASCII\nDATASET POLYDATA\nPOINTS 3 float\n"
    "1 2 3\n4 5 6\n7 8 9.5\nPOLYGONS 1 4\n3 0 1 2\n");
  vtkNew<vtkMRMLModelNode> model;
  ASSERT_TRUE(ReadInto(model, path).Ok);
  double p[3];
  model->GetPolyData()->GetPoint(2, p);
  EXPECT_EQ(p[0], -7);
  EXPECT_EQ(p[1], -8);
  EXPECT_EQ(p[2], 9.5);

  vtkNew<vtkMRMLModelStorageNode> ras;
  ras->SetCoordinateSystemToRAS();
  ASSERT_TRUE(ReadInto(model, path, ras).Ok);
  model->GetPolyData()->GetPoint(2, p);
  EXPECT_EQ(p[0], 7);
  EXPECT_EQ(p[1], 8);
}

TEST(ModelStorage, XmlAttributesAndLegacyScenes)
{
  vtkNew<vtkMRMLModelStorageNode> storage;
  EXPECT_STREQ(storage->GetNodeTagName(), "ModelStorage");
  EXPECT_EQ(storage->GetDefaultWriteFileExtension(), ".vtk");
  const char* current[] = { "fileName", "kidney.vtk", "coordinateSystem", "LPS", "useCompression", "0", nullptr,
    nullptr };
  storage->ReadXMLAttributes(current);
  EXPECT_EQ(storage->GetCoordinateSystem(), vtkMRMLModelStorageNode::CoordinateSystemLPS);
  EXPECT_FALSE(storage->GetUseCompression());
  std::ostringstream xml;
  storage->WriteXML(xml, 1);
  EXPECT_NE(xml.str().find("coordinateSystem=\"LPS\""), std::string::npos) << xml.str();
  EXPECT_NE(xml.str().find("useCompression=\"0\""), std::string::npos) << xml.str();

  // Slicer before 4.11 wrote no coordinateSystem, and its model files were RAS.
  const char* legacy[] = { "fileName", "kidney.vtk", nullptr, nullptr };
  storage->ReadXMLAttributes(legacy);
  EXPECT_EQ(storage->GetCoordinateSystem(), vtkMRMLModelStorageNode::CoordinateSystemRAS);

  const char* bad[] = { "coordinateSystem", "XYZ", nullptr, nullptr };
  try
  {
    storage->ReadXMLAttributes(bad);
    FAIL() << "a bad coordinateSystem was accepted";
  }
  catch (const std::runtime_error& e)
  {
    EXPECT_NE(std::string(e.what()).find("expected RAS or LPS"), std::string::npos) << e.what();
  }
}

TEST(ModelStorage, RefusesToWriteAnEmptyModelOrStlWithoutTriangles)
{
  mrmltest::TemporaryDirectory dir;
  vtkNew<vtkMRMLModelNode> empty;
  vtkNew<vtkMRMLModelStorageNode> storage;
  storage->SetFileName(dir.File("empty.vtk"));
  EXPECT_FALSE(storage->WriteData(empty));
  EXPECT_NE(storage->GetErrorMessage().find("no points"), std::string::npos) << storage->GetErrorMessage();
  EXPECT_FALSE(fs::exists(dir.File("empty.vtk")));

  vtkNew<vtkPolyData> pointsOnly;
  vtkNew<vtkPoints> pts;
  pts->InsertNextPoint(1, 2, 3);
  pointsOnly->SetPoints(pts);
  vtkSmartPointer<vtkMRMLModelNode> model = NewModel(pointsOnly);
  storage->SetFileName(dir.File("points.stl"));
  EXPECT_FALSE(storage->WriteData(model));
  EXPECT_NE(storage->GetErrorMessage().find("STL holds triangles only"), std::string::npos)
    << storage->GetErrorMessage();
  EXPECT_FALSE(fs::exists(dir.File("points.stl")));
}

// --- real files ----------------------------------------------------------------

struct RealModel
{
  const char* Path;
  vtkIdType Points;
};

class ModelRealFiles : public ::testing::TestWithParam<RealModel>
{
};

TEST_P(ModelRealFiles, ReadAsLpsWithKnownPointCount)
{
  LAPNAV_REQUIRE_SHARED_DATA(path, GetParam().Path);
  double raw[6];
  vtkIdType rawPoints = 0;
  RawLegacyBounds(path, raw, rawPoints);
  ASSERT_EQ(rawPoints, GetParam().Points);

  vtkNew<vtkMRMLModelNode> model;
  ReadOutcome r = ReadInto(model, path);
  ASSERT_TRUE(r.Ok) << r.Error;
  EXPECT_EQ(model->GetNumberOfPoints(), GetParam().Points);
  EXPECT_GT(model->GetPolyData()->GetNumberOfPolys(), 0);
  double bounds[6];
  ASSERT_TRUE(model->GetBounds(bounds));
  // No SPACE marker in these files: LPS, so x and y change sign.
  ExpectBoundsNegatedXY(raw, bounds, 0.0);
}

INSTANTIATE_TEST_SUITE_P(SharedData, ModelRealFiles,
  ::testing::Values(RealModel{ "sksvtk_kidney/kidney.vtk", 8905 }, RealModel{ "sksvtk_kidney/tumors.vtk", 4943 },
    RealModel{ "sksvtk_liver_models/arteries.vtk", 7016 }, RealModel{ "sksvtk_liver_models/biliary_tract.vtk", 471 },
    RealModel{ "sksvtk_liver_models/gallbladder.vtk", 1467 }, RealModel{ "sksvtk_liver_models/gastric_vein.vtk", 1045 },
    RealModel{ "sksvtk_liver_models/hepatic_veins.vtk", 7302 }, RealModel{ "sksvtk_liver_models/liver.vtk", 10012 },
    RealModel{ "sksvtk_liver_models/liver_cysts.vtk", 4750 },
    RealModel{ "sksvtk_liver_models/liver_tumours.vtk", 2028 },
    RealModel{ "sksvtk_liver_models/portal_vein.vtk", 4994 },
    RealModel{ "sksvtk_stereo_chessboard_1095/chessboard_14_10_3.vtk", 4 }),
  [](const ::testing::TestParamInfo<RealModel>& info) {
    std::string name = fs::path(info.param.Path).stem().string();
    for (char& ch : name)
    {
      ch = std::isalnum(static_cast<unsigned char>(ch)) ? ch : '_';
    }
    return name;
  });

TEST(ModelRealFiles, EveryLiverModelIsRead)
{
  LAPNAV_REQUIRE_SHARED_DATA(folder, "sksvtk_liver_models");
  int models = 0;
  for (const auto& entry : fs::directory_iterator(folder))
  {
    if (entry.path().extension() != ".vtk")
    {
      continue;
    }
    vtkNew<vtkMRMLModelNode> model;
    ReadOutcome r = ReadInto(model, entry.path().string());
    EXPECT_TRUE(r.Ok) << r.Error;
    EXPECT_GT(model->GetNumberOfPoints(), 0) << entry.path();
    ++models;
  }
  EXPECT_EQ(models, 9);
}

TEST(ModelRealFiles, StanfordBunnyObj)
{
  LAPNAV_REQUIRE_SHARED_DATA(path, "stanford_bunny/stanford-bunny.obj");
  // Raw bounds and counts by a plain parse of the 'v' and 'f' lines.
  std::ifstream in(path);
  std::string line;
  double raw[6] = { 1e300, -1e300, 1e300, -1e300, 1e300, -1e300 };
  vtkIdType vertices = 0;
  vtkIdType faces = 0;
  while (std::getline(in, line))
  {
    if (line.rfind("v ", 0) == 0)
    {
      std::istringstream ss(line.substr(2));
      double p[3];
      ss >> p[0] >> p[1] >> p[2];
      for (int i = 0; i < 3; ++i)
      {
        raw[2 * i] = std::min(raw[2 * i], p[i]);
        raw[2 * i + 1] = std::max(raw[2 * i + 1], p[i]);
      }
      ++vertices;
    }
    else if (line.rfind("f ", 0) == 0)
    {
      ++faces;
    }
  }
  ASSERT_EQ(vertices, 35947);

  vtkNew<vtkMRMLModelNode> model;
  ReadOutcome r = ReadInto(model, path);
  ASSERT_TRUE(r.Ok) << r.Error;
  EXPECT_EQ(model->GetNumberOfPoints(), 35947);
  EXPECT_EQ(model->GetPolyData()->GetNumberOfPolys(), faces);
  double bounds[6];
  ASSERT_TRUE(model->GetBounds(bounds));
  ExpectBoundsNegatedXY(raw, bounds, 1e-12);
}

TEST(ModelRealFiles, KidneyThroughEveryFormatKeepsItsGeometry)
{
  LAPNAV_REQUIRE_SHARED_DATA(path, "sksvtk_kidney/kidney.vtk");
  vtkNew<vtkMRMLModelNode> kidney;
  ASSERT_TRUE(ReadInto(kidney, path).Ok);
  mrmltest::TemporaryDirectory dir;
  for (const char* ext : { ".vtk", ".vtp", ".stl", ".ply", ".obj" })
  {
    std::string out = dir.File(std::string("kidney") + ext);
    vtkNew<vtkMRMLModelStorageNode> storage;
    storage->SetFileName(out);
    ASSERT_TRUE(storage->WriteData(kidney)) << storage->GetErrorMessage();
    vtkNew<vtkMRMLModelNode> back;
    ReadOutcome r = ReadInto(back, out);
    ASSERT_TRUE(r.Ok) << ext << ": " << r.Error;
    EXPECT_EQ(back->GetPolyData()->GetNumberOfPolys(), kidney->GetPolyData()->GetNumberOfPolys()) << ext;
    ExpectSameTriangles(kidney->GetPolyData(), back->GetPolyData(), 1e-6);
  }
}

// --- scenes --------------------------------------------------------------------

TEST(ModelScene, SaveAndLoadKeepsGeometryDisplayAndStorage)
{
  mrmltest::TemporaryDirectory dir;
  std::string scenePath = dir.File("case01/scene.mrml");
  vtkSmartPointer<vtkPolyData> ras = MakeOctahedron(true);
  {
    vtkNew<vtkMRMLScene> scene;
    vtkSmartPointer<vtkMRMLModelNode> model = NewModel(ras);
    model->SetName("Kidney left");
    scene->AddNode(model);
    model->CreateDefaultDisplayNodes();
    vtkMRMLDisplayNode* display = model->GetDisplayNode();
    ASSERT_NE(display, nullptr);
    EXPECT_TRUE(display->IsA("vtkMRMLModelDisplayNode"));
    display->SetColor(0.8, 0.3125, 0.1);
    display->SetOpacity(0.35);
    display->SetVisibility(false);
    ASSERT_TRUE(scene->Commit(scenePath)) << scene->GetErrorMessage();
    ASSERT_NE(model->GetStorageNode(), nullptr);
    EXPECT_TRUE(model->GetStorageNode()->IsA("vtkMRMLModelStorageNode"));
  }
  std::string xml = mrmltest::ReadFile(scenePath);
  EXPECT_NE(xml.find("<ModelStorage"), std::string::npos);
  EXPECT_NE(xml.find("coordinateSystem=\"LPS\""), std::string::npos);
  EXPECT_NE(xml.find("fileName=\"Kidney_left.vtk\""), std::string::npos) << xml;
  EXPECT_TRUE(fs::exists(dir.File("case01/Kidney_left.vtk")));

  vtkNew<vtkMRMLScene> loaded;
  ASSERT_TRUE(loaded->Connect(scenePath)) << loaded->GetErrorMessage();
  std::vector<vtkMRMLNode*> models = loaded->GetNodesByClass("vtkMRMLModelNode");
  ASSERT_EQ(models.size(), 1u);
  auto* model = vtkMRMLModelNode::SafeDownCast(models[0]);
  EXPECT_STREQ(model->GetName(), "Kidney left");
  ExpectSameTriangles(ras, model->GetPolyData(), 1e-9);
  vtkMRMLDisplayNode* display = model->GetDisplayNode();
  ASSERT_NE(display, nullptr);
  double color[3];
  display->GetColor(color);
  EXPECT_DOUBLE_EQ(color[0], 0.8);
  EXPECT_DOUBLE_EQ(color[1], 0.3125);
  EXPECT_DOUBLE_EQ(color[2], 0.1);
  EXPECT_DOUBLE_EQ(display->GetOpacity(), 0.35);
  EXPECT_FALSE(display->GetVisibility());
  auto* storage = vtkMRMLModelStorageNode::SafeDownCast(model->GetStorageNode());
  ASSERT_NE(storage, nullptr);
  EXPECT_EQ(storage->GetCoordinateSystem(), vtkMRMLModelStorageNode::CoordinateSystemLPS);
}

TEST(ModelScene, LoadingABrokenModelFileFailsAndNamesIt)
{
  mrmltest::TemporaryDirectory dir;
  std::string scenePath = dir.File("scene.mrml");
  {
    vtkNew<vtkMRMLScene> scene;
    vtkSmartPointer<vtkMRMLModelNode> model = NewModel(MakeOctahedron());
    model->SetName("liver");
    scene->AddNode(model);
    ASSERT_TRUE(scene->Commit(scenePath)) << scene->GetErrorMessage();
  }
  mrmltest::WriteFile(dir.File("liver.vtk"), "# vtk DataFile Version 4.2\nx\nBINARY\nDATASET POLYDATA\nPOINTS 9");
  vtkNew<vtkMRMLScene> loaded;
  EXPECT_FALSE(loaded->Connect(scenePath));
  EXPECT_NE(loaded->GetErrorMessage().find("liver.vtk"), std::string::npos) << loaded->GetErrorMessage();
  EXPECT_EQ(loaded->GetNumberOfNodes(), 0);
}

// --- corrupt files ---------------------------------------------------------------

namespace
{
std::string RandomBytes(size_t n, unsigned seed)
{
  std::mt19937 rng(seed);
  std::string s(n, '\0');
  for (char& c : s)
  {
    c = static_cast<char>(rng() & 0xff);
  }
  return s;
}

std::string TruncatedBinaryVtk()
{
  mrmltest::TemporaryDirectory dir;
  vtkSmartPointer<vtkMRMLModelNode> model = NewModel(MakeOctahedron());
  vtkNew<vtkMRMLModelStorageNode> storage;
  storage->SetFileName(dir.File("whole.vtk"));
  storage->WriteData(model);
  std::string whole = mrmltest::ReadFile(dir.File("whole.vtk"));
  return whole.substr(0, whole.size() / 2);
}

// A compressed .vtp whose zlib stream (not its block header) is damaged, still
// valid base64: the points' or the SPACE marker's.
std::string DamagedCompressedVtp(bool marker)
{
  mrmltest::TemporaryDirectory dir;
  vtkSmartPointer<vtkMRMLModelNode> model = NewModel(MakeOctahedron());
  vtkNew<vtkMRMLModelStorageNode> storage;
  storage->SetFileName(dir.File("whole.vtp"));
  storage->WriteData(model);
  std::string text = mrmltest::ReadFile(dir.File("whole.vtp"));
  size_t data = text.find('_', text.find("<AppendedData"));
  size_t end = text.find("</AppendedData>");
  // Appended base64, one block per array: a 24-character header chunk, then the zlib stream.
  size_t at = data + 1;
  if (!marker)
  {
    size_t points = text.find("Name=\"Points\"");
    size_t offset = text.find("offset=\"", points) + 8;
    at += static_cast<size_t>(std::stoul(text.substr(offset)));
  }
  for (size_t i = at + 24 + 4; i < at + 24 + 16 && i < end; i += 3)
  {
    text[i] = 'Q';
  }
  return text;
}

const char* AsciiHeader = "# vtk DataFile Version 4.2\nvtk output\nASCII\nDATASET POLYDATA\n";
} // namespace

struct CorruptCase
{
  const char* Name;
  const char* Extension;
  std::string Content;
  const char* Phrase;
};

class ModelCorruptFiles : public ::testing::TestWithParam<CorruptCase>
{
};

TEST_P(ModelCorruptFiles, RefusedWithAClearMessageAndTheNodeUnchanged)
{
  const CorruptCase& c = GetParam();
  mrmltest::TemporaryDirectory dir;
  std::string path = dir.File(std::string("bad") + c.Extension);
  mrmltest::WriteFile(path, c.Content);

  vtkSmartPointer<vtkPolyData> before = MakeOctahedron();
  vtkSmartPointer<vtkMRMLModelNode> model = NewModel(before);
  vtkMTimeType mtime = model->GetMTime();
  ReadOutcome r = ReadInto(model, path);
  EXPECT_FALSE(r.Ok);
  EXPECT_NE(r.Error.find(c.Phrase), std::string::npos) << "message: " << r.Error;
  EXPECT_NE(r.Error.find(path), std::string::npos) << "the message should name the file: " << r.Error;
  EXPECT_EQ(model->GetPolyData(), before.GetPointer());
  EXPECT_EQ(model->GetNumberOfPoints(), 6);
  EXPECT_EQ(model->GetMTime(), mtime);
}

INSTANTIATE_TEST_SUITE_P(Cases, ModelCorruptFiles,
  ::testing::Values(
    CorruptCase{ "TruncatedBinaryVtk", ".vtk", TruncatedBinaryVtk(), "truncated" },
    CorruptCase{ "VtkDeclaresTrillionPoints", ".vtk",
      "# vtk DataFile Version 4.2\nvtk output\nBINARY\nDATASET POLYDATA\nPOINTS 1000000000000 float\n" +
        std::string(36, '\0'),
      "declares 1000000000000 points" },
    CorruptCase{ "AsciiVtkDeclaresTrillionPoints", ".vtk",
      std::string(AsciiHeader) + "POINTS 1000000000000 float\n0 0 0\n", "declares 1000000000000 points" },
    CorruptCase{ "NaNInAsciiVtk", ".vtk",
      std::string(AsciiHeader) + "POINTS 3 float\n0 0 0\n1 nan 2\n3 4 5\nPOLYGONS 1 4\n3 0 1 2\n",
      "non-finite coordinate" },
    CorruptCase{ "InfInBinaryVtk", ".vtk",
      "# vtk DataFile Version 4.2\nx\nBINARY\nDATASET POLYDATA\nPOINTS 1 float\n" + std::string("\x7f\x80\0\0", 4) +
        std::string(8, '\0') + "\n",
      "non-finite coordinate" },
    CorruptCase{ "VtkCellIndexOutOfRange", ".vtk",
      std::string(AsciiHeader) + "POINTS 3 float\n0 0 0\n1 0 0\n0 1 0\nPOLYGONS 1 4\n3 0 1 7\n", "refers to point 7" },
    CorruptCase{ "VtkCellSizeInconsistent", ".vtk",
      std::string(AsciiHeader) + "POINTS 3 float\n0 0 0\n1 0 0\n0 1 0\nPOLYGONS 1 4\n9 0 1 2\n", "declares 9 points" },
    CorruptCase{ "AsciiVtkFloatOverflow", ".vtk", std::string(AsciiHeader) + "POINTS 1 float\n0 1e39 0\n",
      "is not a finite float" },
    CorruptCase{ "AsciiVtkShortOutOfRange", ".vtk",
      std::string(AsciiHeader) + "POINTS 1 float\n0 0 0\nPOINT_DATA 1\nSCALARS s short\nLOOKUP_TABLE default\n70000\n",
      "is out of range for short" },
    CorruptCase{ "VtkZeroPoints", ".vtk", std::string(AsciiHeader) + "POINTS 0 float\n", "holds no points" },
    CorruptCase{ "VtkNotANumber", ".vtk", std::string(AsciiHeader) + "POINTS 1 float\n0 zero 0\n", "is not a number" },
    CorruptCase{ "VtkUnstructuredGrid", ".vtk",
      "# vtk DataFile Version 4.2\nx\nASCII\nDATASET UNSTRUCTURED_GRID\nPOINTS 1 float\n0 0 0\n",
      "not polygonal data" },
    CorruptCase{ "VtkPointDataCountMismatch", ".vtk",
      std::string(AsciiHeader) + "POINTS 1 float\n0 0 0\nPOINT_DATA 5\nNORMALS n float\n0 0 1\n",
      "POINT_DATA declares 5 values" },
    CorruptCase{ "VtkNotVtk", ".vtk", "solid nothing\n", "not a legacy VTK file" },
    CorruptCase{ "EmptyVtk", ".vtk", "", "the file is empty" },
    CorruptCase{ "RandomBytesStl", ".stl", RandomBytes(1000, 7), "not a valid STL file" },
    CorruptCase{ "EmptyStl", ".stl", "", "the file is empty" },
    CorruptCase{ "StlTruncatedTriangles", ".stl",
      std::string(80, ' ') + std::string("\x05\0\0\0", 4) + std::string(120, '\0'), "not a valid STL file" },
    CorruptCase{ "AsciiStlNaN", ".stl",
      "solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex nan 0 0\nvertex 0 1 0\nendloop\nendfacet\n"
      "endsolid x\n",
      "non-finite coordinate" },
    CorruptCase{ "AsciiStlCutInAFacet", ".stl", "solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\n",
      "ends inside a facet" },
    CorruptCase{ "PlyFaceIndexOutOfRange", ".ply",
      "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
      "element face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 7\n",
      "refers to vertex 7" },
    CorruptCase{ "PlyDeclaresTrillionVertices", ".ply",
      "ply\nformat binary_little_endian 1.0\nelement vertex 1000000000000\nproperty float x\nproperty float y\n"
      "property float z\nend_header\n" +
        std::string(24, '\0'),
      "declares 1000000000000 vertex elements" },
    CorruptCase{ "PlyTruncatedBinary", ".ply",
      "ply\nformat binary_little_endian 1.0\nelement vertex 2\nproperty float x\nproperty float y\n"
      "property float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n" +
        std::string(24, '\0') + std::string("\x03\0\0\0\0", 5),
      "truncated" },
    CorruptCase{ "PlyNoEndHeader", ".ply", "ply\nformat ascii 1.0\nelement vertex 1\n", "end_header" },
    CorruptCase{ "PlyNaN", ".ply",
      "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nproperty float z\nend_header\n"
      "0 inf 0\n",
      "non-finite coordinate" },
    CorruptCase{ "EmptyPly", ".ply", "", "the file is empty" },
    CorruptCase{ "ObjIndexOutOfRange", ".obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n", "line 4: vertex index 4" },
    CorruptCase{ "ObjNotANumber", ".obj", "v 0 0 0\nv 1 x 0\n", "line 2: 'x' is not a number" },
    CorruptCase{ "ObjNoVertices", ".obj", "# nothing\n", "holds no points" },
    CorruptCase{ "VtpGarbage", ".vtp", "<VTKFile type=\"PolyData\"><PolyData><Piece NumberOfPoints=\"3\"",
      "not a valid XML file" },
    CorruptCase{ "VtpDeclaresTrillionPoints", ".vtp",
      "<VTKFile type=\"PolyData\" version=\"1.0\"><PolyData><Piece NumberOfPoints=\"1000000000000\">"
      "</Piece></PolyData></VTKFile>",
      "more than" },
    CorruptCase{ "VtpDamagedCompressedData", ".vtp", DamagedCompressedVtp(false), "VTK could not read the file" },
    CorruptCase{ "VtpDamagedSpaceMarker", ".vtp", DamagedCompressedVtp(true), "SPACE marker" },
    CorruptCase{ "VtpWrongType", ".vtp", "<VTKFile type=\"UnstructuredGrid\"></VTKFile>", "not a VTK XML PolyData" }),
  [](const ::testing::TestParamInfo<CorruptCase>& info) { return std::string(info.param.Name); });

TEST(ModelCorruptFiles, MissingFileIsReported)
{
  mrmltest::TemporaryDirectory dir;
  vtkSmartPointer<vtkMRMLModelNode> model = NewModel(MakeOctahedron());
  ReadOutcome r = ReadInto(model, dir.File("nowhere.vtk"));
  EXPECT_FALSE(r.Ok);
  EXPECT_NE(r.Error.find("does not exist"), std::string::npos) << r.Error;
  EXPECT_EQ(model->GetNumberOfPoints(), 6);
}

// VTK 9 writes legacy files as version 5.1 (OFFSETS/CONNECTIVITY) by default.
TEST(ModelStorage, ReadsLegacyVersion51)
{
  mrmltest::TemporaryDirectory dir;
  vtkSmartPointer<vtkPolyData> lps = MakeOctahedron(true);
  for (int type : { VTK_ASCII, VTK_BINARY })
  {
    std::string path = dir.File(type == VTK_ASCII ? "v51_ascii.vtk" : "v51_binary.vtk");
    vtkNew<vtkPolyDataWriter> writer;
    writer->SetInputData(lps);
    writer->SetFileName(path.c_str());
    writer->SetFileType(type);
    ASSERT_EQ(writer->Write(), 1);
    ASSERT_EQ(mrmltest::ReadFile(path).rfind("# vtk DataFile Version 5.1", 0), 0u);
    vtkNew<vtkMRMLModelNode> model;
    ReadOutcome r = ReadInto(model, path);
    ASSERT_TRUE(r.Ok) << r.Error;
    ASSERT_EQ(model->GetNumberOfPoints(), 6);
    for (vtkIdType i = 0; i < 6; ++i)
    {
      double a[3], b[3];
      lps->GetPoint(i, a);
      model->GetPolyData()->GetPoint(i, b);
      // VTK's ASCII writer keeps about 1e-6 relative precision; binary is exact.
      double tolerance = type == VTK_ASCII ? 1e-4 : 0.0;
      EXPECT_NEAR(b[0], -a[0], tolerance);
      EXPECT_NEAR(b[1], -a[1], tolerance);
      EXPECT_NEAR(b[2], a[2], tolerance);
    }
    EXPECT_EQ(model->GetPolyData()->GetNumberOfPolys(), 8);
  }
  // A 5.1 connectivity entry beyond the points is caught before VTK reads it.
  std::string bad = "# vtk DataFile Version 5.1\nx\nASCII\nDATASET POLYDATA\nPOINTS 3 float\n0 0 0 1 0 0 0 1 0\n"
                    "POLYGONS 2 3\nOFFSETS vtktypeint64\n0 3\nCONNECTIVITY vtktypeint64\n0 1 3\n";
  mrmltest::WriteFile(dir.File("bad51.vtk"), bad);
  vtkSmartPointer<vtkMRMLModelNode> model = NewModel(MakeOctahedron());
  ReadOutcome r = ReadInto(model, dir.File("bad51.vtk"));
  EXPECT_FALSE(r.Ok);
  EXPECT_NE(r.Error.find("refers to point 3"), std::string::npos) << r.Error;
  EXPECT_EQ(model->GetNumberOfPoints(), 6);
}

// Mutated copies of valid files: every read either gives checked data or a
// clear refusal; none may crash, hang or print.
TEST(ModelCorruptFiles, MutatedFilesNeverCrash)
{
  mrmltest::TemporaryDirectory dir;
  vtkSmartPointer<vtkMRMLModelNode> source = NewModel(MakeOctahedron());
  std::mt19937 rng(20240611);
  const int Trials = 150;
  int refused = 0;
  int read = 0;
  struct Variant
  {
    const char* Extension;
    bool Binary;
  };
  for (const Variant& v : { Variant{ ".vtk", true }, Variant{ ".vtk", false }, Variant{ ".vtp", true },
         Variant{ ".vtp", false }, Variant{ ".stl", true }, Variant{ ".stl", false }, Variant{ ".ply", true },
         Variant{ ".ply", false }, Variant{ ".obj", false } })
  {
    std::string original = dir.File(std::string("original") + v.Extension);
    vtkNew<vtkMRMLModelStorageNode> writer;
    writer->SetFileName(original);
    writer->SetUseCompression(v.Binary);
    ASSERT_TRUE(writer->WriteData(source)) << writer->GetErrorMessage();
    const std::string bytes = mrmltest::ReadFile(original);
    for (int trial = 0; trial < Trials; ++trial)
    {
      std::string mutated = bytes;
      if (trial % 3 == 0)
      {
        mutated.resize(rng() % mutated.size());
      }
      else
      {
        int flips = 1 + static_cast<int>(rng() % 8);
        for (int k = 0; k < flips; ++k)
        {
          char& c = mutated[rng() % mutated.size()];
          c = trial % 3 == 1 ? static_cast<char>(rng() & 0xff) : static_cast<char>("0123456789 -.e\n"[rng() % 15]);
        }
      }
      std::string path = dir.File(std::string("mutated") + v.Extension);
      mrmltest::WriteFile(path, mutated);
      vtkNew<vtkMRMLModelNode> model;
      ReadOutcome r = ReadInto(model, path);
      if (r.Ok)
      {
        ++read;
        ASSERT_GT(model->GetNumberOfPoints(), 0);
      }
      else
      {
        ++refused;
        EXPECT_FALSE(r.Error.empty());
        EXPECT_EQ(model->GetPolyData(), nullptr);
      }
    }
  }
  EXPECT_GT(refused, 0);
  EXPECT_EQ(read + refused, 9 * Trials);
}
