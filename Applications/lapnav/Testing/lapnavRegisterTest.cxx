// `lapnav register paired|icp` as a user runs them: known poses recovered
// from generated files, the written transform read back through the
// transform storage node, refusals with exit 1 and usage errors with exit 2.
#include "MRMLTestUtilities.h"
#include "lapnavTestRunner.h"

#include "vtkMRMLLinearTransformNode.h"
#include "vtkMRMLMarkupsFiducialNode.h"
#include "vtkMRMLMarkupsJsonStorageNode.h"
#include "vtkMRMLModelNode.h"
#include "vtkMRMLModelStorageNode.h"
#include "vtkMRMLTransformStorageNode.h"

#include <vtkMatrix4x4.h>
#include <vtkNew.h>
#include <vtkPoints.h>
#include <vtkPolyData.h>

#include <Eigen/Geometry>

#include <nlohmann/json.hpp>

#include <gtest/gtest.h>

#include <array>
#include <cstdio>
#include <fstream>
#include <iomanip>
#include <sys/wait.h>
#include <vector>

using lapnavtest::Lapnav;
using lapnavtest::Q;
using lapnavtest::RunResult;

namespace
{

Eigen::Matrix4d Pose(double degrees, const Eigen::Vector3d& axis, const Eigen::Vector3d& translation)
{
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m.topLeftCorner<3, 3>() = Eigen::AngleAxisd(degrees * M_PI / 180.0, axis.normalized()).toRotationMatrix();
  m.topRightCorner<3, 1>() = translation;
  return m;
}

Eigen::Vector3d Apply(const Eigen::Matrix4d& m, const Eigen::Vector3d& p)
{
  return m.topLeftCorner<3, 3>() * p + m.topRightCorner<3, 1>();
}

void WriteMarkups(const std::string& path, const std::vector<Eigen::Vector3d>& points)
{
  vtkNew<vtkMRMLMarkupsFiducialNode> node;
  for (size_t i = 0; i < points.size(); ++i)
  {
    double p[3] = { points[i].x(), points[i].y(), points[i].z() };
    node->AddControlPoint(p, "F-" + std::to_string(i + 1));
  }
  vtkNew<vtkMRMLMarkupsJsonStorageNode> storage;
  ASSERT_TRUE(storage->WriteDataToPath(node, path)) << storage->GetErrorMessage();
}

Eigen::Matrix4d ReadTransform(const std::string& path)
{
  vtkNew<vtkMRMLLinearTransformNode> node;
  vtkNew<vtkMRMLTransformStorageNode> storage;
  EXPECT_TRUE(storage->ReadDataFromPath(node, path)) << storage->GetErrorMessage();
  Eigen::Matrix4d m;
  for (int r = 0; r < 4; ++r)
  {
    for (int c = 0; c < 4; ++c)
    {
      m(r, c) = node->GetMatrixTransformToParent()->GetElement(r, c);
    }
  }
  return m;
}

void WriteTransform(const std::string& path, const Eigen::Matrix4d& m)
{
  vtkNew<vtkMRMLLinearTransformNode> node;
  vtkNew<vtkMatrix4x4> matrix;
  for (int r = 0; r < 4; ++r)
  {
    for (int c = 0; c < 4; ++c)
    {
      matrix->SetElement(r, c, m(r, c));
    }
  }
  node->SetMatrixTransformToParent(matrix);
  vtkNew<vtkMRMLTransformStorageNode> storage;
  ASSERT_TRUE(storage->WriteDataToPath(node, path)) << storage->GetErrorMessage();
}

const std::vector<Eigen::Vector3d> Fiducials = { { 10, 20, 30 }, { -40, 5, 12 }, { 25, -35, 0 }, { 0, 0, -50 },
  { 60, 40, -20 } };
} // namespace

