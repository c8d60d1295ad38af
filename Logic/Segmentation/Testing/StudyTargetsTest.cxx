#include "RegistrationVtk.h"
#include "SegmentationTestData.h"
#include "StudyTargets.h"

#include <gtest/gtest.h>

#include <vtkNew.h>
#include <vtkPolyData.h>
#include <vtkPolyDataReader.h>
#include <vtkTriangleFilter.h>

#include <Eigen/Geometry>

#include <cmath>
#include <map>

using namespace lapnav::segmentation;
using lapnav::registration::Surface;

namespace
{
template <typename F>
void ExpectThrowWith(F&& f, const std::string& phrase)
{
  try
  {
    f();
    ADD_FAILURE() << "no exception; expected one containing '" << phrase << "'";
  }
  catch (const std::exception& e)
  {
    EXPECT_NE(std::string(e.what()).find(phrase), std::string::npos) << e.what();
  }
}

// The ellipsoid of the closed-form case: long axis z (55 mm), x 30 mm, y 20 mm.
Surface KidneyLikeEllipsoid()
{
  return segtest::Ellipsoid(30.0, 20.0, 55.0);
}

Surface Moved(const Surface& s, const Eigen::Matrix3d& r, const Eigen::Vector3d& t)
{
  Surface m = s;
  for (auto& p : m.points)
    p = r * p + t;
  return m;
}
} // namespace

TEST(TumourCentroid, BoxAndEllipsoidHaveTheirCentre)
{
  const Surface box = segtest::Box({ 10, 20, 40 }, { -3, 7, 100 });
  EXPECT_TRUE(TumourCentroid(box).isApprox(Eigen::Vector3d(2, 17, 120), 1e-12));
  EXPECT_NEAR(SignedVolume(box), 8000.0, 1e-9);

  const Surface ellipsoid = Moved(segtest::Ellipsoid(12, 9, 7, 40, 80), Eigen::Matrix3d::Identity(), { 50, -20, 30 });
  EXPECT_LT((TumourCentroid(ellipsoid) - Eigen::Vector3d(50, -20, 30)).norm(), 1e-9);
}

TEST(TumourCentroid, IsTheVolumeCentroidNotTheVertexMean)
{
  // A square pyramid (base 12 x 12 at z = 0, apex at height 8): the vertex mean is at
  // z = 8/5, the solid's centroid at z = 8/4; its volume is 12 * 12 * 8 / 3.
  Surface pyramid;
  pyramid.points = { { 0, 0, 0 }, { 12, 0, 0 }, { 12, 12, 0 }, { 0, 12, 0 }, { 6, 6, 8 } };
  pyramid.triangles = { { 0, 2, 1 }, { 0, 3, 2 }, { 0, 1, 4 }, { 1, 2, 4 }, { 2, 3, 4 }, { 3, 0, 4 } };
  EXPECT_TRUE(CheckMeshTopology(pyramid).IsClosedAndOriented());
  EXPECT_NEAR(SignedVolume(pyramid), 384.0, 1e-9);
  EXPECT_LT((TumourCentroid(pyramid) - Eigen::Vector3d(6, 6, 2)).norm(), 1e-12);
  // Flipping every triangle flips the volume's sign but not the centroid.
  for (auto& tri : pyramid.triangles)
    std::swap(tri[1], tri[2]);
  EXPECT_NEAR(SignedVolume(pyramid), -384.0, 1e-9);
  EXPECT_LT((TumourCentroid(pyramid) - Eigen::Vector3d(6, 6, 2)).norm(), 1e-12);
}

TEST(TumourCentroid, EllipsoidVolumeMatchesClosedForm)
{
  const double exact = 4.0 / 3.0 * M_PI * 30.0 * 20.0 * 55.0;
  EXPECT_NEAR(SignedVolume(KidneyLikeEllipsoid()) / exact, 1.0, 1e-3);
}

