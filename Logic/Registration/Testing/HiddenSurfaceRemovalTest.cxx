// Hidden-surface removal against closed forms: the cap of a sphere seen from
// a point, and the shadow one sphere casts on another.
#include "HiddenSurfaceRemoval.h"
#include "RegistrationTestData.h"

#include <gtest/gtest.h>

#include <cmath>

using namespace lapnav::registration;

namespace
{
// A sphere on the shared UV parametrisation.
Surface Sphere(const Eigen::Vector3d& centre, double radius, int rings = 60, int segments = 120)
{
  return regtest::UvSurface(rings, segments, [&](double theta, double phi) {
    return Eigen::Vector3d(centre + radius * Eigen::Vector3d(std::sin(theta) * std::cos(phi),
                                              std::sin(theta) * std::sin(phi), std::cos(theta)));
  });
}

Eigen::Vector3d Centroid(const Surface& s, size_t triangle)
{
  const auto& t = s.triangles[triangle];
  return (s.points[t[0]] + s.points[t[1]] + s.points[t[2]]) / 3.0;
}

double Area(const Surface& s, size_t triangle)
{
  const auto& t = s.triangles[triangle];
  return 0.5 * (s.points[t[1]] - s.points[t[0]]).cross(s.points[t[2]] - s.points[t[0]]).norm();
}
} // namespace

class SphereCap : public ::testing::TestWithParam<double>
{
};

// From a point at distance D from the centre of a sphere of radius R, the
// visible cap is where cos(angle to the view direction) > R/D (to within the
// 3 degree facet size of the mesh, 0.03); its area is
// (1 - R/D)/2 of the sphere's.
TEST_P(SphereCap, VisibleFacesAreTheCap)
{
  const double radius = 50.0;
  const double distance = GetParam();
  const Surface sphere = Sphere(Eigen::Vector3d(5, -3, 2), radius);
  const Eigen::Vector3d direction = Eigen::Vector3d(1, 2, -0.5).normalized();
  const Eigen::Vector3d viewpoint = Eigen::Vector3d(5, -3, 2) + distance * direction;
  const std::vector<unsigned char> visible = VisibleTriangles(sphere.points, sphere.triangles, viewpoint);
  ASSERT_EQ(visible.size(), sphere.triangles.size());
  const double limit = radius / distance;
  double visibleArea = 0.0, totalArea = 0.0;
  for (size_t i = 0; i < sphere.triangles.size(); ++i)
  {
    const double cosine = (Centroid(sphere, i) - Eigen::Vector3d(5, -3, 2)).normalized().dot(direction);
    if (visible[i])
      EXPECT_GT(cosine, limit - 0.03) << "face " << i;
    else
      EXPECT_LT(cosine, limit + 0.03) << "face " << i;
    visibleArea += visible[i] ? Area(sphere, i) : 0.0;
    totalArea += Area(sphere, i);
  }
  EXPECT_NEAR(visibleArea / totalArea, (1.0 - limit) / 2.0, 0.005);
  // A convex surface hides nothing behind its front faces: ray casting agrees.
  VisibilityOptions rays;
  rays.rayCasting = true;
  EXPECT_EQ(VisibleTriangles(sphere.points, sphere.triangles, viewpoint, rays), visible);
}

INSTANTIATE_TEST_SUITE_P(Distances, SphereCap, ::testing::Values(60.0, 100.0, 150.0, 1000.0));

