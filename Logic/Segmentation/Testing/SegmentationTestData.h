// Synthetic meshes and volumes with known answers for the segmentation tests
// and bench_segmentation. Header-only.
#ifndef LapNavSegmentationTestData_h
#define LapNavSegmentationTestData_h

#include "RegistrationTypes.h"

#include <cmath>
#include <fstream>
#include <string>

namespace segtest
{
using lapnav::registration::Surface;

/// Full path of ../shared/data/<relative>, or "" when it is missing.
inline std::string SharedDataPath(const std::string& relative)
{
#ifdef LAPNAV_SHARED_DATA_DIR
  const std::string path = std::string(LAPNAV_SHARED_DATA_DIR) + "/" + relative;
#else
  const std::string path = "../shared/data/" + relative;
#endif
  std::ifstream probe(path);
  return probe.good() ? path : std::string();
}

/// A closed latitude-longitude ellipsoid with semi-axes (a, b, c) along x, y, z,
/// centred at the origin, triangles facing outwards.
inline Surface Ellipsoid(double a, double b, double c, int rings = 120, int sectors = 240)
{
  Surface s;
  s.points.emplace_back(0.0, 0.0, c);
  for (int i = 1; i < rings; ++i)
  {
    const double theta = M_PI * i / rings;
    for (int j = 0; j < sectors; ++j)
    {
      const double phi = 2.0 * M_PI * j / sectors;
      s.points.emplace_back(a * std::sin(theta) * std::cos(phi), b * std::sin(theta) * std::sin(phi), c * std::cos(theta));
    }
  }
  s.points.emplace_back(0.0, 0.0, -c);
  const int south = static_cast<int>(s.points.size()) - 1;
  auto at = [sectors](int ring, int j) { return 1 + (ring - 1) * sectors + (j % sectors); };
  for (int j = 0; j < sectors; ++j)
    s.triangles.push_back({ 0, at(1, j), at(1, j + 1) });
  for (int i = 1; i < rings - 1; ++i)
  {
    for (int j = 0; j < sectors; ++j)
    {
      s.triangles.push_back({ at(i, j), at(i + 1, j), at(i + 1, j + 1) });
      s.triangles.push_back({ at(i, j), at(i + 1, j + 1), at(i, j + 1) });
    }
  }
  for (int j = 0; j < sectors; ++j)
    s.triangles.push_back({ south, at(rings - 1, j + 1), at(rings - 1, j) });
  return s;
}

/// The unit cube [0,1]^3 scaled by `size` and moved by `offset`, outward triangles.
inline Surface Box(const Eigen::Vector3d& size, const Eigen::Vector3d& offset)
{
  Surface s;
  for (int i = 0; i < 8; ++i)
    s.points.emplace_back(offset + size.cwiseProduct(Eigen::Vector3d(i & 1, (i >> 1) & 1, (i >> 2) & 1)));
  const int quads[6][4] = { { 0, 2, 3, 1 }, { 4, 5, 7, 6 }, { 0, 1, 5, 4 }, { 2, 6, 7, 3 }, { 0, 4, 6, 2 }, { 1, 3, 7, 5 } };
  for (const auto& q : quads)
  {
    s.triangles.push_back({ q[0], q[1], q[2] });
    s.triangles.push_back({ q[0], q[2], q[3] });
  }
  return s;
}
} // namespace segtest

#endif