TEST(MeshTopology, CountsBoundaryAndFlippedEdges)
{
  Surface box = segtest::Box({ 1, 1, 1 }, { 0, 0, 0 });
  EXPECT_TRUE(CheckMeshTopology(box).IsClosedAndOriented());
  EXPECT_EQ(CheckMeshTopology(box).Edges, 18);
  std::swap(box.triangles[0][1], box.triangles[0][2]);
  const MeshTopology flipped = CheckMeshTopology(box);
  EXPECT_EQ(flipped.InconsistentEdges, 3);
  EXPECT_EQ(flipped.BoundaryEdges, 0);
  box.triangles.pop_back();
  EXPECT_EQ(CheckMeshTopology(box).BoundaryEdges, 3);
  EXPECT_TRUE(CheckMeshTopology(KidneyLikeEllipsoid()).IsClosedAndOriented());
}

TEST(WindingNumber, InsideIsOneOutsideIsZero)
{
  const Surface s = KidneyLikeEllipsoid();
  EXPECT_NEAR(WindingNumber(s, { 0, 0, 0 }), 1.0, 1e-9);
  EXPECT_NEAR(WindingNumber(s, { 29, 0, 0 }), 1.0, 1e-6);
  EXPECT_NEAR(WindingNumber(s, { 31, 0, 0 }), 0.0, 1e-6);
  EXPECT_NEAR(WindingNumber(s, { 0, 0, 80 }), 0.0, 1e-9);
}

TEST(KidneyPoleTargets, EllipsoidMatchesClosedForm)
{
  // Rule: ring centre 20 mm below each tip on the z axis; rays along +x, +y, -x, -y;
  // the section's semi-axes are (30, 20) * sqrt(1 - (35/55)^2); targets 10 mm inside.
  const auto targets = KidneyPoleTargets(KidneyLikeEllipsoid());
  ASSERT_EQ(targets.size(), 8u);
  const double k = std::sqrt(1.0 - (35.0 / 55.0) * (35.0 / 55.0));
  const double rx = 30.0 * k - 10.0, ry = 20.0 * k - 10.0;
  const std::map<std::string, Eigen::Vector3d> expected = {
    { "upper_pole_1", { rx, 0, 35 } },
    { "upper_pole_2", { 0, ry, 35 } },
    { "upper_pole_3", { -rx, 0, 35 } },
    { "upper_pole_4", { 0, -ry, 35 } },
    { "lower_pole_1", { rx, 0, -35 } },
    { "lower_pole_2", { 0, ry, -35 } },
    { "lower_pole_3", { -rx, 0, -35 } },
    { "lower_pole_4", { 0, -ry, -35 } },
  };
  for (const auto& t : targets)
  {
    ASSERT_EQ(expected.count(t.Label), 1u) << t.Label;
    // The facetted surface lies inside the smooth one by at most ~0.05 mm here.
    EXPECT_LT((t.Position - expected.at(t.Label)).norm(), 0.1) << t.Label << ": " << t.Position.transpose();
  }
  EXPECT_EQ(targets.front().Label, "upper_pole_1");
  EXPECT_EQ(targets.back().Label, "lower_pole_4");
}

TEST(KidneyPoleTargets, OptionsChangeDepthDistanceAndCount)
{
  PoleTargetOptions options;
  options.DepthBelowSurface = 5.0;
  options.DistanceFromPoleTip = 30.0;
  options.TargetsPerPole = 6;
  const auto targets = KidneyPoleTargets(KidneyLikeEllipsoid(), options);
  ASSERT_EQ(targets.size(), 12u);
  const double k = std::sqrt(1.0 - (25.0 / 55.0) * (25.0 / 55.0));
  EXPECT_LT((targets[0].Position - Eigen::Vector3d(30.0 * k - 5.0, 0, 25)).norm(), 0.1);
  EXPECT_EQ(targets[5].Label, "upper_pole_6");
}

