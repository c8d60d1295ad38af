#include "StudyTargets.h"

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <unordered_map>
#include <stdexcept>

namespace lapnav::segmentation
{
using lapnav::registration::Surface;

namespace
{
void RequireMesh(const Surface& mesh, const std::string& what)
{
  if (mesh.points.empty() || mesh.triangles.empty())
  {
    throw std::invalid_argument(what + ": the mesh is empty (" + std::to_string(mesh.points.size()) + " points, " +
      std::to_string(mesh.triangles.size()) + " triangles)");
  }
  lapnav::registration::RequireFinite(mesh.points, what);
  const int n = static_cast<int>(mesh.points.size());
  for (const auto& t : mesh.triangles)
  {
    for (int i : t)
    {
      if (i < 0 || i >= n)
      {
        throw std::invalid_argument(what + ": triangle index " + std::to_string(i) + " is outside 0.." +
          std::to_string(n - 1));
      }
    }
  }
}

// Volume, first and second moments of the solid, relative to `origin`
// (subtracting a nearby origin keeps the cubic terms well conditioned).
struct Moments
{
  double Volume = 0.0;
  Eigen::Vector3d First = Eigen::Vector3d::Zero();
  Eigen::Matrix3d Second = Eigen::Matrix3d::Zero();
};

Moments SolidMoments(const Surface& mesh, const Eigen::Vector3d& origin)
{
  Moments m;
  for (const auto& t : mesh.triangles)
  {
    const Eigen::Vector3d a = mesh.points[t[0]] - origin;
    const Eigen::Vector3d b = mesh.points[t[1]] - origin;
    const Eigen::Vector3d c = mesh.points[t[2]] - origin;
    const double v = a.dot(b.cross(c)) / 6.0;
    const Eigen::Vector3d s = a + b + c;
    m.Volume += v;
    m.First += v * s / 4.0;
    m.Second += v / 20.0 * (a * a.transpose() + b * b.transpose() + c * c.transpose() + s * s.transpose());
  }
  return m;
}

Eigen::Vector3d MeanPoint(const Surface& mesh)
{
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  for (const auto& p : mesh.points)
    sum += p;
  return sum / static_cast<double>(mesh.points.size());
}

// A mesh whose enclosed volume is this small against its bounding box is open
// or flat: the divergence theorem then gives no meaningful solid.
void RequireVolume(const Surface& mesh, double volume, const std::string& what)
{
  const MeshTopology topology = CheckMeshTopology(mesh);
  // Real models (the SciKit-Surgery kidney has 5 boundary edges among ~27 000)
  // have pinholes that change the divergence-theorem integrals negligibly:
  // tolerate up to 0.1 % of the edges, refuse anything more open.
  if (static_cast<double>(topology.BoundaryEdges + topology.NonManifoldEdges) > 1e-3 * static_cast<double>(topology.Edges))
  {
    throw std::invalid_argument(what + ": the mesh is not closed (" + std::to_string(topology.BoundaryEdges) +
      " boundary edges, " + std::to_string(topology.NonManifoldEdges) + " non-manifold edges)");
  }
  Eigen::Vector3d lo = mesh.points.front(), hi = mesh.points.front();
  for (const auto& p : mesh.points)
  {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  const double box = (hi - lo).prod();
  if (!(std::abs(volume) > 1e-6 * std::max(box, 1e-12)))
  {
    std::ostringstream message;
    message << what << ": the mesh encloses no volume (" << volume << " mm^3): it must be closed";
    throw std::invalid_argument(message.str());
  }
}

// First crossing (t > 0) of the ray origin + t dir with the mesh
// (Moller and Trumbore, JGT 1997); infinity when it misses.
double FirstCrossing(const Surface& mesh, const Eigen::Vector3d& origin, const Eigen::Vector3d& dir)
{
  double best = std::numeric_limits<double>::infinity();
  for (const auto& t : mesh.triangles)
  {
    const Eigen::Vector3d& p0 = mesh.points[t[0]];
    const Eigen::Vector3d e1 = mesh.points[t[1]] - p0;
    const Eigen::Vector3d e2 = mesh.points[t[2]] - p0;
    const Eigen::Vector3d pv = dir.cross(e2);
    const double det = e1.dot(pv);
    if (std::abs(det) < 1e-14)
      continue;
    const Eigen::Vector3d tv = origin - p0;
    const double u = tv.dot(pv) / det;
    if (u < -1e-9 || u > 1.0 + 1e-9)
      continue;
    const Eigen::Vector3d qv = tv.cross(e1);
    const double v = dir.dot(qv) / det;
    if (v < -1e-9 || u + v > 1.0 + 1e-9)
      continue;
    const double distance = e2.dot(qv) / det;
    if (distance > 1e-9 && distance < best)
      best = distance;
  }
  return best;
}

std::string Format(const Eigen::Vector3d& p)
{
  std::ostringstream s;
  s << "(" << p.x() << ", " << p.y() << ", " << p.z() << ")";
  return s.str();
}
} // namespace

MeshTopology CheckMeshTopology(const Surface& mesh)
{
  RequireMesh(mesh, "CheckMeshTopology");
  // Per undirected edge: how often it is used low->high and high->low.
  std::unordered_map<unsigned long long, std::array<int, 2>> uses;
  uses.reserve(mesh.triangles.size() * 2);
  for (const auto& t : mesh.triangles)
  {
    for (int k = 0; k < 3; ++k)
    {
      const unsigned long long a = static_cast<unsigned>(t[k]), b = static_cast<unsigned>(t[(k + 1) % 3]);
      const unsigned long long key = a < b ? (a << 32 | b) : (b << 32 | a);
      ++uses[key][a < b ? 0 : 1];
    }
  }
  MeshTopology topology;
  topology.Edges = static_cast<long long>(uses.size());
  for (const auto& [key, count] : uses)
  {
    const int total = count[0] + count[1];
    if (total == 1)
      ++topology.BoundaryEdges;
    else if (total > 2)
      ++topology.NonManifoldEdges;
    else if (count[0] != 1)
      ++topology.InconsistentEdges;
  }
  return topology;
}

double SignedVolume(const Surface& mesh)
{
  RequireMesh(mesh, "SignedVolume");
  return SolidMoments(mesh, MeanPoint(mesh)).Volume;
}

Eigen::Vector3d TumourCentroid(const Surface& tumour)
{
  RequireMesh(tumour, "TumourCentroid");
  const Eigen::Vector3d origin = MeanPoint(tumour);
  const Moments m = SolidMoments(tumour, origin);
  RequireVolume(tumour, m.Volume, "TumourCentroid");
  return origin + m.First / m.Volume;
}

double WindingNumber(const Surface& mesh, const Eigen::Vector3d& point)
{
  RequireMesh(mesh, "WindingNumber");
  double solidAngle = 0.0;
  for (const auto& t : mesh.triangles)
  {
    const Eigen::Vector3d a = mesh.points[t[0]] - point;
    const Eigen::Vector3d b = mesh.points[t[1]] - point;
    const Eigen::Vector3d c = mesh.points[t[2]] - point;
    const double la = a.norm(), lb = b.norm(), lc = c.norm();
    // Van Oosterom and Strackee (IEEE TBME 1983): the signed solid angle of a triangle.
    const double numerator = a.dot(b.cross(c));
    const double denominator = la * lb * lc + a.dot(b) * lc + b.dot(c) * la + c.dot(a) * lb;
    solidAngle += 2.0 * std::atan2(numerator, denominator);
  }
  return solidAngle / (4.0 * M_PI);
}

Eigen::Matrix3d PrincipalAxes(const Surface& mesh)
{
  RequireMesh(mesh, "PrincipalAxes");
  const Eigen::Vector3d origin = MeanPoint(mesh);
  const Moments m = SolidMoments(mesh, origin);
  RequireVolume(mesh, m.Volume, "PrincipalAxes");
  const Eigen::Vector3d centre = m.First / m.Volume;
  const Eigen::Matrix3d covariance = m.Second / m.Volume - centre * centre.transpose();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver(covariance);
  // Eigen sorts ascending; the long axis has the largest second moment.
  Eigen::Matrix3d axes;
  for (int i = 0; i < 3; ++i)
    axes.col(i) = solver.eigenvectors().col(2 - i);
  return axes;
}

std::vector<Target> KidneyPoleTargets(const Surface& kidney, const PoleTargetOptions& options)
{
  if (!(std::isfinite(options.DepthBelowSurface) && options.DepthBelowSurface > 0.0))
  {
    throw std::invalid_argument("KidneyPoleTargets: DepthBelowSurface must be a positive number of mm, not " +
      std::to_string(options.DepthBelowSurface));
  }
  if (!(std::isfinite(options.DistanceFromPoleTip) && options.DistanceFromPoleTip > 0.0))
  {
    throw std::invalid_argument("KidneyPoleTargets: DistanceFromPoleTip must be a positive number of mm, not " +
      std::to_string(options.DistanceFromPoleTip));
  }
  if (options.TargetsPerPole < 1 || options.TargetsPerPole > 360)
  {
    throw std::invalid_argument("KidneyPoleTargets: TargetsPerPole must be 1..360, not " +
      std::to_string(options.TargetsPerPole));
  }
  RequireMesh(kidney, "KidneyPoleTargets");
  const Eigen::Vector3d centroid = TumourCentroid(kidney);
  const Eigen::Matrix3d axes = PrincipalAxes(kidney);

  Eigen::Vector3d axis = axes.col(0);
  if (axis.z() < 0.0)
    axis = -axis;
  Eigen::Vector3d reference = axes.col(1);
  Eigen::Index largest = 0;
  reference.cwiseAbs().maxCoeff(&largest);
  if (reference[largest] < 0.0)
    reference = -reference;
  // Re-orthogonalise so that the ring directions are exactly perpendicular to the axis.
  reference = (reference - reference.dot(axis) * axis).normalized();

  double top = -std::numeric_limits<double>::infinity();
  double bottom = std::numeric_limits<double>::infinity();
  for (const auto& p : kidney.points)
  {
    const double s = (p - centroid).dot(axis);
    top = std::max(top, s);
    bottom = std::min(bottom, s);
  }
  if (2.0 * options.DistanceFromPoleTip >= top - bottom)
  {
    std::ostringstream message;
    message << "KidneyPoleTargets: DistanceFromPoleTip " << options.DistanceFromPoleTip
            << " mm reaches past the middle of the organ (length " << (top - bottom) << " mm along its long axis)";
    throw std::invalid_argument(message.str());
  }

  std::vector<Target> targets;
  struct Pole
  {
    const char* Name;
    double Centre;
  };
  const Pole poles[2] = { { "upper_pole", top - options.DistanceFromPoleTip },
    { "lower_pole", bottom + options.DistanceFromPoleTip } };
  for (const Pole& pole : poles)
  {
    const Eigen::Vector3d centre = centroid + pole.Centre * axis;
    if (std::abs(WindingNumber(kidney, centre)) < 0.5)
    {
      throw std::runtime_error(std::string("KidneyPoleTargets: the ") + pole.Name + " ring centre " + Format(centre) +
        " is outside the mesh: the organ bends away from its long axis; choose a smaller DistanceFromPoleTip");
    }
    for (int k = 0; k < options.TargetsPerPole; ++k)
    {
      const double angle = 2.0 * M_PI * k / options.TargetsPerPole;
      const Eigen::Vector3d dir = Eigen::AngleAxisd(angle, axis) * reference;
      const double reach = FirstCrossing(kidney, centre, dir);
      const std::string label = std::string(pole.Name) + "_" + std::to_string(k + 1);
      if (!(reach > options.DepthBelowSurface))
      {
        std::ostringstream message;
        message << "KidneyPoleTargets: " << label << ": the surface is " << reach << " mm from the ring centre along "
                << Format(dir) << ", not more than the depth " << options.DepthBelowSurface << " mm";
        throw std::runtime_error(message.str());
      }
      const Eigen::Vector3d position = centre + (reach - options.DepthBelowSurface) * dir;
      if (std::abs(WindingNumber(kidney, position)) < 0.5)
      {
        throw std::runtime_error("KidneyPoleTargets: " + label + " at " + Format(position) + " is outside the mesh");
      }
      targets.push_back({ label, position });
    }
  }
  return targets;
}

} // namespace lapnav::segmentation
