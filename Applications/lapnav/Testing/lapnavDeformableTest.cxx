// `lapnav register ffd` as a user runs it: a known smooth deformation of a
// point lattice is undone, the written ITK transform reads back and maps the
// model onto the deformed one; refusals exit 1, usage errors exit 2.
#include "MRMLTestUtilities.h"
#include "lapnavTestRunner.h"

#include "vtkMRMLBSplineTransformNode.h"
#include "vtkMRMLModelNode.h"
#include "vtkMRMLModelStorageNode.h"
#include "vtkMRMLTransformStorageNode.h"

#include <vtkAbstractTransform.h>
#include <vtkNew.h>
#include <vtkPoints.h>
#include <vtkPolyData.h>

#include <Eigen/Core>

#include <nlohmann/json.hpp>

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <vector>

using lapnavtest::Lapnav;
using lapnavtest::Q;

namespace
{
std::vector<Eigen::Vector3d> Lattice()
{
  std::vector<Eigen::Vector3d> points;
  for (int k = 0; k < 8; ++k)
    for (int j = 0; j < 8; ++j)
      for (int i = 0; i < 8; ++i)
        points.emplace_back(-14 + 4.0 * i, 3 + 4.0 * j, 40 + 4.0 * k);
  return points;
}

// A Gaussian push of 1.5 mm (sigma 8 mm) at the lattice centre.
Eigen::Vector3d Deform(const Eigen::Vector3d& p)
{
  const Eigen::Vector3d centre(0, 17, 54);
  return p + Eigen::Vector3d(0.4, -0.2, 1.5) * std::exp(-(p - centre).squaredNorm() / (2 * 64.0));
}

void WriteCloud(const std::string& path, const std::vector<Eigen::Vector3d>& points)
{
  vtkNew<vtkPoints> vtkpoints;
  vtkpoints->SetDataTypeToDouble();
  for (const auto& p : points)
    vtkpoints->InsertNextPoint(p.data());
  vtkNew<vtkPolyData> polyData;
  polyData->SetPoints(vtkpoints);
  vtkNew<vtkMRMLModelNode> node;
  node->SetAndObservePolyData(polyData);
  vtkNew<vtkMRMLModelStorageNode> storage;
  ASSERT_TRUE(storage->WriteDataToPath(node, path)) << storage->GetErrorMessage();
}
} // namespace

TEST(DeformableCLI, FfdUndoesAKnownDeformationAndWritesIt)
{
  mrmltest::TemporaryDirectory dir;
  const std::vector<Eigen::Vector3d> moving = Lattice();
  std::vector<Eigen::Vector3d> fixed;
  for (const auto& p : moving)
    fixed.push_back(Deform(p));
  WriteCloud(dir.File("model.vtp"), moving);
  WriteCloud(dir.File("cloud.vtp"), fixed);
  const auto run = Lapnav("register ffd --moving " + Q(dir.File("model.vtp")) + " --fixed " +
      Q(dir.File("cloud.vtp")) + " --control-points 8 --out " + Q(dir.File("B.h5")) + " --json",
    dir);
  ASSERT_EQ(run.ExitCode, 0) << run.Err;
  const nlohmann::json doc = nlohmann::json::parse(run.Out);
  EXPECT_EQ(doc["movingPoints"], 512);
  EXPECT_EQ(doc["gridSize"][0], 8);
  EXPECT_GT(doc["relativeRmseReduction"].get<double>(), 0.8);
  EXPECT_GT(doc["minimumJacobianDeterminant"].get<double>(), 0.0);

  vtkNew<vtkMRMLBSplineTransformNode> node;
  vtkNew<vtkMRMLTransformStorageNode> storage;
  ASSERT_TRUE(storage->ReadDataFromPath(node, dir.File("B.h5")));
  double worstBefore = 0;
  double worstAfter = 0;
  for (size_t i = 0; i < moving.size(); ++i)
  {
    double in[3] = { moving[i].x(), moving[i].y(), moving[i].z() };
    double out[3];
    node->GetTransformToParent()->TransformPoint(in, out);
    worstBefore = std::max(worstBefore, (moving[i] - fixed[i]).norm());
    worstAfter = std::max(worstAfter, (Eigen::Vector3d(out[0], out[1], out[2]) - fixed[i]).norm());
  }
  EXPECT_GT(worstBefore, 1.4);
  EXPECT_LT(worstAfter, 0.3) << "true error at every lattice point after FFD";

  const auto text = Lapnav("register ffd --moving " + Q(dir.File("model.vtp")) + " --fixed " +
      Q(dir.File("cloud.vtp")) + " --control-points 8 --out " + Q(dir.File("B.tfm")), dir);
  ASSERT_EQ(text.ExitCode, 0) << text.Err;
  EXPECT_NE(text.Out.find("-dRMSE"), std::string::npos);
  EXPECT_NE(text.Out.find("Wrote"), std::string::npos);
}

TEST(DeformableCLI, BadInputAndUsage)
{
  mrmltest::TemporaryDirectory dir;
  std::vector<Eigen::Vector3d> flat;
  for (int j = 0; j < 6; ++j)
    for (int i = 0; i < 6; ++i)
      flat.emplace_back(i, j, 0.0);
  WriteCloud(dir.File("flat.vtp"), flat);
  WriteCloud(dir.File("model.vtp"), Lattice());
  std::vector<Eigen::Vector3d> withNan = Lattice();
  withNan[7].x() = std::numeric_limits<double>::quiet_NaN();
  WriteCloud(dir.File("nan.vtp"), withNan);
  struct Case
  {
    std::string args;
    int exit;
    std::string phrase;
  };
  const std::string m = " --moving " + Q(dir.File("model.vtp"));
  const std::string out = " --out " + Q(dir.File("B.h5"));
  const std::vector<Case> cases = {
    { "register ffd --moving " + Q(dir.File("flat.vtp")) + " --fixed " + Q(dir.File("model.vtp")) + out, 1, "flat" },
    { "register ffd" + m + " --fixed " + Q(dir.File("nan.vtp")) + out, 1, "NaN" },
    { "register ffd" + m + " --fixed " + Q(dir.File("missing.vtp")) + out, 1, "missing.vtp" },
    { "register ffd" + m + " --fixed " + Q(dir.File("model.vtp")) + out +
        " --bending 0 --membrane 0 --displacement 0 --spacing 1", 1,
      "fewer moving points" },
    { "register ffd" + m + " --fixed " + Q(dir.File("model.vtp")) + out + " --spacing 2 --grid-fraction 5", 2,
      "only one of" },
    { "register ffd" + m + " --fixed " + Q(dir.File("model.vtp")) + out + " --cost sideways", 2, "--cost" },
    { "register ffd" + m + " --fixed " + Q(dir.File("model.vtp")) + out + " --membrane -1", 2, "--membrane" },
    { "register ffd" + m + " --fixed " + Q(dir.File("model.vtp")) + out + " --jacobian-floor 1.5", 2,
      "--jacobian-floor expects a number below 1" },
    { "register ffd" + m + " --fixed " + Q(dir.File("model.vtp")), 2, "--out" },
  };
  for (const auto& c : cases)
  {
    const auto run = Lapnav(c.args, dir);
    EXPECT_EQ(run.ExitCode, c.exit) << c.args << "\n" << run.Err;
    EXPECT_NE(run.Err.find(c.phrase), std::string::npos) << c.args << "\n" << run.Err;
  }
}
