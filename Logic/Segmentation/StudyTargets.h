// Study targets on a segmented organ model: the tumour centroid and the
// virtual targets around each kidney pole at which the two-step registration
// study (Joeres, Mielke, Hansen, IJCARS) measures the TRE. The paper only
// says "four virtual targets around each pole"; the rule below makes that
// reproducible. Volume, centroid and second moments of the closed mesh come
// from the divergence theorem (signed tetrahedra, Mirtich, JGT 1996); the
// inside test is the generalised winding number (Jacobson et al., SIGGRAPH 2013).
#ifndef LapNavStudyTargets_h
#define LapNavStudyTargets_h

#include "RegistrationTypes.h"

#include <Eigen/Core>

#include <string>
#include <vector>

namespace lapnav::segmentation
{

/// A named target point (RAS mm, in the coordinates of the mesh it came from).
struct Target
{
  std::string Label;
  Eigen::Vector3d Position = Eigen::Vector3d::Zero();
};

/// The rule for the pole targets (all lengths in mm):
///  1. The long axis is the principal axis of the solid's second moments
///     (largest eigenvalue); it is oriented so that it points superior (+S in
///     RAS; +z of the mesh) and passes through the volume centroid.
///  2. Each pole tip is the extreme vertex projection on that axis: "upper"
///     at the largest, "lower" at the smallest.
///  3. The centre of a pole's ring is the axis point DistanceFromPoleTip from
///     the tip towards the centroid.
///  4. From that centre, TargetsPerPole rays perpendicular to the axis leave
///     at equal angle steps (90 deg for four), the first along the second
///     principal axis (its sign chosen so that its largest component is
///     positive), the next ones turning right-handed about the long axis.
///     Each ray's first crossing of the surface is the surface point; the
///     target lies DepthBelowSurface back along the ray, towards the axis.
///  5. Every centre and target must be inside the mesh (winding number > 1/2)
///     and each ray must leave the surface farther than DepthBelowSurface
///     from the centre; otherwise the function throws rather than return a
///     target outside the organ.
/// Labels: "upper_pole_1" ... "upper_pole_4", "lower_pole_1" ... "lower_pole_4".
struct PoleTargetOptions
{
  double DepthBelowSurface = 10.0;
  double DistanceFromPoleTip = 20.0;
  int TargetsPerPole = 4;
};

/// The virtual targets around both poles of a closed, triangulated kidney
/// model (upper pole first). Throws std::invalid_argument for a surface that
/// is empty, not finite, without triangles or not closed (zero volume) and
/// for bad options (a mesh with more than 0.1 % of its edges on
/// a boundary or non-manifold is "not closed");
/// std::runtime_error when a target cannot lie inside the
/// mesh under the rule (the message names the pole and the ray).
std::vector<Target> KidneyPoleTargets(const lapnav::registration::Surface& kidney,
  const PoleTargetOptions& options = {});

/// Volume centroid of a closed triangle mesh by the divergence theorem
/// (independent of the triangles' orientation as long as it is consistent).
/// Throws std::invalid_argument for an empty mesh, NaN/inf vertices, bad
/// indices or a mesh that encloses no volume.
Eigen::Vector3d TumourCentroid(const lapnav::registration::Surface& tumour);

/// Enclosed volume (mm^3, positive for outward-facing triangles, negative for
/// inward-facing ones) of a closed triangle mesh.
double SignedVolume(const lapnav::registration::Surface& mesh);

/// Edge counts that tell whether a triangle mesh bounds a solid: a closed,
/// consistently oriented (watertight) mesh has all three zero.
struct MeshTopology
{
  long long Edges = 0;             ///< distinct undirected edges
  long long BoundaryEdges = 0;     ///< used by one triangle only
  long long NonManifoldEdges = 0;  ///< used by more than two triangles
  long long InconsistentEdges = 0; ///< used twice in the same direction (flipped neighbours)
  bool IsClosedAndOriented() const { return BoundaryEdges == 0 && NonManifoldEdges == 0 && InconsistentEdges == 0; }
};
MeshTopology CheckMeshTopology(const lapnav::registration::Surface& mesh);

/// Generalised winding number of `point` with respect to a closed mesh:
/// about +-1 inside, 0 outside.
double WindingNumber(const lapnav::registration::Surface& mesh, const Eigen::Vector3d& point);

/// Solid-body principal axes: columns sorted by decreasing second moment
/// about the volume centroid (the first column is the long axis).
Eigen::Matrix3d PrincipalAxes(const lapnav::registration::Surface& mesh);

} // namespace lapnav::segmentation

#endif
