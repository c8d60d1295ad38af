// Helpers shared by the registration tests and bench_icp: locating the shared
// data sets, loading meshes, sampling surfaces and drawing random poses.
// Header-only so the benchmark can use them without linking the tests.
#ifndef LapNavRegistrationTestData_h
#define LapNavRegistrationTestData_h

#include "RegistrationTypes.h"
#include "RegistrationVtk.h"

#include <vtkNew.h>
#include <vtkOBJReader.h>
#include <vtkPolyData.h>
#include <vtkPolyDataReader.h>
#include <vtkSmartPointer.h>

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <random>
#include <stdexcept>
#include <string>

namespace regtest
{
using lapnav::registration::Points;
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

/// Reads a legacy .vtk or an .obj mesh into a Surface (throws on failure).
inline Surface LoadSurface(const std::string& path)
{
  vtkSmartPointer<vtkPolyData> polyData;
  const bool obj = path.size() > 4 && path.substr(path.size() - 4) == ".obj";
  if (obj)
  {
    vtkNew<vtkOBJReader> reader;
    reader->SetFileName(path.c_str());
    reader->Update();
    polyData = reader->GetOutput();
  }
  else
  {
    vtkNew<vtkPolyDataReader> reader;
    reader->SetFileName(path.c_str());
    reader->Update();
    polyData = reader->GetOutput();
  }
  if (!polyData || polyData->GetNumberOfPoints() == 0)
  {
    throw std::runtime_error("could not read a mesh from " + path);
  }
  Surface surface = lapnav::registration::SurfaceFromPolyData(polyData);
  surface.normals.clear(); // recomputed from the triangles so every data set is treated alike
  return surface;
}

/// Principal frame of a point set: centroid and axes by decreasing extent.
struct Frame
{
  Eigen::Vector3d centroid;
  Eigen::Matrix3d axes; ///< columns: longest, middle, shortest principal axis
};

inline Frame PrincipalFrame(const Points& points)
{
  Frame frame;
  frame.centroid = Eigen::Vector3d::Zero();
  for (const auto& p : points)
    frame.centroid += p;
  frame.centroid /= static_cast<double>(points.size());
  Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
  for (const auto& p : points)
    scatter += (p - frame.centroid) * (p - frame.centroid).transpose();
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver(scatter);
  for (int k = 0; k < 3; ++k)
    frame.axes.col(k) = solver.eigenvectors().col(2 - k);
  if (frame.axes.determinant() < 0)
    frame.axes.col(2) *= -1.0;
  return frame;
}

/// `count` points uniformly (by area) on the triangles accepted by `keep`
/// (a predicate on the triangle's centroid), plus isotropic Gaussian noise.
template <class Keep>
Points SampleSurface(const Surface& surface, size_t count, double noiseSigma, std::mt19937_64& random, Keep keep)
{
  std::vector<double> cumulative;
  std::vector<int> ids;
  double total = 0.0;
  for (size_t i = 0; i < surface.triangles.size(); ++i)
  {
    const auto& t = surface.triangles[i];
    const Eigen::Vector3d a = surface.points[t[0]], b = surface.points[t[1]], c = surface.points[t[2]];
    if (!keep((a + b + c) / 3.0))
      continue;
    total += 0.5 * (b - a).cross(c - a).norm();
    cumulative.push_back(total);
    ids.push_back(static_cast<int>(i));
  }
  if (ids.empty())
    throw std::runtime_error("SampleSurface: no triangle accepted");
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  std::normal_distribution<double> gauss(0.0, 1.0);
  Points samples;
  samples.reserve(count);
  for (size_t k = 0; k < count; ++k)
  {
    const double u = uniform(random) * total;
    const size_t slot = std::min(ids.size() - 1, static_cast<size_t>(std::lower_bound(cumulative.begin(), cumulative.end(), u) - cumulative.begin()));
    const auto& t = surface.triangles[ids[slot]];
    double r1 = uniform(random), r2 = uniform(random);
    if (r1 + r2 > 1.0)
    {
      r1 = 1.0 - r1;
      r2 = 1.0 - r2;
    }
    const Eigen::Vector3d p = surface.points[t[0]] + r1 * (surface.points[t[1]] - surface.points[t[0]]) +
      r2 * (surface.points[t[2]] - surface.points[t[0]]);
    samples.push_back(p + noiseSigma * Eigen::Vector3d(gauss(random), gauss(random), gauss(random)));
  }
  return samples;
}

/// A uniformly random unit vector.
inline Eigen::Vector3d RandomDirection(std::mt19937_64& random)
{
  std::normal_distribution<double> gauss(0.0, 1.0);
  Eigen::Vector3d d;
  do
  {
    d = Eigen::Vector3d(gauss(random), gauss(random), gauss(random));
  } while (d.norm() < 1e-9);
  return d.normalized();
}

/// A random rigid transform rotating by `angleDegrees` about a random axis
/// through `centre` and then translating by `distance` mm in a random direction.
inline Eigen::Matrix4d RandomPose(std::mt19937_64& random, double angleDegrees, double distance, const Eigen::Vector3d& centre)
{
  const Eigen::Matrix3d r = Eigen::AngleAxisd(angleDegrees * M_PI / 180.0, RandomDirection(random)).toRotationMatrix();
  const Eigen::Vector3d t = centre - r * centre + distance * RandomDirection(random);
  return lapnav::registration::ComposeTransform(r, t);
}

/// Kidney targets: four points around each pole: 10 mm in from the pole's
/// extreme vertex along the long axis, then 5 mm off it along the other two axes.
inline Points PoleTargets(const Surface& surface)
{
  const Frame frame = PrincipalFrame(surface.points);
  size_t low = 0, high = 0;
  for (size_t i = 0; i < surface.points.size(); ++i)
  {
    const double s = (surface.points[i] - frame.centroid).dot(frame.axes.col(0));
    if (s < (surface.points[low] - frame.centroid).dot(frame.axes.col(0)))
      low = i;
    if (s > (surface.points[high] - frame.centroid).dot(frame.axes.col(0)))
      high = i;
  }
  Points targets;
  const Eigen::Vector3d bases[2] = { surface.points[low] + 10.0 * frame.axes.col(0),
                                     surface.points[high] - 10.0 * frame.axes.col(0) };
  for (const Eigen::Vector3d& base : bases)
  {
    for (int k = 0; k < 4; ++k)
    {
      const double angle = k * M_PI / 2.0;
      targets.push_back(base + 5.0 * (std::cos(angle) * frame.axes.col(1) + std::sin(angle) * frame.axes.col(2)));
    }
  }
  return targets;
}

/// RMS over the targets of |estimated(t) - truth(t)|.
inline double TargetError(const Eigen::Matrix4d& estimated, const Eigen::Matrix4d& truth, const Points& targets)
{
  double sum = 0.0;
  for (const auto& t : targets)
    sum += (lapnav::registration::TransformPoint(estimated, t) - lapnav::registration::TransformPoint(truth, t)).squaredNorm();
  return std::sqrt(sum / static_cast<double>(targets.size()));
}

/// The q-quantile (0..1) of values (by nearest rank).
inline double Quantile(std::vector<double> values, double q)
{
  if (values.empty())
    return std::nan("");
  std::sort(values.begin(), values.end());
  const size_t index = std::min(values.size() - 1, static_cast<size_t>(std::ceil(q * static_cast<double>(values.size()))) - (q > 0 ? 1 : 0));
  return values[index];
}

// A closed UV-parametrised surface with outward (counter-clockwise seen from
// outside) triangles: `point(theta, phi)` for theta in [0, pi], phi in [0, 2 pi).
template <class PointFunction>
Surface UvSurface(int rings, int segments, PointFunction point)
{
  Surface s;
  s.points.push_back(point(0.0, 0.0));
  for (int i = 1; i < rings; ++i)
  {
    for (int j = 0; j < segments; ++j)
    {
      s.points.push_back(point(M_PI * i / rings, 2.0 * M_PI * j / segments));
    }
  }
  s.points.push_back(point(M_PI, 0.0));
  const int south = static_cast<int>(s.points.size()) - 1;
  auto at = [segments](int ring, int j) { return 1 + (ring - 1) * segments + (j % segments); };
  for (int j = 0; j < segments; ++j)
  {
    s.triangles.push_back({ 0, at(1, j), at(1, j + 1) });
  }
  for (int i = 1; i < rings - 1; ++i)
  {
    for (int j = 0; j < segments; ++j)
    {
      s.triangles.push_back({ at(i, j), at(i + 1, j), at(i + 1, j + 1) });
      s.triangles.push_back({ at(i, j), at(i + 1, j + 1), at(i, j + 1) });
    }
  }
  for (int j = 0; j < segments; ++j)
  {
    s.triangles.push_back({ south, at(rings - 1, j + 1), at(rings - 1, j) });
  }
  return s;
}

} // namespace regtest

#endif
