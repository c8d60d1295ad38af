// Point clouds: the node's accessors, its storage as .vtp, .ply and plain
// text with the LPS/RAS convention, refusal of bad text files, hardening and
// scene save/load.
#include "MRMLTestUtilities.h"

#include "vtkMRMLLinearTransformNode.h"
#include "vtkMRMLModelNode.h"
#include "vtkMRMLPointCloudNode.h"
#include "vtkMRMLPointCloudStorageNode.h"
#include "vtkMRMLScene.h"

#include <vtkCallbackCommand.h>
#include <vtkCellArray.h>
#include <vtkDoubleArray.h>
#include <vtkFloatArray.h>
#include <vtkNew.h>
#include <vtkPointData.h>
#include <vtkPoints.h>
#include <vtkPolyData.h>
#include <vtkTransform.h>
#include <vtkUnsignedCharArray.h>

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <random>
#include <sstream>
#include <vector>

namespace fs = std::filesystem;

namespace
{
// A pointer trace: points 2 mm apart on a curve, 20 Hz timestamps.
vtkSmartPointer<vtkMRMLPointCloudNode> MakeTrace(int n, bool withNormals, bool withColors)
{
  vtkSmartPointer<vtkMRMLPointCloudNode> cloud = vtkSmartPointer<vtkMRMLPointCloudNode>::New();
  for (int i = 0; i < n; ++i)
  {
    double t = 1700000000.125 + 0.05 * i; // seconds since the epoch: doubles matter
    cloud->AddPoint(-31.4159265358979 + 2.0 * i, 12.345678901234 + std::sin(0.1 * i), 101.25 - 0.003 * i * i, t);
  }
  if (withNormals)
  {
    vtkNew<vtkDoubleArray> normals;
    normals->SetNumberOfComponents(3);
    for (int i = 0; i < n; ++i)
    {
      double a = 0.2 * i;
      normals->InsertNextTuple3(std::cos(a) * 0.6, std::sin(a) * 0.6, 0.8);
    }
    EXPECT_TRUE(cloud->SetNormals(normals));
  }
  if (withColors)
  {
    vtkNew<vtkUnsignedCharArray> colors;
    colors->SetNumberOfComponents(3);
    for (int i = 0; i < n; ++i)
    {
      colors->InsertNextTuple3((37 * i) % 256, (91 * i + 5) % 256, 255 - i % 256);
    }
    EXPECT_TRUE(cloud->SetColors(colors));
  }
  return cloud;
}

bool Read(vtkMRMLPointCloudNode* cloud, const std::string& path, std::string& error,
  vtkMRMLPointCloudStorageNode* storage = nullptr)
{
  vtkNew<vtkMRMLPointCloudStorageNode> fresh;
  vtkMRMLPointCloudStorageNode* s = storage ? storage : fresh.GetPointer();
  s->SetFileName(path);
  bool ok = s->ReadData(cloud);
  error = s->GetErrorMessage();
  return ok;
}

std::vector<std::vector<double>> DataLines(const std::string& text)
{
  std::vector<std::vector<double>> rows;
  std::istringstream in(text);
  std::string line;
  while (std::getline(in, line))
  {
    if (line.empty() || line[0] == '#')
    {
      continue;
    }
    std::istringstream ss(line);
    std::vector<double> row;
    double v;
    while (ss >> v)
    {
      row.push_back(v);
    }
    rows.push_back(row);
  }
  return rows;
}
} // namespace

