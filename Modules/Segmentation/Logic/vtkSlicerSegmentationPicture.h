// A picture of a segmentation result for reports and the documentation: the
// models over the CT's axial slice through their centre, rendered off screen
// (Logic/Pictures) from anterior-superior-left, as Slicer's 3D view shows
// a slice and models together.
#ifndef vtkSlicerSegmentationPicture_h
#define vtkSlicerSegmentationPicture_h

#include <string>
#include <vector>

class vtkMRMLMarkupsFiducialNode;
class vtkMRMLModelNode;
class vtkMRMLScalarVolumeNode;

namespace lapnav::segmentation
{
struct SegmentationPictureOptions
{
  int Width = 1000;
  int Height = 750;
  double WindowHu = 400.0; ///< abdominal window
  double LevelHu = 40.0;
  double ModelOpacity = 0.6; ///< so that the targets inside show
};

/// Renders `models` (their display colours) and the optional `targets` over
/// the axial CT slice nearest the models' centre and writes `pngPath`
/// atomically. Throws std::invalid_argument for no CT or no model and
/// std::runtime_error when there is no display (run under xvfb-run) or the
/// file cannot be written.
void WriteSegmentationPicture(vtkMRMLScalarVolumeNode* ct, const std::vector<vtkMRMLModelNode*>& models,
  vtkMRMLMarkupsFiducialNode* targets, const std::string& pngPath, const SegmentationPictureOptions& options = {});
} // namespace lapnav::segmentation

#endif
