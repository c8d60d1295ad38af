// vtkSlicerSegmentationLogic: the researcher workstation's scene logic, after
// 3D Slicer's vtkSlicerSegmentationsModuleLogic: reads a CT or a label map
// into volume nodes, segments an organ from seed points (Logic/Segmentation:
// random walker, Grady 2006; or fast marching + geodesic active contour),
// imports multi-label maps as named, coloured segments, converts segments to
// closed-surface model nodes (Slicer's flying edges + windowed sinc rule),
// and makes the study's target markups and the moving point cloud.
// Progress: vtkCommand::ProgressEvent with a double fraction as call data;
// GetProgressStage() names the stage. Errors: std::invalid_argument (bad
// input) and std::runtime_error (a file that cannot be read, failed work).
#ifndef vtkSlicerSegmentationLogic_h
#define vtkSlicerSegmentationLogic_h

#include "LabelMapSurface.h"
#include "SeededSegmentation.h"
#include "StudyTargets.h"

#include <vtkObject.h>
#include <vtkSmartPointer.h>

#include <map>
#include <string>
#include <vector>

class vtkMRMLImageGeometry;
class vtkMRMLMarkupsFiducialNode;
class vtkMRMLModelNode;
class vtkMRMLPointCloudNode;
class vtkMRMLScalarVolumeNode;
class vtkMRMLScene;
class vtkMRMLSegmentationNode;

class vtkSlicerSegmentationLogic : public vtkObject
{
public:
  static vtkSlicerSegmentationLogic* New();
  vtkTypeMacro(vtkSlicerSegmentationLogic, vtkObject);
  void PrintSelf(ostream& os, vtkIndent indent) override;

  void SetMRMLScene(vtkMRMLScene* scene);
  vtkMRMLScene* GetMRMLScene() const;

  /// The stage of the last ProgressEvent ("load", "random-walker", "surface kidney_left", ...).
  const std::string& GetProgressStage() const { return this->ProgressStage; }

  /// Reads a CT (NIfTI, NRRD, MHA or a DICOM series folder/file) as a scalar
  /// volume node, or a label map as a label map volume node, added to the
  /// scene; its storage node is not kept, so that saving the scene writes a
  /// copy beside the scene instead of over the input. Throws std::runtime_error
  /// with the reader's message, std::invalid_argument for an image that is not 3D.
  vtkMRMLScalarVolumeNode* LoadVolume(const std::string& path, const std::string& name, bool labelMap = false);

  struct SeedSegmentationResult
  {
    vtkMRMLSegmentationNode* Segmentation = nullptr; ///< owned by the scene
    lapnav::segmentation::SeededSegmentationResult Algorithm;
  };
  /// Segments one organ from seeds (RAS, world = the volume's RAS) into a new
  /// segmentation node named `segmentName`, label value 1, on the CT's grid.
  SeedSegmentationResult SegmentFromSeeds(vtkMRMLScalarVolumeNode* ct,
    const lapnav::segmentation::SeededSegmentationOptions& options, const std::string& segmentName);

  /// A segmentation node with one segment per label present (named from
  /// `names`, else "Segment_<label>"; coloured from the palette). Throws
  /// std::invalid_argument for a volume without integer voxels or with no label.
  vtkMRMLSegmentationNode* ImportLabelMap(vtkMRMLScalarVolumeNode* labels, const std::map<int, std::string>& names,
    const std::string& nodeName);
  /// TotalSegmentator's labels for the first abdominal organs (1 spleen,
  /// 2 kidney_right, 3 kidney_left, 4 gallbladder, 5 liver), and KiTS's
  /// (1 kidney, 2 tumor, 3 cyst).
  static std::map<int, std::string> TotalSegmentatorNames();
  static std::map<int, std::string> KiTSNames();

  /// One closed-surface model node per segment (all when `segmentIDs` is
  /// empty), named and coloured as its segment, referencing the segmentation
  /// (role "segmentation"). Throws std::invalid_argument for an unknown ID.
  std::vector<vtkMRMLModelNode*> ExportSegmentsToModels(vtkMRMLSegmentationNode* segmentation,
    const lapnav::segmentation::ClosedSurfaceOptions& options, const std::vector<std::string>& segmentIDs = {});
  /// One model holding every input model's triangles, with a cell array
  /// "SegmentIndex" telling them apart.
  vtkMRMLModelNode* MergeModels(const std::vector<vtkMRMLModelNode*>& models, const std::string& name);

  /// The study targets as a markups fiducial node: the kidney's pole targets
  /// (KidneyPoleTargets) and, when `tumour` is given, "tumour_centroid".
  /// Positions are world RAS (the models' transforms are applied).
  vtkMRMLMarkupsFiducialNode* CreateStudyTargets(vtkMRMLModelNode* kidney, vtkMRMLModelNode* tumour,
    const lapnav::segmentation::PoleTargetOptions& options, const std::string& name);

  /// The model's vertices (and normals) as a point-cloud node referencing the
  /// model (role "sourceModel"): the moving cloud of the deformable registration.
  vtkMRMLPointCloudNode* CreatePointCloudFromModel(vtkMRMLModelNode* model, const std::string& name);

  /// IJK-to-RAS of a volume's grid as an Eigen matrix.
  static Eigen::Matrix4d GetIJKToRAS(const vtkMRMLImageGeometry& geometry);

protected:
  vtkSlicerSegmentationLogic();
  ~vtkSlicerSegmentationLogic() override;

  void ReportProgress(double fraction, const std::string& stage);

private:
  vtkSmartPointer<vtkMRMLScene> Scene;
  std::string ProgressStage;

  vtkSlicerSegmentationLogic(const vtkSlicerSegmentationLogic&) = delete;
  void operator=(const vtkSlicerSegmentationLogic&) = delete;
};

#endif