TEST(PointCloudNode, AddPointKeepsArraysAndVertexCellsInStep)
{
  vtkNew<vtkMRMLPointCloudNode> cloud;
  int errors = 0;
  vtkNew<vtkCallbackCommand> countErrors;
  countErrors->SetClientData(&errors);
  countErrors->SetCallback([](vtkObject*, unsigned long, void* c, void*) { ++*static_cast<int*>(c); });
  cloud->AddObserver(vtkCommand::ErrorEvent, countErrors);
  EXPECT_STREQ(cloud->GetNodeTagName(), "PointCloud");
  EXPECT_EQ(cloud->GetDefaultStorageNodeClassName(), "vtkMRMLPointCloudStorageNode");
  EXPECT_FALSE(cloud->HasDataToStore());
  EXPECT_EQ(cloud->GetPoints(), nullptr);
  EXPECT_TRUE(std::isnan(cloud->GetTimestamp(0)));

  EXPECT_EQ(cloud->AddPoint(1, 2, 3, 10.0), 0);
  EXPECT_EQ(cloud->AddPoint(4, 5, 6, 10.5), 1);
  EXPECT_EQ(cloud->GetNumberOfPoints(), 2);
  EXPECT_EQ(cloud->GetPolyData()->GetNumberOfVerts(), 2);
  EXPECT_TRUE(cloud->HasDataToStore());
  EXPECT_DOUBLE_EQ(cloud->GetTimestamp(1), 10.5);
  double p[3];
  ASSERT_TRUE(cloud->GetPoint(1, p));
  EXPECT_EQ(p[0], 4);
  EXPECT_EQ(p[2], 6);
  EXPECT_FALSE(cloud->GetPoint(2, p));

  vtkNew<vtkUnsignedCharArray> colors;
  colors->SetNumberOfComponents(3);
  colors->InsertNextTuple3(255, 0, 0);
  EXPECT_FALSE(cloud->SetColors(colors)); // one colour for two points
  EXPECT_EQ(errors, 1);
  colors->InsertNextTuple3(0, 255, 0);
  ASSERT_TRUE(cloud->SetColors(colors));
  EXPECT_EQ(cloud->GetColors()->GetNumberOfTuples(), 2);

  // A new point gets a zero colour and keeps the timestamps aligned.
  cloud->AddPoint(7, 8, 9, 11.0);
  ASSERT_NE(cloud->GetColors(), nullptr);
  EXPECT_EQ(cloud->GetColors()->GetNumberOfTuples(), 3);
  EXPECT_EQ(cloud->GetColors()->GetValue(6), 0);
  EXPECT_EQ(cloud->GetTimestamps()->GetNumberOfTuples(), 3);
  EXPECT_DOUBLE_EQ(cloud->GetTimestamp(2), 11.0);
  EXPECT_EQ(cloud->GetPolyData()->GetNumberOfCells(), 3);

  vtkNew<vtkDoubleArray> wrong;
  wrong->SetNumberOfTuples(2);
  EXPECT_FALSE(cloud->SetTimestamps(wrong));
  EXPECT_EQ(errors, 2);
  EXPECT_DOUBLE_EQ(cloud->GetTimestamp(2), 11.0);

  // SetPoints replaces everything; arrays that no longer fit are dropped.
  vtkNew<vtkPoints> pts;
  pts->InsertNextPoint(0, 0, 0);
  cloud->SetPoints(pts);
  EXPECT_EQ(cloud->GetNumberOfPoints(), 1);
  EXPECT_EQ(cloud->GetColors(), nullptr);
  EXPECT_EQ(cloud->GetTimestamps(), nullptr);
  EXPECT_EQ(cloud->GetPolyData()->GetNumberOfVerts(), 1);
  cloud->RemoveAllPoints();
  EXPECT_EQ(cloud->GetNumberOfPoints(), 0);
  EXPECT_FALSE(cloud->HasDataToStore());
}

TEST(PointCloudNode, IsFoundAmongModels)
{
  vtkNew<vtkMRMLScene> scene;
  vtkNew<vtkMRMLModelNode> model;
  vtkNew<vtkMRMLPointCloudNode> cloud;
  scene->AddNode(model);
  scene->AddNode(cloud);
  // Documented: a point cloud is a model.
  EXPECT_EQ(scene->GetNodesByClass("vtkMRMLModelNode").size(), 2u);
  EXPECT_EQ(scene->GetNodesByClass("vtkMRMLPointCloudNode").size(), 1u);
  EXPECT_EQ(vtkMRMLScene::GetClassNameByTag("PointCloud"), "vtkMRMLPointCloudNode");
  EXPECT_EQ(vtkMRMLScene::GetClassNameByTag("PointCloudStorage"), "vtkMRMLPointCloudStorageNode");
}

