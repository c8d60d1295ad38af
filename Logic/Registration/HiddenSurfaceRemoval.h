// Hidden-surface removal for surface registration: keep only the part of a
// model that a camera or pointer at a known position can see, by back-face
// culling (Foley et al., Computer Graphics 1990, 15.2.4; as NifTK's ICP) and
// optionally by casting a ray from each face's centroid to the viewpoint.
#ifndef LapNavHiddenSurfaceRemoval_h
#define LapNavHiddenSurfaceRemoval_h

#include "RegistrationTypes.h"

namespace lapnav::registration
{

struct VisibilityOptions
{
  /// Also drop front faces whose centroid is hidden behind another face.
  bool rayCasting = false;
};

/// 1 for each triangle whose outward normal (right-hand rule on its vertex
/// order) points towards `viewpoint`, i.e. (viewpoint - centroid) . normal > 0;
/// with ray casting, also unoccluded. Throws std::invalid_argument on bad indices.
std::vector<unsigned char> VisibleTriangles(const Points& vertices, const std::vector<std::array<int, 3>>& triangles,
                                            const Eigen::Vector3d& viewpoint, const VisibilityOptions& options = {});

/// The visible part of `surface`: with triangles, the visible triangles and
/// the vertices they use (with their normals); without triangles, the points
/// whose normal faces `viewpoint` (needs normals; ray casting needs triangles).
Surface VisiblePart(const Surface& surface, const Eigen::Vector3d& viewpoint, const VisibilityOptions& options = {});

} // namespace lapnav::registration

#endif