TEST(RegisterCLI, PairedRecoversKnownPoseAndWritesIt)
{
  mrmltest::TemporaryDirectory dir;
  const Eigen::Matrix4d truth = Pose(41.0, { 2, -1, 3 }, { -12.0, 33.5, 7.25 });
  std::vector<Eigen::Vector3d> fixed;
  for (const auto& p : Fiducials)
  {
    fixed.push_back(Apply(truth, p));
  }
  WriteMarkups(dir.File("moving.mrk.json"), Fiducials);
  WriteMarkups(dir.File("fixed.mrk.json"), fixed);
  WriteMarkups(dir.File("targets.mrk.json"), { { 0, 0, 0 }, { 200, 0, 0 } });

  RunResult r = Lapnav("register paired --moving " + Q(dir.File("moving.mrk.json")) + " --fixed " +
      Q(dir.File("fixed.mrk.json")) + " --out " + Q(dir.File("T.h5")) + " --fle 1 --targets " +
      Q(dir.File("targets.mrk.json")) + " --json",
    dir);
  ASSERT_EQ(r.ExitCode, 0) << r.Err;
  nlohmann::json doc = nlohmann::json::parse(r.Out);
  EXPECT_EQ(doc["pairedBy"], "label");
  EXPECT_LT(doc["fre"].get<double>(), 1e-9);
  EXPECT_EQ(doc["pairs"].size(), 5u);
  EXPECT_TRUE(doc["suspect"].is_null());
  ASSERT_EQ(doc["targets"].size(), 2u);
  // A target far outside the fiducials is predicted worse than one among them.
  EXPECT_GT(doc["targets"][1]["expectedTre"].get<double>(), 2.0 * doc["targets"][0]["expectedTre"].get<double>());
  const Eigen::Matrix4d written = ReadTransform(dir.File("T.h5"));
  EXPECT_LT((written - truth).cwiseAbs().maxCoeff(), 1e-9);

  // Text mode names the worst pair.
  RunResult text = Lapnav("register paired --moving " + Q(dir.File("moving.mrk.json")) + " --fixed " +
      Q(dir.File("fixed.mrk.json")) + " --out " + Q(dir.File("T.tfm")),
    dir);
  ASSERT_EQ(text.ExitCode, 0) << text.Err;
  EXPECT_NE(text.Out.find("Paired 5 points by label (rigid)"), std::string::npos) << text.Out;
  EXPECT_NE(text.Out.find("<- worst"), std::string::npos) << text.Out;
  EXPECT_LT((ReadTransform(dir.File("T.tfm")) - truth).cwiseAbs().maxCoeff(), 1e-9);
}

struct FailureCase
{
  std::string Name;
  std::string Arguments; ///< with @ for the temporary folder
  int ExitCode;
  std::string Phrase;
};

class RegisterCLIFails : public ::testing::TestWithParam<FailureCase>
{
};

TEST_P(RegisterCLIFails, WithExitCodeAndMessage)
{
  const FailureCase& c = GetParam();
  mrmltest::TemporaryDirectory dir;
  WriteMarkups(dir.File("line.mrk.json"), { { 0, 0, 0 }, { 10, 0, 0 }, { 20, 0, 0 }, { 30, 0, 0 } });
  WriteMarkups(dir.File("line2.mrk.json"), { { 1, 0, 0 }, { 11, 0, 0 }, { 21, 0, 0 }, { 31, 0, 0 } });
  WriteMarkups(dir.File("three.mrk.json"), { { 0, 0, 0 }, { 10, 0, 0 }, { 0, 10, 0 } });
  std::string args = c.Arguments;
  for (size_t at = args.find('@'); at != std::string::npos; at = args.find('@'))
  {
    args.replace(at, 1, dir.Path());
  }
  RunResult r = Lapnav(args, dir);
  EXPECT_EQ(r.ExitCode, c.ExitCode) << r.Err;
  EXPECT_NE(r.Err.find(c.Phrase), std::string::npos) << r.Err;
  std::ifstream out(dir.File("T.h5"));
  EXPECT_FALSE(out.good()) << "a refused registration wrote its output";
}

INSTANTIATE_TEST_SUITE_P(Refusals, RegisterCLIFails,
  ::testing::Values(
    FailureCase{ "Collinear", "register paired --moving @/line.mrk.json --fixed @/line2.mrk.json --out @/T.h5", 1,
      "collinear" },
    FailureCase{ "CountsDiffer", "register paired --moving @/line.mrk.json --fixed @/three.mrk.json --out @/T.h5", 1,
      "counts differ" },
    FailureCase{ "MissingFile", "register paired --moving @/none.mrk.json --fixed @/three.mrk.json --out @/T.h5", 1,
      "file does not exist" },
    FailureCase{ "MissingOut", "register paired --moving @/three.mrk.json --fixed @/three.mrk.json", 2, "--out" },
    FailureCase{ "BadMethod",
      "register icp --moving @/three.mrk.json --fixed @/three.mrk.json --out @/T.h5 --method nearest", 2,
      "point-to-plane, point-to-point or point-to-surface" },
    FailureCase{ "BadViewpoint",
      "register icp --moving @/three.mrk.json --fixed @/three.mrk.json --out @/T.h5 --visible-from 1,2", 2,
      "expects x,y,z" },
    FailureCase{ "BadTrim", "register icp --moving @/three.mrk.json --fixed @/three.mrk.json --out @/T.h5 --trim 0", 2,
      "--trim" },
    FailureCase{ "MarkupsAsFixed", "register icp --moving @/three.mrk.json --fixed @/three.mrk.json --out @/T.h5", 1,
      "mrk.json" }),
  [](const ::testing::TestParamInfo<FailureCase>& info) { return info.param.Name; });