TEST(PointCloudNode, CopyIsDeepAndKeepsTimestamps)
{
  vtkSmartPointer<vtkMRMLPointCloudNode> source = MakeTrace(5, true, true);
  vtkNew<vtkMRMLPointCloudNode> copy;
  copy->Copy(source);
  source->GetTimestamps()->SetValue(0, -1);
  source->GetPoints()->SetPoint(0, 9, 9, 9);
  EXPECT_DOUBLE_EQ(copy->GetTimestamp(0), 1700000000.125);
  double p[3];
  copy->GetPoint(0, p);
  EXPECT_DOUBLE_EQ(p[0], -31.4159265358979);
  EXPECT_NE(copy->GetNormals(), nullptr);
  EXPECT_NE(copy->GetColors(), nullptr);
}

TEST(PointCloudNode, HardenKeepsWorldCoordinatesAndTimestamps)
{
  vtkNew<vtkMRMLScene> scene;
  vtkNew<vtkMRMLLinearTransformNode> stylusToTracker;
  vtkNew<vtkTransform> tr;
  tr->Translate(100, -50, 25);
  tr->RotateY(30);
  stylusToTracker->SetMatrixTransformToParent(tr->GetMatrix());
  scene->AddNode(stylusToTracker);
  vtkSmartPointer<vtkMRMLPointCloudNode> cloud = MakeTrace(20, false, false);
  scene->AddNode(cloud);
  ASSERT_TRUE(cloud->SetAndObserveTransformNodeID(stylusToTracker->GetID()));
  std::vector<std::array<double, 3>> world;
  for (vtkIdType i = 0; i < cloud->GetNumberOfPoints(); ++i)
  {
    std::array<double, 3> q;
    tr->TransformPoint(cloud->GetPolyData()->GetPoint(i), q.data());
    world.push_back(q);
  }
  ASSERT_TRUE(cloud->HardenTransform());
  for (vtkIdType i = 0; i < cloud->GetNumberOfPoints(); ++i)
  {
    double p[3];
    cloud->GetPoint(i, p);
    for (int c = 0; c < 3; ++c)
    {
      EXPECT_NEAR(p[c], world[static_cast<size_t>(i)][static_cast<size_t>(c)], 1e-9);
    }
  }
  EXPECT_DOUBLE_EQ(cloud->GetTimestamp(19), 1700000000.125 + 0.05 * 19);
  EXPECT_EQ(cloud->GetPolyData()->GetNumberOfVerts(), 20);
}

struct CloudFormat
{
  const char* Extension;
  bool Binary;
  bool KeepsNormals;
  bool KeepsColors;
  bool KeepsTimestamps;
};

class PointCloudRoundTrip : public ::testing::TestWithParam<CloudFormat>
{
};

