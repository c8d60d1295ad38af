// Compares the content of two scenes node by node (matched by ID): what a
// saved-and-reloaded scene must reproduce, and what the regression tests on
// saved scenes check. Geometry is compared in world (RAS) coordinates, so a
// transform written the wrong way round shows up as a coordinate difference.
#ifndef vtkMRMLSceneComparison_h
#define vtkMRMLSceneComparison_h

#include <string>
#include <vector>

class vtkMRMLScene;

namespace mrmlcompare
{
struct Report
{
  int NodesCompared = 0;
  /// Largest distance between corresponding points, vertices, control
  /// points, voxel centres or transformed probe points, in mm.
  double MaxCoordinateDifference = 0.0;
  /// Largest absolute difference of corresponding voxel values.
  double MaxVoxelDifference = 0.0;
  /// Every difference found beyond the tolerance, one sentence each.
  std::vector<std::string> Differences;
  bool Identical() const { return this->Differences.empty(); }
};

/// `tolerance` (mm) applies to coordinates; voxel values must match exactly.
/// Storage nodes are not compared (file names change when a scene moves).
Report CompareScenes(vtkMRMLScene* expected, vtkMRMLScene* actual, double tolerance = 1e-6);
} // namespace mrmlcompare

#endif
