// `lapnav` as a user runs it: exit codes, messages, --json documents, and
// conversions whose coordinates are checked against the input files.
#include "MRMLTestUtilities.h"
#include "lapnavTestRunner.h"

#include "vtkMRMLModelNode.h"
#include "vtkMRMLModelStorageNode.h"

#include <vtkPoints.h>
#include <vtkPolyData.h>

#include <nlohmann/json.hpp>

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <fstream>
#include <set>
#include <cstdio>
#include <cstring>
#include <sys/wait.h>

using lapnavtest::Lapnav;
using lapnavtest::Q;
using lapnavtest::RunResult;

namespace
{

vtkSmartPointer<vtkMRMLModelNode> ReadModel(const std::string& path)
{
  auto model = vtkSmartPointer<vtkMRMLModelNode>::New();
  vtkNew<vtkMRMLModelStorageNode> storage;
  storage->SetFileName(path);
  EXPECT_TRUE(storage->ReadData(model)) << storage->GetErrorMessage();
  return model;
}
} // namespace

TEST(CLI, VersionHelpAndUsageErrors)
{
  mrmltest::TemporaryDirectory dir;
  RunResult v = Lapnav("--version", dir);
  EXPECT_EQ(v.ExitCode, 0);
  EXPECT_EQ(v.Out.rfind("lapnav ", 0), 0u) << v.Out;

  RunResult h = Lapnav("--help", dir);
  EXPECT_EQ(h.ExitCode, 0);
  EXPECT_NE(h.Out.find("scene info"), std::string::npos);
  EXPECT_NE(h.Out.find("convert"), std::string::npos);

  RunResult none = Lapnav("", dir);
  EXPECT_EQ(none.ExitCode, 2);

  RunResult unknown = Lapnav("frobnicate", dir);
  EXPECT_EQ(unknown.ExitCode, 2);
  EXPECT_NE(unknown.Err.find("unknown command 'frobnicate'"), std::string::npos) << unknown.Err;

  RunResult badOption = Lapnav("scene info x.mrml --bogus", dir);
  EXPECT_EQ(badOption.ExitCode, 2);
  EXPECT_NE(badOption.Err.find("unknown option --bogus"), std::string::npos) << badOption.Err;

  RunResult missingArg = Lapnav("convert only-one.vtk", dir);
  EXPECT_EQ(missingArg.ExitCode, 2);
  EXPECT_NE(missingArg.Err.find("Usage: lapnav convert"), std::string::npos) << missingArg.Err;
}

TEST(CLI, SceneInfoOnAMissingOrBrokenSceneIsAnError)
{
  mrmltest::TemporaryDirectory dir;
  RunResult missing = Lapnav("scene info " + Q(dir.File("nope.mrml")), dir);
  EXPECT_EQ(missing.ExitCode, 1);
  EXPECT_NE(missing.Err.find("nope.mrml"), std::string::npos) << missing.Err;

  mrmltest::WriteFile(dir.File("broken.mrml"), "<MRML>\n <Model id=\"m\" name=\"kidney\"\n");
  RunResult broken = Lapnav("scene info " + Q(dir.File("broken.mrml")), dir);
  EXPECT_EQ(broken.ExitCode, 1);
  EXPECT_NE(broken.Err.find("broken.mrml:"), std::string::npos) << broken.Err;
  EXPECT_NE(broken.Err.find("XML error"), std::string::npos) << broken.Err;
}

TEST(CLI, ConvertModelThroughStlLandsWhereSlicerPutsIt)
{
  LAPNAV_REQUIRE_SHARED_DATA(kidney, "sksvtk_kidney/kidney.vtk");
  mrmltest::TemporaryDirectory dir;
  RunResult toStl = Lapnav("convert " + Q(kidney) + " " + Q(dir.File("kidney.stl")) + " --json", dir);
  ASSERT_EQ(toStl.ExitCode, 0) << toStl.Err;
  nlohmann::json doc = nlohmann::json::parse(toStl.Out);
  EXPECT_EQ(doc["node"]["class"], "vtkMRMLModelNode");

  // The STL holds LPS (Slicer's default); the input, having no SPACE marker,
  // was LPS as well: raw STL vertices equal raw input vertices, and both read
  // back to the same RAS coordinates.
  std::string stl = mrmltest::ReadFile(dir.File("kidney.stl"));
  ASSERT_GT(stl.size(), 84u + 50u);
  EXPECT_NE(stl.substr(0, 80).find("SPACE=LPS"), std::string::npos) << stl.substr(0, 80);
  float firstVertex[3];
  std::memcpy(firstVertex, stl.data() + 84 + 12, sizeof(firstVertex));
  vtkSmartPointer<vtkMRMLModelNode> original = ReadModel(kidney);
  vtkPolyData* poly = original->GetPolyData();
  ASSERT_NE(poly, nullptr);
  // The first triangle's first vertex, in RAS, negated in x and y, is the raw STL value.
  vtkIdType npts;
  const vtkIdType* ids;
  poly->GetPolys()->InitTraversal();
  ASSERT_TRUE(poly->GetPolys()->GetNextCell(npts, ids));
  double ras[3];
  poly->GetPoint(ids[0], ras);
  EXPECT_NEAR(firstVertex[0], -ras[0], 1e-4);
  EXPECT_NEAR(firstVertex[1], -ras[1], 1e-4);
  EXPECT_NEAR(firstVertex[2], ras[2], 1e-4);

  RunResult back = Lapnav("convert " + Q(dir.File("kidney.stl")) + " " + Q(dir.File("kidney.vtp")), dir);
  ASSERT_EQ(back.ExitCode, 0) << back.Err;
  vtkSmartPointer<vtkMRMLModelNode> roundTrip = ReadModel(dir.File("kidney.vtp"));
  double bo[6], br[6];
  original->GetRASBounds(bo);
  roundTrip->GetRASBounds(br);
  for (int i = 0; i < 6; ++i)
  {
    EXPECT_NEAR(bo[i], br[i], 1e-4);
  }
}