TEST_P(PointCloudRoundTrip, PointsAndKeptArraysSurvive)
{
  const CloudFormat& f = GetParam();
  mrmltest::TemporaryDirectory dir;
  std::string path = dir.File(std::string("trace") + f.Extension);
  vtkSmartPointer<vtkMRMLPointCloudNode> cloud = MakeTrace(237, true, true);
  vtkNew<vtkMRMLPointCloudStorageNode> writer;
  writer->SetFileName(path);
  writer->SetUseCompression(f.Binary);
  ASSERT_TRUE(writer->WriteData(cloud)) << writer->GetErrorMessage();

  vtkNew<vtkMRMLPointCloudNode> back;
  std::string error;
  ASSERT_TRUE(Read(back, path, error)) << error;
  ASSERT_EQ(back->GetNumberOfPoints(), 237);
  EXPECT_EQ(back->GetPolyData()->GetNumberOfVerts(), 237);
  EXPECT_EQ(back->GetPolyData()->GetNumberOfPolys(), 0);
  for (vtkIdType i = 0; i < 237; ++i)
  {
    double a[3], b[3];
    cloud->GetPoint(i, a);
    back->GetPoint(i, b);
    for (int c = 0; c < 3; ++c)
    {
      EXPECT_NEAR(a[c], b[c], 1e-6) << "point " << i;
    }
  }
  ASSERT_EQ(back->GetNormals() != nullptr, f.KeepsNormals);
  ASSERT_EQ(back->GetColors() != nullptr, f.KeepsColors);
  ASSERT_EQ(back->GetTimestamps() != nullptr, f.KeepsTimestamps);
  for (vtkIdType i = 0; i < 237; ++i)
  {
    if (f.KeepsNormals)
    {
      double a[3], b[3];
      cloud->GetNormals()->GetTuple(i, a);
      back->GetNormals()->GetTuple(i, b);
      for (int c = 0; c < 3; ++c)
      {
        EXPECT_NEAR(a[c], b[c], 1e-6);
      }
    }
    if (f.KeepsColors)
    {
      for (int c = 0; c < 3; ++c)
      {
        EXPECT_EQ(cloud->GetColors()->GetValue(3 * i + c), back->GetColors()->GetValue(3 * i + c));
      }
    }
    if (f.KeepsTimestamps)
    {
      EXPECT_EQ(cloud->GetTimestamp(i), back->GetTimestamp(i));
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Formats, PointCloudRoundTrip,
  ::testing::Values(CloudFormat{ ".vtp", true, true, true, true }, CloudFormat{ ".vtp", false, true, true, true },
    CloudFormat{ ".ply", true, true, true, true }, CloudFormat{ ".ply", false, true, true, true },
    CloudFormat{ ".xyz", false, true, false, false }, CloudFormat{ ".txt", false, true, false, false }),
  [](const ::testing::TestParamInfo<CloudFormat>& info) {
    return std::string(info.param.Extension + 1) + (info.param.Binary ? "Binary" : "Text");
  });

TEST(PointCloudStorage, TextFilesAreLpsByDefault)
{
  mrmltest::TemporaryDirectory dir;
  vtkSmartPointer<vtkMRMLPointCloudNode> cloud = MakeTrace(4, false, false);
  vtkNew<vtkMRMLPointCloudStorageNode> storage;
  storage->SetFileName(dir.File("trace.xyz"));
  ASSERT_TRUE(storage->WriteData(cloud)) << storage->GetErrorMessage();
  std::string text = mrmltest::ReadFile(dir.File("trace.xyz"));
  EXPECT_NE(text.find("SPACE=LPS"), std::string::npos) << text;
  std::vector<std::vector<double>> rows = DataLines(text);
  ASSERT_EQ(rows.size(), 4u);
  for (size_t i = 0; i < rows.size(); ++i)
  {
    double p[3];
    cloud->GetPoint(static_cast<vtkIdType>(i), p);
    ASSERT_EQ(rows[i].size(), 3u);
    EXPECT_EQ(rows[i][0], -p[0]);
    EXPECT_EQ(rows[i][1], -p[1]);
    EXPECT_EQ(rows[i][2], p[2]);
  }

  // Written in RAS on request: the numbers are the in-memory ones.
  storage->SetCoordinateSystemToRAS();
  storage->SetFileName(dir.File("trace_ras.txt"));
  ASSERT_TRUE(storage->WriteData(cloud));
  rows = DataLines(mrmltest::ReadFile(dir.File("trace_ras.txt")));
  double p0[3];
  cloud->GetPoint(0, p0);
  EXPECT_EQ(rows[0][0], p0[0]);
  EXPECT_EQ(rows[0][1], p0[1]);
}

TEST(PointCloudStorage, UnmarkedTextFollowsTheNodeAndMarkersWin)
{
  mrmltest::TemporaryDirectory dir;
  // numpy.savetxt-style: no marker, space separated, one comment.
  mrmltest::WriteFile(dir.File("plain.txt"), "# stylus tip positions\n1.5 -2 3\n4 5 6.25\n\n");
  mrmltest::WriteFile(dir.File("ras.txt"), "# SPACE=RAS\n1.5 -2 3\n4 5 6.25\n");
  mrmltest::WriteFile(dir.File("normals.xyz"), "1,2,3,0,0,1\n4,5,6,0,1,0\n");
  std::string error;

  vtkNew<vtkMRMLPointCloudNode> cloud;
  ASSERT_TRUE(Read(cloud, dir.File("plain.txt"), error)) << error;
  double p[3];
  cloud->GetPoint(0, p);
  EXPECT_EQ(p[0], -1.5);
  EXPECT_EQ(p[1], 2);
  EXPECT_EQ(p[2], 3);
  EXPECT_EQ(cloud->GetNumberOfPoints(), 2);

  vtkNew<vtkMRMLPointCloudStorageNode> rasNode;
  rasNode->SetCoordinateSystemToRAS();
  ASSERT_TRUE(Read(cloud, dir.File("plain.txt"), error, rasNode)) << error;
  cloud->GetPoint(0, p);
  EXPECT_EQ(p[0], 1.5);

  ASSERT_TRUE(Read(cloud, dir.File("ras.txt"), error)) << error;
  cloud->GetPoint(1, p);
  EXPECT_EQ(p[0], 4);
  EXPECT_EQ(p[1], 5);

  ASSERT_TRUE(Read(cloud, dir.File("normals.xyz"), error)) << error;
  ASSERT_NE(cloud->GetNormals(), nullptr);
  double n[3];
  cloud->GetNormals()->GetTuple(1, n);
  EXPECT_EQ(n[0], 0);
  EXPECT_EQ(n[1], -1); // normals change sign with the points
  EXPECT_EQ(n[2], 0);
}

struct BadText
{
  const char* Name;
  const char* Content;
  const char* Phrase;
};

class PointCloudBadText : public ::testing::TestWithParam<BadText>
{
};

TEST_P(PointCloudBadText, RefusedNamingTheLineAndNodeUnchanged)
{
  mrmltest::TemporaryDirectory dir;
  std::string path = dir.File("bad.xyz");
  mrmltest::WriteFile(path, GetParam().Content);
  vtkSmartPointer<vtkMRMLPointCloudNode> cloud = MakeTrace(3, false, false);
  vtkPolyData* before = cloud->GetPolyData();
  std::string error;
  EXPECT_FALSE(Read(cloud, path, error));
  EXPECT_NE(error.find(GetParam().Phrase), std::string::npos) << error;
  EXPECT_EQ(cloud->GetPolyData(), before);
  EXPECT_EQ(cloud->GetNumberOfPoints(), 3);
}

INSTANTIATE_TEST_SUITE_P(Cases, PointCloudBadText,
  ::testing::Values(BadText{ "TwoColumns", "1 2 3\n4 5 6\n7 8\n", "line 3: expected 3 columns" },
    BadText{ "MixedColumns", "# header\n1 2 3\n1 2 3 0 0 1\n", "line 3: has 6 columns, but earlier lines have 3" },
    BadText{ "NotANumber", "1 2 3\n4 five 6\n", "line 2: 'five' is not a number" },
    BadText{ "NaN", "1 2 3\nnan 2 3\n", "line 2: non-finite value" },
    BadText{ "OnlyComments", "# nothing here\n\n", "holds no points" }, BadText{ "Empty", "", "the file is empty" }),
  [](const ::testing::TestParamInfo<BadText>& info) { return std::string(info.param.Name); });

TEST(PointCloudStorage, MeshFileBecomesVerticesOnly)
{
  mrmltest::TemporaryDirectory dir;
  mrmltest::WriteFile(dir.File("mesh.ply"),
    "ply\nformat ascii 1.0\ncomment SPACE=RAS\nelement vertex 3\nproperty float x\nproperty float y\n"
    "property float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n"
    "3 0 1 2\n");
  vtkNew<vtkMRMLPointCloudNode> cloud;
  std::string error;
  ASSERT_TRUE(Read(cloud, dir.File("mesh.ply"), error)) << error;
  EXPECT_EQ(cloud->GetNumberOfPoints(), 3);
  EXPECT_EQ(cloud->GetPolyData()->GetNumberOfPolys(), 0);
  EXPECT_EQ(cloud->GetPolyData()->GetNumberOfVerts(), 3);
  double p[3];
  cloud->GetPoint(1, p);
  EXPECT_EQ(p[0], 1); // marked RAS: not negated
}

TEST(PointCloudScene, SaveAndLoadKeepsTimestampsAndColours)
{
  mrmltest::TemporaryDirectory dir;
  std::string scenePath = dir.File("scene.mrml");
  vtkSmartPointer<vtkMRMLPointCloudNode> cloud = MakeTrace(200, false, true);
  cloud->SetName("surface trace");
  {
    vtkNew<vtkMRMLScene> scene;
    scene->AddNode(cloud);
    cloud->CreateDefaultDisplayNodes();
    ASSERT_TRUE(scene->Commit(scenePath)) << scene->GetErrorMessage();
    ASSERT_NE(cloud->GetStorageNode(), nullptr);
    EXPECT_STREQ(cloud->GetStorageNode()->GetClassName(), "vtkMRMLPointCloudStorageNode");
  }
  EXPECT_TRUE(fs::exists(dir.File("surface_trace.vtp")));
  std::string xml = mrmltest::ReadFile(scenePath);
  EXPECT_NE(xml.find("<PointCloudStorage"), std::string::npos) << xml;

  vtkNew<vtkMRMLScene> loaded;
  ASSERT_TRUE(loaded->Connect(scenePath)) << loaded->GetErrorMessage();
  auto* back = vtkMRMLPointCloudNode::SafeDownCast(loaded->GetFirstNodeByClass("vtkMRMLPointCloudNode"));
  ASSERT_NE(back, nullptr);
  ASSERT_EQ(back->GetNumberOfPoints(), 200);
  ASSERT_NE(back->GetColors(), nullptr);
  for (vtkIdType i = 0; i < 200; ++i)
  {
    double a[3], b[3];
    cloud->GetPoint(i, a);
    back->GetPoint(i, b);
    for (int c = 0; c < 3; ++c)
    {
      EXPECT_NEAR(a[c], b[c], 1e-9);
    }
    EXPECT_EQ(back->GetTimestamp(i), cloud->GetTimestamp(i));
    EXPECT_EQ(back->GetColors()->GetValue(3 * i + 1), cloud->GetColors()->GetValue(3 * i + 1));
  }
  EXPECT_NE(back->GetDisplayNode(), nullptr);
}

// Mutated copies of valid point files: a checked cloud or a clear refusal.
TEST(PointCloudStorage, MutatedFilesNeverCrash)
{
  mrmltest::TemporaryDirectory dir;
  vtkSmartPointer<vtkMRMLPointCloudNode> source = MakeTrace(40, true, true);
  std::mt19937 rng(99);
  const int Trials = 150;
  int outcomes = 0;
  for (const char* ext : { ".vtp", ".ply", ".xyz" })
  {
    for (bool binary : { true, false })
    {
      std::string original = dir.File(std::string("original") + ext);
      vtkNew<vtkMRMLPointCloudStorageNode> writer;
      writer->SetFileName(original);
      writer->SetUseCompression(binary);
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
          for (int k = 0; k < 1 + static_cast<int>(rng() % 6); ++k)
          {
            char c = trial % 3 == 1 ? static_cast<char>(rng() & 0xff) : "0123456789 -.e\n,"[rng() % 16];
            mutated[rng() % mutated.size()] = c;
          }
        }
        std::string path = dir.File(std::string("mutated") + ext);
        mrmltest::WriteFile(path, mutated);
        vtkNew<vtkMRMLPointCloudNode> cloud;
        std::string error;
        if (Read(cloud, path, error))
        {
          EXPECT_GT(cloud->GetNumberOfPoints(), 0);
          EXPECT_EQ(cloud->GetPolyData()->GetNumberOfVerts(), cloud->GetNumberOfPoints());
        }
        else
        {
          EXPECT_FALSE(error.empty());
          EXPECT_EQ(cloud->GetPolyData(), nullptr);
        }
        ++outcomes;
      }
    }
  }
  EXPECT_EQ(outcomes, 6 * Trials);
}
