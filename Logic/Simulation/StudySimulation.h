// The simulated OR session of the two-step registration study (Joeres,
// Mielke and Hansen, IJCARS: primary registration by landmarks and a traced
// surface, four artificial fiducials stored in model coordinates, secondary
// registration after resection). A virtual phantom (the organ model in a
// random true pose) is touched by a tracked pointer whose recordings carry
// the error sources the paper names: localisation noise (isotropic Gaussian
// FLE), landmark identification error, pointer bending under lateral load (a
// bias along the surface in the direction of travel), tip slip-off (points
// recorded above the surface), a cloth over half of the organ, and organ
// motion between the primary and the secondary registration. Time follows a
// per-acquisition model, not the wall clock. Documentation/Workflow.md lists
// every model and its default.
#ifndef lapnav_simulation_StudySimulation_h
#define lapnav_simulation_StudySimulation_h

#include "RegistrationTypes.h"

#include <Eigen/Core>

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace lapnav::simulation
{
using registration::Points;
using registration::Surface;

/// Error sources of the pointer and the phantom (lengths in mm, angles in degrees).
struct NoiseModel
{
  /// Pointer localisation error: isotropic Gaussian, this standard deviation
  /// on each axis, independent for every recorded tip position.
  double PointerFle = 0.5;
  /// Where a participant touches an anatomical landmark differs from where it
  /// was planned on the model: isotropic Gaussian in the tangent plane, this
  /// standard deviation per tangent axis, then back onto the surface.
  double LandmarkIdentification = 3.0;
  /// Lateral load bends the pointer while it is dragged over the surface: the
  /// recorded tip leads the contact point by this much along the direction of travel.
  double BendingBias = 1.0;
  /// Chance per 2 mm of traced path that the tip slips off and records
  /// points above the surface for 2 to 8 mm of travel ...
  double SlipProbability = 0.03;
  /// ... at a height uniform in [0.5, 1.5] times this.
  double SlipHeight = 3.0;
  /// A cloth covers the lower (inferior) half of the organ: surface tracing
  /// reaches only the upper half of the exposed side.
  bool Cloth = true;
  /// The pointer touches the top of an adhesive marker, this far above the surface.
  double MarkerHeight = 1.0;
  /// After resection the organ has moved: a rotation about a random axis by
  /// up to this angle (about its centroid) ...
  double MotionRotation = 10.0;
  /// ... and a translation of up to this length in a random direction.
  double MotionTranslation = 20.0;
};

/// Per-acquisition time model (seconds; Variability is the relative
/// standard deviation of a log-normal factor applied to each duration).
struct TimingModel
{
  double LandmarkSeconds = 10.0; ///< find, place and record one landmark
  double FiducialSeconds = 9.0;  ///< find and record one marker
  double StrokeSeconds = 3.0;    ///< place the pointer and press the pedal, per stroke
  double TracingSpeed = 10.0;    ///< mm/s while the pedal is held
  double Variability = 0.25;
  /// Time between fiducial storage and the start of the secondary registration.
  double ResectionSeconds = 1800.0;
};

/// Optional post-resection deformation of the organ (off by default): a
/// smooth tool-like push at the incision (lapnav::deformable::ToolDeformation,
/// a Gaussian displacement field tilted 45 degrees from the inward normal),
/// in model coordinates, after the rigid organ motion. The re-acquired
/// markers move with it, and so do the true target positions.
struct ResectionDeformationModel
{
  double Amplitude = 0.0; ///< displacement at the incision, mm; 0: the organ only moves rigidly
  double Sigma = 25.0;    ///< width of the push, mm (Amplitude / Sigma < 1.6: no fold)
  /// Points of a post-resection surface trace on the deformed, reachable
  /// part of the organ (area-uniform, with the pointer FLE; no bending or
  /// slip-off); 0: none. The secondary registration's FFD refinement uses it.
  int TracePoints = 0;
};

struct SessionOptions
{
  ResectionDeformationModel Deformation;
  NoiseModel Noise;
  TimingModel Timing;
  /// Strokes are traced until at least this many points 2 mm apart would be recorded.
  int SurfacePoints = 250;
  /// Strokes traced again when the workflow refused some (the tip left the
  /// surface): played only while the workflow still needs points.
  int SpareStrokes = 6;
  double PointSpacing = 2.0;   ///< the workflow's spacing rule, used to count
  double SampleSpacing = 0.5;  ///< path length between two tracker samples
  double MinimumStrokeLength = 40.0;
  double MaximumStrokeLength = 120.0;
  /// The camera's (and the pointer's) side in tracker coordinates: the organ's
  /// anterior side faces it, and only faces turned towards it are reachable.
  Eigen::Vector3d Up = Eigen::Vector3d::UnitZ();
  int FiducialCount = 4;
  /// Radius of the ring of markers around the planned incision.
  double FiducialRingRadius = 20.0;
  /// The planned incision (model coordinates); empty: the top of the exposed side.
  std::optional<Eigen::Vector3d> IncisionCentre;
  std::uint64_t Seed = 1;
};

/// One tracked tip position (tracker coordinates, mm) at the session's clock (s).
struct PointerSample
{
  Eigen::Vector3d Tip = Eigen::Vector3d::Zero();
  double Timestamp = 0.0;
  bool OffSurface = false; ///< recorded after the tip slipped off
};

/// Everything the pointer recorded in one simulated session, and the truth.
struct Session
{
  Eigen::Matrix4d ModelToTracker = Eigen::Matrix4d::Identity();          ///< true pose, primary
  Eigen::Matrix4d ModelToTrackerSecondary = Eigen::Matrix4d::Identity(); ///< true pose after resection
  std::vector<PointerSample> Landmarks;            ///< one per planned landmark, in order
  std::vector<std::vector<PointerSample>> Strokes; ///< dense samples while the pedal is held
  std::vector<std::vector<PointerSample>> SpareStrokes; ///< traced again if needed, after Strokes
  Points Fiducials;                                ///< true marker tops, model coordinates
  std::vector<PointerSample> FiducialRecordings;   ///< before resection
  std::vector<PointerSample> FiducialReacquisitions; ///< after resection, same order
  /// When each acquisition step began on the session's clock.
  double LandmarkStart = 0.0;
  double SurfaceStart = 0.0;
  double FiducialStart = 0.0;
  double SecondaryStart = 0.0;
  int OffSurfaceSamples = 0;
  double TracedLength = 0.0; ///< mm, true contact path
  /// The post-resection deformation (model coordinates; zero displacement: none).
  Eigen::Vector3d DeformationCentre = Eigen::Vector3d::Zero();
  Eigen::Vector3d DeformationDisplacement = Eigen::Vector3d::Zero();
  double DeformationSigma = 1.0;
  /// The post-resection surface trace (tracker coordinates) and when it began.
  std::vector<PointerSample> PostResectionTrace;
  double RefinementStart = 0.0;
};

/// Where a model point is after resection, still in model coordinates (the
/// deformation applied; the point itself without one).
Eigen::Vector3d DeformedModelPoint(const Session& session, const Eigen::Vector3d& modelPoint);
/// The true tracker positions of model points after resection: ModelToTrackerSecondary
/// applied to their deformed positions (the ground truth of the secondary TRE).
Points TrueSecondaryPositions(const Session& session, const Points& modelPoints);

/// Simulates one participant: random true pose, landmark acquisition of the
/// planned landmarks (model coordinates), surface strokes, fiducial placement
/// and recording, organ motion and fiducial re-acquisition. `model` needs
/// triangles (normals are derived when absent). Throws std::invalid_argument
/// for an empty or non-finite model, fewer than three landmarks, bad options.
Session SimulateSession(const Surface& model, const Points& plannedLandmarks, const SessionOptions& options);

/// The landmarks a planner picks on a kidney model: the vertices farthest
/// along both directions of its first two principal axes (the poles and the
/// lateral and medial borders), labelled "upper pole", "lower pole",
/// "border A", "border B" (upper: towards +z). Throws for fewer than 4 vertices.
Points CharacteristicLandmarks(const Surface& model, std::vector<std::string>* labels = nullptr);

/// The tips recorded when keeping one point per `spacing` mm of travel: a
/// sample is kept when it lies at least `spacing` from the last kept one
/// (the first is always kept). The workflow applies the same rule.
std::vector<int> SpacedSamples(const Points& tips, double spacing);

/// A rigid transform from a rotation (about `centre`) and a translation.
Eigen::Matrix4d RigidAbout(const Eigen::Matrix3d& rotation, const Eigen::Vector3d& centre, const Eigen::Vector3d& translation);
} // namespace lapnav::simulation

#endif