namespace
{
struct KidneyCase
{
  std::vector<Eigen::Vector3d> Vertices; ///< the model's vertices (targets)
  Eigen::Matrix4d Truth;                 ///< fixed <- moving
};

// Every fourth vertex of the half of the kidney with x below its centre,
// moved by the inverse of a known pose, written as plain "x y z" text.
KidneyCase WriteKidneyPoints(const std::string& kidneyPath, const std::string& xyzPath)
{
  KidneyCase k;
  vtkNew<vtkMRMLModelNode> model;
  vtkNew<vtkMRMLModelStorageNode> storage;
  EXPECT_TRUE(storage->ReadDataFromPath(model, kidneyPath)) << storage->GetErrorMessage();
  vtkPoints* points = model->GetPolyData()->GetPoints();
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  for (vtkIdType i = 0; i < points->GetNumberOfPoints(); ++i)
  {
    double p[3];
    points->GetPoint(i, p);
    k.Vertices.emplace_back(p[0], p[1], p[2]);
    centre += k.Vertices.back();
  }
  centre /= static_cast<double>(k.Vertices.size());
  const Eigen::Matrix4d rotation = Pose(9.0, { 1, -1, 2 }, Eigen::Vector3d::Zero());
  k.Truth = Pose(0.0, { 0, 0, 1 }, centre + Eigen::Vector3d(4, -3, 5)) * rotation *
    Pose(0.0, { 0, 0, 1 }, -centre);
  const Eigen::Matrix4d inverse = k.Truth.inverse();
  std::ofstream xyz(xyzPath);
  // The vertices are RAS (as read); unmarked plain text would be read as LPS.
  xyz << "# kidney vertices, millimetres. SPACE=RAS\n" << std::setprecision(17);
  int count = 0;
  for (size_t i = 0; i < k.Vertices.size(); i += 4)
  {
    if (k.Vertices[i].x() < centre.x())
    {
      Eigen::Vector3d p = Apply(inverse, k.Vertices[i]);
      xyz << p.x() << " " << p.y() << " " << p.z() << "\n";
      ++count;
    }
  }
  EXPECT_GT(count, 100);
  return k;
}

double Tre(const Eigen::Matrix4d& a, const Eigen::Matrix4d& b, const std::vector<Eigen::Vector3d>& targets)
{
  double sum = 0.0;
  for (const auto& t : targets)
  {
    sum += (Apply(a, t) - Apply(b, t)).squaredNorm();
  }
  return std::sqrt(sum / static_cast<double>(targets.size()));
}
} // namespace

TEST(RegisterCLI, IcpRecoversKidneyPoseFromPlainPoints)
{
  LAPNAV_REQUIRE_SHARED_DATA(kidney, "sksvtk_kidney/kidney.vtk");
  mrmltest::TemporaryDirectory dir;
  KidneyCase k = WriteKidneyPoints(kidney, dir.File("points.xyz"));
  RunResult r = Lapnav("register icp --moving " + Q(dir.File("points.xyz")) + " --fixed " + Q(kidney) + " --out " +
      Q(dir.File("T.h5")) + " --json",
    dir);
  ASSERT_EQ(r.ExitCode, 0) << r.Err;
  nlohmann::json doc = nlohmann::json::parse(r.Out);
  EXPECT_EQ(doc["method"], "point-to-plane");
  EXPECT_GT(doc["inlierFraction"].get<double>(), 0.99);
  const double tre = Tre(ReadTransform(dir.File("T.h5")), k.Truth, k.Vertices);
  EXPECT_LT(tre, 0.5) << r.Out;
}

TEST(RegisterCLI, IcpWrittenTransformIncludesTheInitialOne)
{
  LAPNAV_REQUIRE_SHARED_DATA(kidney, "sksvtk_kidney/kidney.vtk");
  mrmltest::TemporaryDirectory dir;
  KidneyCase k = WriteKidneyPoints(kidney, dir.File("points.xyz"));
  WriteTransform(dir.File("init.h5"), k.Truth);
  // One iteration from the exact pose stays there only if the start is used
  // and kept in the result; from identity one step cannot get there.
  const std::string common = "register icp --moving " + Q(dir.File("points.xyz")) + " --fixed " + Q(kidney) +
    " --max-iterations 1 --out ";
  RunResult withInit = Lapnav(common + Q(dir.File("T.h5")) + " --init " + Q(dir.File("init.h5")), dir);
  ASSERT_EQ(withInit.ExitCode, 0) << withInit.Err;
  EXPECT_LT(Tre(ReadTransform(dir.File("T.h5")), k.Truth, k.Vertices), 0.05);
  RunResult without = Lapnav(common + Q(dir.File("T0.h5")), dir);
  ASSERT_EQ(without.ExitCode, 0) << without.Err;
  EXPECT_GT(Tre(ReadTransform(dir.File("T0.h5")), k.Truth, k.Vertices), 0.5);
}