TEST(CLI, ConvertRefusesWhatItCannotReadOrWrite)
{
  mrmltest::TemporaryDirectory dir;
  mrmltest::WriteFile(dir.File("garbage.vtk"), "# vtk DataFile Version 4.2\nnot really\nASCII\nDATASET POLYDATA\nPOINTS 5 float\n1 2\n");
  RunResult bad = Lapnav("convert " + Q(dir.File("garbage.vtk")) + " " + Q(dir.File("out.stl")), dir);
  EXPECT_EQ(bad.ExitCode, 1);
  EXPECT_NE(bad.Err.find("garbage.vtk"), std::string::npos) << bad.Err;
  EXPECT_FALSE(std::ifstream(dir.File("out.stl")).good());

  RunResult missing = Lapnav("convert " + Q(dir.File("absent.vtk")) + " " + Q(dir.File("out.stl")), dir);
  EXPECT_EQ(missing.ExitCode, 1);
  EXPECT_NE(missing.Err.find("does not exist"), std::string::npos) << missing.Err;

  mrmltest::WriteFile(dir.File("points.xyz"), "1 2 3\n4 5 6\n7 8 9\n");
  RunResult noWriter = Lapnav("convert " + Q(dir.File("points.xyz")) + " " + Q(dir.File("points.nii.gz")), dir);
  EXPECT_EQ(noWriter.ExitCode, 1);
  EXPECT_NE(noWriter.Err.find("no storage node writes"), std::string::npos) << noWriter.Err;
}

TEST(CLI, ConvertsMarkupsBetweenJsonAndFcsv)
{
  mrmltest::TemporaryDirectory dir;
  mrmltest::WriteFile(dir.File("pts.fcsv"),
    "# Markups fiducial file version = 4.11\n# CoordinateSystem = LPS\n"
    "# columns = id,x,y,z,ow,ox,oy,oz,vis,sel,lock,label,desc,associatedNodeID\n"
    "p1,1.5,-2.25,3,0,0,0,1,1,1,0,F-1,,\np2,10,20,30,0,0,0,1,1,1,0,F-2,,\n");
  RunResult r = Lapnav("convert " + Q(dir.File("pts.fcsv")) + " " + Q(dir.File("pts.mrk.json")), dir);
  ASSERT_EQ(r.ExitCode, 0) << r.Err;
  nlohmann::json j = nlohmann::json::parse(mrmltest::ReadFile(dir.File("pts.mrk.json")));
  auto& m = j["markups"][0];
  ASSERT_EQ(m["controlPoints"].size(), 2u);
  // Both files are LPS: the numbers survive unchanged.
  std::string cs = m["coordinateSystem"];
  double sign = cs == "LPS" ? 1.0 : -1.0;
  EXPECT_NEAR(m["controlPoints"][0]["position"][0].get<double>(), sign * 1.5, 1e-9);
  EXPECT_NEAR(m["controlPoints"][0]["position"][1].get<double>(), sign * -2.25, 1e-9);
  EXPECT_NEAR(m["controlPoints"][0]["position"][2].get<double>(), 3.0, 1e-9);
  EXPECT_EQ(m["controlPoints"][1]["label"], "F-2");
}

