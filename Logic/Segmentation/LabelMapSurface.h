// Label map to closed surface, as 3D Slicer's binary-labelmap-to-closed-surface
// conversion rule does it (Slicer, Libs/vtkSegmentationCore/
// vtkBinaryLabelmapToClosedSurfaceConversionRule.cxx): discrete flying edges
// (Schroeder, Maynard, Geveci, IEEE LDAV 2015), windowed-sinc smoothing
// (Taubin, Zhang, Golub, ECCV 1996) with pass band 10^(-4 s) and 20 + 40 s
// iterations for a smoothing factor s, optional decimation (Schroeder,
// Zarge, Lorensen, SIGGRAPH 1992) and point normals.
#ifndef LapNavLabelMapSurface_h
#define LapNavLabelMapSurface_h

#include <Eigen/Core>

#include <vtkSmartPointer.h>

#include <map>
#include <string>

class vtkImageData;
class vtkPolyData;

namespace lapnav::segmentation
{

struct ClosedSurfaceOptions
{
  /// Slicer's "Smoothing factor" (0 = none, 0.5 = Slicer's default, at most 1).
  double SmoothingFactor = 0.5;
  /// Fraction of triangles to remove (0 = no decimation, below 1).
  double DecimationFactor = 0.0;
  bool ComputeNormals = true;
  /// Slicer stops after smoothing, which shrinks thin structures (a 3 mm
  /// vessel loses a third or more of its volume). With this on, the smoothed
  /// surface is finally offset along its normals until it encloses the
  /// label's voxel volume (to 0.1 %), as Desbrun et al. (SIGGRAPH 1999)
  /// restore the volume after fairing; the shape and topology are kept.
  bool PreserveVolume = true;
};

/// The closed surface (RAS mm, outward-facing triangles, point normals) of
/// the voxels of `labelMap` equal to `labelValue`, on a grid placed by
/// `ijkToRas`. Throws std::invalid_argument for a bad image or options, and
/// for a label with no voxel ("empty label" with the value).
vtkSmartPointer<vtkPolyData> LabelMapToClosedSurface(vtkImageData* labelMap, const Eigen::Matrix4d& ijkToRas,
  int labelValue, const ClosedSurfaceOptions& options = {});

/// Voxel count of every non-zero label.
std::map<int, long long> LabelVoxelCounts(vtkImageData* labelMap);

/// Enclosed volume (mm^3) of a closed poly data surface (triangles; positive
/// when they face outwards).
double EnclosedVolume(vtkPolyData* surface);

} // namespace lapnav::segmentation

#endif