TEST(KidneyPoleTargets, FollowTheOrganUnderARigidMotion)
{
  const Eigen::Matrix3d r = Eigen::AngleAxisd(0.35, Eigen::Vector3d(1, 2, 0.5).normalized()).toRotationMatrix();
  const Eigen::Vector3d t(-80, 140, -600);
  const auto reference = KidneyPoleTargets(KidneyLikeEllipsoid());
  const auto moved = KidneyPoleTargets(Moved(KidneyLikeEllipsoid(), r, t));
  ASSERT_EQ(moved.size(), reference.size());
  for (size_t i = 0; i < moved.size(); ++i)
  {
    EXPECT_EQ(moved[i].Label, reference[i].Label);
    EXPECT_LT((moved[i].Position - (r * reference[i].Position + t)).norm(), 1e-6) << moved[i].Label;
  }
}

TEST(KidneyPoleTargets, RealKidneyModelTargetsAreInsideAtDepth)
{
  const std::string path = segtest::SharedDataPath("sksvtk_kidney/kidney.vtk");
  if (path.empty())
    GTEST_SKIP() << "../shared/data/sksvtk_kidney/kidney.vtk is missing";
  vtkNew<vtkPolyDataReader> reader;
  reader->SetFileName(path.c_str());
  vtkNew<vtkTriangleFilter> triangles;
  triangles->SetInputConnection(reader->GetOutputPort());
  triangles->Update();
  const Surface kidney = lapnav::registration::SurfaceFromPolyData(triangles->GetOutput());
  const auto targets = KidneyPoleTargets(kidney);
  ASSERT_EQ(targets.size(), 8u);
  for (const auto& t : targets)
  {
    EXPECT_GT(std::abs(WindingNumber(kidney, t.Position)), 0.5) << t.Label;
    // 10 mm deep along its ray, so the nearest surface point is at most 10 mm away.
    double nearest = 1e300;
    for (const auto& p : kidney.points)
      nearest = std::min(nearest, (p - t.Position).norm());
    EXPECT_LE(nearest, 10.0 + 1e-6) << t.Label;
    EXPECT_GT(nearest, 1.0) << t.Label;
  }
}

TEST(StudyTargetsBadInput, ClearErrors)
{
  ExpectThrowWith([] { TumourCentroid(Surface{}); }, "the mesh is empty");
  Surface open = segtest::Box({ 1, 1, 1 }, { 0, 0, 0 });
  open.triangles.resize(1);
  ExpectThrowWith([&] { TumourCentroid(open); }, "the mesh is not closed (3 boundary edges");
  Surface bad = segtest::Box({ 1, 1, 1 }, { 0, 0, 0 });
  bad.triangles[0][1] = 99;
  ExpectThrowWith([&] { TumourCentroid(bad); }, "triangle index 99");
  Surface nan = segtest::Box({ 1, 1, 1 }, { 0, 0, 0 });
  nan.points[3].x() = std::nan("");
  EXPECT_THROW(TumourCentroid(nan), std::invalid_argument);

  PoleTargetOptions deep;
  deep.DepthBelowSurface = 40.0;
  ExpectThrowWith([&] { KidneyPoleTargets(KidneyLikeEllipsoid(), deep); }, "not more than the depth 40");
  PoleTargetOptions far;
  far.DistanceFromPoleTip = 60.0;
  ExpectThrowWith([&] { KidneyPoleTargets(KidneyLikeEllipsoid(), far); }, "reaches past the middle");
  PoleTargetOptions nanDepth;
  nanDepth.DepthBelowSurface = std::nan("");
  ExpectThrowWith([&] { KidneyPoleTargets(KidneyLikeEllipsoid(), nanDepth); }, "DepthBelowSurface must be");
  PoleTargetOptions none;
  none.TargetsPerPole = 0;
  ExpectThrowWith([&] { KidneyPoleTargets(KidneyLikeEllipsoid(), none); }, "TargetsPerPole must be 1..360");
}