TEST(Demo, SampleSceneRoundTripIsIdenticalAndReopens)
{
  LAPNAV_REQUIRE_SHARED_DATA(ct, "totalseg_ct/example_ct.nii.gz");
  mrmltest::TemporaryDirectory dir;
  std::string outDir = dir.File("demo");
  RunResult demo = Lapnav("demo --json --out " + Q(outDir), dir);
  ASSERT_EQ(demo.ExitCode, 0) << demo.Err << demo.Out;
  nlohmann::json d = nlohmann::json::parse(demo.Out);
  for (const char* what : { "folder", "bundle" })
  {
    SCOPED_TRACE(what);
    EXPECT_TRUE(d[what]["identical"].get<bool>()) << d[what].dump(2);
    EXPECT_LE(d[what]["maxCoordinateDifferenceMm"].get<double>(), 1e-6);
    EXPECT_EQ(d[what]["maxVoxelDifference"].get<double>(), 0.0);
    EXPECT_GE(d[what]["nodesCompared"].get<int>(), 10);
  }

  RunResult info = Lapnav("scene info --json " + Q(outDir + "/scene.mrml"), dir);
  ASSERT_EQ(info.ExitCode, 0) << info.Err;
  nlohmann::json s = nlohmann::json::parse(info.Out);
  std::set<std::string> tags;
  for (auto& n : s["nodes"])
  {
    tags.insert(n["tag"].get<std::string>());
  }
  for (const char* tag : { "Volume", "Segmentation", "Model", "MarkupsFiducial", "LinearTransform", "BSplineTransform",
         "PointCloud" })
  {
    EXPECT_TRUE(tags.count(tag)) << tag;
  }
  // World -> ModelToTracker -> KidneyDeformation -> kidney.
  bool found = false;
  for (auto& top : s["hierarchy"])
  {
    if (top["name"] == "ModelToTracker")
    {
      for (auto& child : top["children"])
      {
        if (child["name"] == "KidneyDeformation")
        {
          ASSERT_EQ(child["children"].size(), 1u);
          EXPECT_EQ(child["children"][0]["name"], "kidney");
          found = true;
        }
      }
    }
  }
  EXPECT_TRUE(found) << s["hierarchy"].dump(2);
  EXPECT_GE(s["dataFiles"].size(), 7u);

  // The simulated OR session is in the scene: re-running it from the saved
  // recordings gives the TRE the demo printed.
  EXPECT_TRUE(tags.count("ScriptedModule"));
  ASSERT_TRUE(d.contains("session")) << demo.Out;
  ASSERT_EQ(d["session"]["targets"].size(), 8u);
  EXPECT_TRUE(mrmltest::ReadFile(d["report"].get<std::string>()).find("TRE SR") != std::string::npos);
  RunResult rerun = Lapnav("run --json " + Q(outDir + "/scene.mrml"), dir);
  ASSERT_EQ(rerun.ExitCode, 0) << rerun.Err;
  nlohmann::json m = nlohmann::json::parse(rerun.Out)["metrics"];
  for (const char* registration : { "initialAlignment", "primary", "secondary" })
  {
    SCOPED_TRACE(registration);
    ASSERT_EQ(m["tre"][registration].size(), 8u);
    for (size_t i = 0; i < 8; ++i)
    {
      EXPECT_NEAR(m["tre"][registration][i].get<double>(), d["session"]["tre"][registration][i].get<double>(), 1e-6);
    }
  }
}

TEST(CLI, ConvertPicksTheNodeTheFormatsMean)
{
  LAPNAV_REQUIRE_SHARED_DATA(ct, "totalseg_ct/example_ct.nii.gz");
  LAPNAV_REQUIRE_SHARED_DATA(kidney, "sksvtk_kidney/kidney.vtk");
  mrmltest::TemporaryDirectory dir;
  struct Case
  {
    std::string In, Out, ExpectedClass;
  };
  const Case cases[] = {
    { ct, "ct.nrrd", "vtkMRMLScalarVolumeNode" },        // a CT is not a label map
    { ct, "ct.seg.nrrd", "vtkMRMLSegmentationNode" },    // the longer extension wins
    { kidney, "kidney.ply", "vtkMRMLModelNode" },        // a mesh stays a model
    { kidney, "kidney.xyz", "vtkMRMLPointCloudNode" },   // unless the format holds only points
  };
  for (const Case& c : cases)
  {
    SCOPED_TRACE(c.Out);
    RunResult r = Lapnav("convert --json " + Q(c.In) + " " + Q(dir.File(c.Out)), dir);
    ASSERT_EQ(r.ExitCode, 0) << r.Err;
    nlohmann::json j = nlohmann::json::parse(r.Out);
    EXPECT_EQ(j["node"]["class"], c.ExpectedClass);
  }
  // 8905 lines of coordinates, LPS like the input, after one comment line at most.
  std::string xyz = mrmltest::ReadFile(dir.File("kidney.xyz"));
  size_t lines = static_cast<size_t>(std::count(xyz.begin(), xyz.end(), '\n'));
  EXPECT_GE(lines, 8905u);
  EXPECT_LE(lines, 8907u);
}