TEST(HiddenSurfaceRemoval, RayCastingRemovesTheShadowOfAnOccluder)
{
  // Sphere A (radius 20 at the origin) between the viewpoint and sphere B.
  const Eigen::Vector3d viewpoint(0, 0, 200);
  const double radiusA = 20.0;
  Surface scene = Sphere(Eigen::Vector3d::Zero(), radiusA, 30, 60);
  const Surface b = Sphere(Eigen::Vector3d(10, 0, -80), 30.0, 60, 120);
  const int offset = static_cast<int>(scene.points.size());
  const size_t firstB = scene.triangles.size();
  scene.points.insert(scene.points.end(), b.points.begin(), b.points.end());
  for (auto t : b.triangles)
    scene.triangles.push_back({ t[0] + offset, t[1] + offset, t[2] + offset });
  VisibilityOptions rays;
  rays.rayCasting = true;
  const std::vector<unsigned char> culled = VisibleTriangles(scene.points, scene.triangles, viewpoint);
  const std::vector<unsigned char> visible = VisibleTriangles(scene.points, scene.triangles, viewpoint, rays);
  int shadowed = 0, checked = 0;
  for (size_t i = firstB; i < scene.triangles.size(); ++i)
  {
    if (!culled[i])
    {
      EXPECT_FALSE(visible[i]) << "a back face stays culled";
      continue;
    }
    // Distance from A's centre to the segment centroid -> viewpoint, in closed form.
    const Eigen::Vector3d c = Centroid(scene, i);
    const Eigen::Vector3d d = viewpoint - c;
    const double t = std::clamp(-c.dot(d) / d.squaredNorm(), 0.0, 1.0);
    const double miss = (c + t * d).norm();
    if (std::abs(miss - radiusA) < 0.5)
      continue; // the faceted occluder differs from the true sphere near its rim
    ++checked;
    const bool behindA = miss < radiusA;
    EXPECT_EQ(static_cast<bool>(visible[i]), !behindA) << "face " << i << " miss " << miss;
    shadowed += behindA ? 1 : 0;
  }
  EXPECT_GT(shadowed, 100) << "the test must put part of B in A's shadow";
  EXPECT_GT(checked - shadowed, 100) << "and leave part of B in view";
  // Sphere A itself is convex and in front: ray casting keeps all its front faces.
  for (size_t i = 0; i < firstB; ++i)
    EXPECT_EQ(visible[i], culled[i]) << "face " << i;
}

TEST(HiddenSurfaceRemoval, VisiblePartKeepsVisibleTrianglesAndTheirVertices)
{
  const Surface sphere = Sphere(Eigen::Vector3d::Zero(), 40.0, 20, 40);
  const Eigen::Vector3d viewpoint(0, 0, 400);
  const std::vector<unsigned char> visible = VisibleTriangles(sphere.points, sphere.triangles, viewpoint);
  const Surface part = VisiblePart(sphere, viewpoint);
  size_t expected = 0;
  for (unsigned char v : visible)
    expected += v;
  EXPECT_EQ(part.triangles.size(), expected);
  EXPECT_LT(part.points.size(), sphere.points.size());
  for (const auto& t : part.triangles)
    for (int v : t)
    {
      ASSERT_GE(v, 0);
      ASSERT_LT(v, static_cast<int>(part.points.size()));
      EXPECT_GT(part.points[v].z(), 0.0) << "only the near half of the sphere faces a point on +z";
    }
  // A point cloud with normals is culled point by point.
  Surface cloud{ { { 0, 0, 10 }, { 0, 0, -10 }, { 10, 0, 0 } }, { { 0, 0, 1 }, { 0, 0, -1 }, { 1, 0, 0 } }, {} };
  const Surface facing = VisiblePart(cloud, Eigen::Vector3d(0, 0, 100));
  ASSERT_EQ(facing.points.size(), 1u);
  EXPECT_EQ(facing.points[0], Eigen::Vector3d(0, 0, 10));
}

TEST(HiddenSurfaceRemoval, RefusesBadInput)
{
  const Surface sphere = Sphere(Eigen::Vector3d::Zero(), 10.0, 6, 8);
  EXPECT_THROW(VisibleTriangles(sphere.points, sphere.triangles, Eigen::Vector3d(0, std::nan(""), 0)), std::invalid_argument);
  EXPECT_THROW(VisibleTriangles(sphere.points, { { 0, 1, 1000 } }, Eigen::Vector3d(0, 0, 100)), std::invalid_argument);
  const Surface bare{ { { 0, 0, 0 } }, {}, {} };
  try
  {
    VisiblePart(bare, Eigen::Vector3d(0, 0, 100));
    FAIL() << "a bare cloud was culled";
  }
  catch (const std::invalid_argument& e)
  {
    EXPECT_NE(std::string(e.what()).find("needs normals"), std::string::npos) << e.what();
  }
}
