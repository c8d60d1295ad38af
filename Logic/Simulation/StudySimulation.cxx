#include "StudySimulation.h"

#include "ClosestPointLocators.h"
#include "DeformationSimulation.h"
#include "Random.h"

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace lapnav::simulation
{
namespace
{
constexpr double Pi = 3.14159265358979323846;

void Require(bool ok, const std::string& message)
{
  if (!ok)
  {
    throw std::invalid_argument("study simulation: " + message);
  }
}

// The model with outward unit triangle normals, its centroid and its long axis.
struct Geometry
{
  const Surface* Model = nullptr;
  Points TriangleNormals;
  std::vector<double> TriangleAreas;
  Eigen::Vector3d Centroid = Eigen::Vector3d::Zero();
  Eigen::Vector3d LongAxis = Eigen::Vector3d::UnitZ(); ///< oriented to +z (superior)
  Eigen::Vector3d SecondAxis = Eigen::Vector3d::UnitX();
};

Geometry Analyse(const Surface& model)
{
  Require(model.points.size() >= 4, "the model has " + std::to_string(model.points.size()) + " points (at least 4)");
  Require(!model.triangles.empty(), "the model has no triangles");
  registration::RequireFinite(model.points, "study simulation: the model");
  Geometry g;
  g.Model = &model;
  double signedVolume = 0.0;
  for (const auto& t : model.triangles)
  {
    for (int k : t)
    {
      Require(k >= 0 && k < static_cast<int>(model.points.size()), "a triangle index is out of range");
    }
    const Eigen::Vector3d& a = model.points[t[0]];
    const Eigen::Vector3d& b = model.points[t[1]];
    const Eigen::Vector3d& c = model.points[t[2]];
    Eigen::Vector3d n = (b - a).cross(c - a);
    g.TriangleAreas.push_back(0.5 * n.norm());
    g.TriangleNormals.push_back(n.norm() > 0.0 ? Eigen::Vector3d(n.normalized()) : Eigen::Vector3d::Zero());
    signedVolume += a.dot(b.cross(c)) / 6.0;
  }
  // Inward winding would turn "facing the camera" into "facing away".
  if (signedVolume < 0.0)
  {
    for (Eigen::Vector3d& n : g.TriangleNormals)
    {
      n = -n;
    }
  }
  for (const Eigen::Vector3d& p : model.points)
  {
    g.Centroid += p;
  }
  g.Centroid /= static_cast<double>(model.points.size());
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();
  for (const Eigen::Vector3d& p : model.points)
  {
    covariance += (p - g.Centroid) * (p - g.Centroid).transpose();
  }
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eigen(covariance);
  g.LongAxis = eigen.eigenvectors().col(2);
  if (g.LongAxis.z() < 0.0)
  {
    g.LongAxis = -g.LongAxis;
  }
  g.SecondAxis = eigen.eigenvectors().col(1);
  int largest = 0;
  g.SecondAxis.cwiseAbs().maxCoeff(&largest);
  if (g.SecondAxis[largest] < 0.0)
  {
    g.SecondAxis = -g.SecondAxis;
  }
  return g;
}

// A duration of the timing model: mean `seconds`, log-normal spread.
double Duration(Random& random, double seconds, double variability)
{
  if (variability <= 0.0)
  {
    return seconds;
  }
  const double s = std::sqrt(std::log(1.0 + variability * variability));
  return seconds * std::exp(s * random.Normal() - 0.5 * s * s);
}

Eigen::Vector3d Tangent(const Eigen::Vector3d& v, const Eigen::Vector3d& normal)
{
  return v - v.dot(normal) * normal;
}

// Any unit vector perpendicular to `n`.
Eigen::Vector3d Perpendicular(const Eigen::Vector3d& n)
{
  Eigen::Vector3d seed = std::abs(n.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
  return Tangent(seed, n).normalized();
}

void CheckOptions(const SessionOptions& o)
{
  const NoiseModel& n = o.Noise;
  const TimingModel& t = o.Timing;
  auto finiteNonNegative = [](double v) { return std::isfinite(v) && v >= 0.0; };
  Require(finiteNonNegative(n.PointerFle), "PointerFle must be >= 0 mm, got " + std::to_string(n.PointerFle));
  Require(finiteNonNegative(n.LandmarkIdentification), "LandmarkIdentification must be >= 0 mm");
  Require(finiteNonNegative(n.BendingBias), "BendingBias must be >= 0 mm");
  Require(finiteNonNegative(n.SlipProbability) && n.SlipProbability <= 1.0, "SlipProbability must be in [0, 1]");
  Require(finiteNonNegative(n.SlipHeight), "SlipHeight must be >= 0 mm");
  Require(finiteNonNegative(n.MarkerHeight), "MarkerHeight must be >= 0 mm");
  Require(finiteNonNegative(n.MotionRotation) && n.MotionRotation <= 180.0, "MotionRotation must be in [0, 180] degrees");
  Require(finiteNonNegative(n.MotionTranslation), "MotionTranslation must be >= 0 mm");
  for (double v : { t.LandmarkSeconds, t.FiducialSeconds, t.StrokeSeconds, t.Variability, t.ResectionSeconds })
  {
    Require(finiteNonNegative(v), "timing values must be finite and >= 0");
  }
  Require(std::isfinite(t.TracingSpeed) && t.TracingSpeed > 0.0, "TracingSpeed must be > 0 mm/s");
  Require(o.SpareStrokes >= 0 && o.SpareStrokes <= 1000, "SpareStrokes must be in [0, 1000]");
  Require(o.SurfacePoints >= 1 && o.SurfacePoints <= 100000,
    "SurfacePoints must be in [1, 100000], got " + std::to_string(o.SurfacePoints));
  Require(std::isfinite(o.PointSpacing) && o.PointSpacing > 0.0, "PointSpacing must be > 0 mm");
  Require(std::isfinite(o.SampleSpacing) && o.SampleSpacing > 0.0 && o.SampleSpacing <= o.PointSpacing,
    "SampleSpacing must be in (0, PointSpacing] mm");
  Require(std::isfinite(o.MinimumStrokeLength) && o.MinimumStrokeLength > 0.0 &&
      o.MaximumStrokeLength >= o.MinimumStrokeLength && o.MaximumStrokeLength < 1e4,
    "stroke lengths must satisfy 0 < minimum <= maximum < 10 m");
  Require(o.Up.allFinite() && o.Up.norm() > 0.0, "Up must be a non-zero direction");
  Require(o.FiducialCount >= 3 && o.FiducialCount <= 64,
    "FiducialCount must be in [3, 64], got " + std::to_string(o.FiducialCount));
  Require(std::isfinite(o.FiducialRingRadius) && o.FiducialRingRadius > 0.0, "FiducialRingRadius must be > 0 mm");
  const ResectionDeformationModel& d = o.Deformation;
  Require(std::isfinite(d.Sigma) && d.Sigma > 0.0 && d.Sigma <= 1000.0, "Deformation.Sigma must be in (0, 1000] mm");
  Require(finiteNonNegative(d.Amplitude) && d.Amplitude < 1.6 * d.Sigma,
    "Deformation.Amplitude must be in [0, 1.6 Sigma) mm (a larger push folds the organ), got " +
      std::to_string(d.Amplitude));
  Require(d.TracePoints >= 0 && d.TracePoints <= 100000,
    "Deformation.TracePoints must be in [0, 100000], got " + std::to_string(d.TracePoints));
  Require(!o.IncisionCentre || o.IncisionCentre->allFinite(), "IncisionCentre must be finite");
}

// An area-uniform random point of the triangles `reachable` (total area
// `area`): the pointer's contact, and the triangle it lies on.
Eigen::Vector3d RandomSurfacePoint(Random& random, const Surface& model, const Geometry& g,
  const std::vector<int>& reachable, double area, int& triangle)
{
  double pick = random.Uniform(0.0, area);
  triangle = reachable.back();
  for (int i : reachable)
  {
    pick -= g.TriangleAreas[i];
    if (pick <= 0.0)
    {
      triangle = i;
      break;
    }
  }
  const auto& t = model.triangles[triangle];
  double u = random.Uniform();
  double v = random.Uniform();
  if (u + v > 1.0)
  {
    u = 1.0 - u;
    v = 1.0 - v;
  }
  return model.points[t[0]] + u * (model.points[t[1]] - model.points[t[0]]) +
    v * (model.points[t[2]] - model.points[t[0]]);
}
} // namespace

Eigen::Matrix4d RigidAbout(const Eigen::Matrix3d& rotation, const Eigen::Vector3d& centre, const Eigen::Vector3d& translation)
{
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m.topLeftCorner<3, 3>() = rotation;
  m.topRightCorner<3, 1>() = centre - rotation * centre + translation;
  return m;
}

std::vector<int> SpacedSamples(const Points& tips, double spacing)
{
  std::vector<int> kept;
  for (int i = 0; i < static_cast<int>(tips.size()); ++i)
  {
    if (kept.empty() || (tips[i] - tips[kept.back()]).norm() >= spacing)
    {
      kept.push_back(i);
    }
  }
  return kept;
}

Points CharacteristicLandmarks(const Surface& model, std::vector<std::string>* labels)
{
  Geometry g;
  {
    Surface points;
    Require(model.points.size() >= 4, "the model has " + std::to_string(model.points.size()) + " points (at least 4)");
    registration::RequireFinite(model.points, "study simulation: the model");
    // Only the vertices matter here; a fake triangle keeps Analyse's checks happy.
    points.points = model.points;
    points.triangles = { { 0, 1, 2 } };
    g = Analyse(points);
  }
  const Eigen::Vector3d directions[4] = { g.LongAxis, -g.LongAxis, g.SecondAxis, -g.SecondAxis };
  const char* names[4] = { "upper pole", "lower pole", "border A", "border B" };
  Points landmarks;
  for (int k = 0; k < 4; ++k)
  {
    double best = -std::numeric_limits<double>::infinity();
    Eigen::Vector3d bestPoint = g.Centroid;
    for (const Eigen::Vector3d& p : model.points)
    {
      double s = (p - g.Centroid).dot(directions[k]);
      if (s > best)
      {
        best = s;
        bestPoint = p;
      }
    }
    landmarks.push_back(bestPoint);
    if (labels)
    {
      labels->push_back(names[k]);
    }
  }
  return landmarks;
}

Eigen::Vector3d DeformedModelPoint(const Session& session, const Eigen::Vector3d& modelPoint)
{
  const double r2 = (modelPoint - session.DeformationCentre).squaredNorm();
  return modelPoint +
    session.DeformationDisplacement * std::exp(-r2 / (2.0 * session.DeformationSigma * session.DeformationSigma));
}

Points TrueSecondaryPositions(const Session& session, const Points& modelPoints)
{
  Points positions;
  for (const Eigen::Vector3d& p : modelPoints)
  {
    positions.push_back(registration::TransformPoint(session.ModelToTrackerSecondary, DeformedModelPoint(session, p)));
  }
  return positions;
}

Session SimulateSession(const Surface& model, const Points& plannedLandmarks, const SessionOptions& options)
{
  CheckOptions(options);
  Require(plannedLandmarks.size() >= 3,
    "at least 3 planned landmarks are needed, got " + std::to_string(plannedLandmarks.size()));
  registration::RequireFinite(plannedLandmarks, "study simulation: the planned landmarks");
  const Geometry g = Analyse(model);
  const NoiseModel& noise = options.Noise;
  const TimingModel& timing = options.Timing;
  Random random(options.Seed);
  Session session;

  // True pose: the anterior side (+y, RAS) towards the camera, any turn about
  // the vertical, a tilt of up to 10 degrees, somewhere within 5 cm of the origin.
  const Eigen::Vector3d up = options.Up.normalized();
  const Eigen::Matrix3d face = Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitY(), up).toRotationMatrix();
  const Eigen::Matrix3d turn = Eigen::AngleAxisd(random.Uniform(0.0, 2.0 * Pi), up).toRotationMatrix();
  const Eigen::Matrix3d rotation = random.SmallRotation(10.0) * turn * face;
  const Eigen::Vector3d place(random.Uniform(-50, 50), random.Uniform(-50, 50), random.Uniform(-50, 50));
  session.ModelToTracker = registration::ComposeTransform(rotation, place - rotation * g.Centroid);
  const Eigen::Vector3d upInModel = rotation.transpose() * up;
  auto toTracker = [&](const Eigen::Vector3d& p) { return registration::TransformPoint(session.ModelToTracker, p); };

  const registration::TriangleLocator all(model.points, model.triangles);
  std::vector<int> reachable;
  double reachableArea = 0.0;
  for (int i = 0; i < static_cast<int>(model.triangles.size()); ++i)
  {
    const auto& t = model.triangles[i];
    Eigen::Vector3d centre = (model.points[t[0]] + model.points[t[1]] + model.points[t[2]]) / 3.0;
    bool facing = g.TriangleNormals[i].dot(upInModel) > 0.2;
    bool uncovered = !noise.Cloth || (centre - g.Centroid).dot(g.LongAxis) >= 0.0;
    if (facing && uncovered && g.TriangleAreas[i] > 0.0)
    {
      reachable.push_back(i);
      reachableArea += g.TriangleAreas[i];
    }
  }
  if (reachable.empty())
  {
    throw std::runtime_error("study simulation: no part of the model faces the camera");
  }
  const registration::TriangleLocator reach(model.points, model.triangles, reachable);

  // 1. Landmarks: touched near the planned point, recorded with pointer noise.
  double clock = 0.0;
  session.LandmarkStart = clock;
  for (const Eigen::Vector3d& planned : plannedLandmarks)
  {
    registration::ClosestPoint onSurface = all.Closest(planned);
    const Eigen::Vector3d& n = g.TriangleNormals[onSurface.index];
    Eigen::Vector3d touched = all.Closest(onSurface.point + Tangent(random.Normal3(noise.LandmarkIdentification), n)).point;
    clock += Duration(random, timing.LandmarkSeconds, timing.Variability);
    session.Landmarks.push_back({ toTracker(touched) + random.Normal3(noise.PointerFle), clock, false });
  }

  // 2. Surface strokes on the reachable part, until enough 2 mm points.
  session.SurfaceStart = clock;
  int counted = 0;
  const double slipPerSample = noise.SlipProbability * options.SampleSpacing / options.PointSpacing;
  int guard = 0;
  const int spareStrokes = options.SpareStrokes;
  while (counted < options.SurfacePoints || static_cast<int>(session.SpareStrokes.size()) < spareStrokes)
  {
    if (++guard > 10000)
    {
      throw std::runtime_error("study simulation: the reachable surface is too small to trace " +
        std::to_string(options.SurfacePoints) + " points");
    }
    clock += Duration(random, timing.StrokeSeconds, timing.Variability);
    // An area-weighted random start on the reachable part.
    int triangle = 0;
    Eigen::Vector3d contact = RandomSurfacePoint(random, model, g, reachable, reachableArea, triangle);
    Eigen::Vector3d normal = g.TriangleNormals[triangle];
    Eigen::Vector3d heading = Tangent(random.UnitVector(), normal).normalized();
    const double length = random.Uniform(options.MinimumStrokeLength, options.MaximumStrokeLength);
    const int steps = static_cast<int>(std::ceil(length / options.SampleSpacing));
    std::vector<PointerSample> stroke;
    double slipLeft = 0.0;
    double slipHeight = 0.0;
    Points recorded;
    for (int s = 0; s <= steps; ++s)
    {
      if (s > 0)
      {
        heading = Eigen::AngleAxisd(random.Normal() * 8.0 * Pi / 180.0, normal) * heading;
        registration::ClosestPoint next = reach.Closest(contact + options.SampleSpacing * heading);
        Eigen::Vector3d step = next.point - contact;
        if (step.norm() < 0.5 * options.SampleSpacing)
        {
          // The edge of the reachable part (the cloth, the organ's side): turn back.
          heading = Eigen::AngleAxisd(Pi + random.Uniform(-1.0, 1.0), normal) * heading;
          heading = Tangent(heading, normal).normalized();
          continue;
        }
        session.TracedLength += step.norm();
        clock += step.norm() / timing.TracingSpeed;
        contact = next.point;
        normal = g.TriangleNormals[next.index];
        heading = Tangent(step, normal).normalized();
        if (slipLeft > 0.0)
        {
          slipLeft -= step.norm();
        }
        else if (random.Uniform() < slipPerSample)
        {
          slipLeft = random.Uniform(2.0, 8.0);
          slipHeight = noise.SlipHeight * random.Uniform(0.5, 1.5);
        }
      }
      const bool slipped = slipLeft > 0.0;
      Eigen::Vector3d tip = contact + noise.BendingBias * heading + (slipped ? slipHeight : 0.0) * normal;
      PointerSample sample{ toTracker(tip) + random.Normal3(noise.PointerFle), clock, slipped };
      session.OffSurfaceSamples += slipped ? 1 : 0;
      stroke.push_back(sample);
      recorded.push_back(sample.Tip);
    }
    if (counted < options.SurfacePoints)
    {
      counted += static_cast<int>(SpacedSamples(recorded, options.PointSpacing).size());
      session.Strokes.push_back(std::move(stroke));
    }
    else
    {
      session.SpareStrokes.push_back(std::move(stroke));
    }
  }

  // 3. Markers in a ring around the planned incision, recorded on their tops.
  Eigen::Vector3d centre;
  if (options.IncisionCentre)
  {
    centre = *options.IncisionCentre;
  }
  else
  {
    double best = -std::numeric_limits<double>::infinity();
    for (const Eigen::Vector3d& p : model.points)
    {
      if ((p - g.Centroid).dot(upInModel) > best)
      {
        best = (p - g.Centroid).dot(upInModel);
        centre = p;
      }
    }
  }
  registration::ClosestPoint centreOnSurface = all.Closest(centre);
  const Eigen::Vector3d centreNormal = g.TriangleNormals[centreOnSurface.index];
  const Eigen::Vector3d e1 = Perpendicular(centreNormal);
  const Eigen::Vector3d e2 = centreNormal.cross(e1);
  for (int i = 0; i < options.FiducialCount; ++i)
  {
    double angle = 2.0 * Pi * i / options.FiducialCount + random.Uniform(-15.0, 15.0) * Pi / 180.0;
    double radius = options.FiducialRingRadius * random.Uniform(0.8, 1.2);
    registration::ClosestPoint onSurface =
      all.Closest(centreOnSurface.point + radius * (std::cos(angle) * e1 + std::sin(angle) * e2));
    session.Fiducials.push_back(onSurface.point + noise.MarkerHeight * g.TriangleNormals[onSurface.index]);
  }
  session.FiducialStart = clock;
  for (const Eigen::Vector3d& m : session.Fiducials)
  {
    clock += Duration(random, timing.FiducialSeconds, timing.Variability);
    session.FiducialRecordings.push_back({ toTracker(m) + random.Normal3(noise.PointerFle), clock, false });
  }

  // 4. Resection: the organ moves; the markers are re-acquired in order.
  const Eigen::Vector3d centroidInTracker = toTracker(g.Centroid);
  const Eigen::Matrix4d motion = RigidAbout(random.SmallRotation(noise.MotionRotation), centroidInTracker,
    random.UnitVector() * random.Uniform(0.0, noise.MotionTranslation));
  session.ModelToTrackerSecondary = motion * session.ModelToTracker;
  clock += timing.ResectionSeconds;
  session.SecondaryStart = clock;
  // The optional push at the incision; it needs no random numbers, so the
  // rigid sessions' draws stay as they were.
  const ResectionDeformationModel& push = options.Deformation;
  if (push.Amplitude > 0.0)
  {
    const int location = static_cast<int>(std::distance(model.points.begin(),
      std::min_element(model.points.begin(), model.points.end(), [&](const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
        return (a - centreOnSurface.point).squaredNorm() < (b - centreOnSurface.point).squaredNorm();
      })));
    const deformable::GaussianDeformation<3> tool =
      deformable::ToolDeformation<3>(model.points, location, centreNormal.normalized(), push.Amplitude, true, push.Sigma);
    session.DeformationCentre = tool.centre;
    session.DeformationDisplacement = tool.displacement;
    session.DeformationSigma = tool.sigma;
  }
  for (const Eigen::Vector3d& m : session.Fiducials)
  {
    clock += Duration(random, timing.FiducialSeconds, timing.Variability);
    const Eigen::Vector3d moved = push.Amplitude > 0.0 ? DeformedModelPoint(session, m) : m;
    session.FiducialReacquisitions.push_back(
      { registration::TransformPoint(session.ModelToTrackerSecondary, moved) + random.Normal3(noise.PointerFle), clock,
        false });
  }
  // 5. Optional post-resection trace of the deformed, reachable surface, from
  // its own random stream (the rest of the session does not depend on it).
  if (push.TracePoints > 0)
  {
    Random traceRandom(options.Seed ^ 0x5DEECE66DULL);
    clock += Duration(traceRandom, timing.StrokeSeconds, timing.Variability);
    session.RefinementStart = clock;
    for (int k = 0; k < push.TracePoints; ++k)
    {
      int triangle = 0;
      const Eigen::Vector3d contact = RandomSurfacePoint(traceRandom, model, g, reachable, reachableArea, triangle);
      clock += options.PointSpacing / timing.TracingSpeed;
      session.PostResectionTrace.push_back({ registration::TransformPoint(session.ModelToTrackerSecondary,
                                               DeformedModelPoint(session, contact)) +
          traceRandom.Normal3(noise.PointerFle),
        clock, false });
    }
  }
  return session;
}
} // namespace lapnav::simulation
