// vtkSlicerRegistrationWorkflowLogic: the two-step OR registration workflow
// of Joeres, Mielke and Hansen (IJCARS): a primary registration before the
// resection, aiming at accuracy (landmarks -> paired-point initial alignment,
// traced surface -> ICP), four artificial fiducials stored in model
// coordinates through the inverse of the primary registration, and a fast
// secondary registration after the resection (re-acquired fiducials ->
// paired-point). Algorithms: Logic/Registration (Arun 1987, Besl and McKay
// 1992, Fitzpatrick, West and Maurer 1998).
//
// The state lives in a parameter node (vtkMRMLScriptedModuleNode, module
// "RegistrationWorkflow"): the step, the settings, each step's start time and
// task completion time (TCT), the results, and node references by role to
// every node the workflow keeps, so a saved scene resumes where it stopped.
// Every action checks its input first and, when it refuses, says why and
// leaves every node unchanged; every accepted action can be undone (the undo
// history belongs to the session, not to the scene file).
//
// Coordinates: the model and the planned landmarks in model coordinates; the
// pointer's recordings in tracker coordinates (world); the registrations are
// ModelToTracker transforms, and the model is moved under the newest one
// (Slicer's "model under the registration transform" layout).
#ifndef vtkSlicerRegistrationWorkflowLogic_h
#define vtkSlicerRegistrationWorkflowLogic_h

#include "IterativeClosestPoint.h"
#include "RegistrationTypes.h"

#include <vtkObject.h>
#include <vtkSmartPointer.h>

#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

class vtkMRMLBSplineTransformNode;
class vtkMRMLLinearTransformNode;
class vtkMRMLMarkupsFiducialNode;
class vtkMRMLModelNode;
class vtkMRMLNode;
class vtkMRMLPointCloudNode;
class vtkMRMLScene;
class vtkMRMLScriptedModuleNode;
class vtkPolyData;
class vtkSlicerDeformableRegistrationLogic;
class vtkSlicerRegistrationLogic;
namespace lapnav::simulation
{
struct Session;
class SamplePlayer;
}
namespace lapnav::registration
{
class TriangleLocator;
}

class vtkSlicerRegistrationWorkflowLogic : public vtkObject
{
public:
  static vtkSlicerRegistrationWorkflowLogic* New();
  vtkTypeMacro(vtkSlicerRegistrationWorkflowLogic, vtkObject);
  void PrintSelf(ostream& os, vtkIndent indent) override;

  /// Changing the scene forgets the parameter node and the undo history.
  void SetMRMLScene(vtkMRMLScene* scene);
  vtkMRMLScene* GetMRMLScene() const;

  static const char* GetModuleName() { return "RegistrationWorkflow"; }

  enum Step
  {
    Planning = 0,     ///< four or more landmarks on the model
    LandmarkAcquisition,      ///< touch them in order; paired-point initial alignment
    SurfaceAcquisition,        ///< trace the surface with the pedal held; ICP: primary registration
    FiducialStorage,        ///< record the artificial markers; store them in model coordinates
    SecondaryRegistration, ///< after resection: re-acquire them in order; paired-point
    Complete,
    NumberOfSteps
  };
  /// "planning", "landmarkAcquisition", "surfaceAcquisition", "fiducialStorage",
  /// "secondaryRegistration", "complete".
  static const char* GetStepName(Step step);
  /// False for an unknown name.
  static bool GetStepFromName(const std::string& name, Step& step);

  /// Node reference roles on the parameter node.
  static const char* ModelRole() { return "model"; }
  static const char* PlannedLandmarksRole() { return "plannedLandmarks"; }
  static const char* AcquiredLandmarksRole() { return "acquiredLandmarks"; }
  static const char* SurfacePointsRole() { return "surfacePoints"; }
  static const char* InitialAlignmentRole() { return "initialAlignment"; }
  static const char* PrimaryRegistrationRole() { return "primaryRegistration"; }
  static const char* AcquiredFiducialsRole() { return "acquiredFiducials"; }
  static const char* StoredFiducialsRole() { return "storedFiducials"; }
  static const char* ReacquiredFiducialsRole() { return "reacquiredFiducials"; }
  static const char* SecondaryRegistrationRole() { return "secondaryRegistration"; }
  /// Optional, created by RefineSecondary: the B-spline (world <- world) FFD
  /// refinement, parent of the secondary registration, and the post-resection
  /// surface points it was fitted to (tracker coordinates).
  static const char* SecondaryRefinementRole() { return "secondaryRefinement"; }
  static const char* RefinementSurfacePointsRole() { return "refinementSurfacePoints"; }
  /// Optional: targets in model coordinates (the Fitzpatrick prediction and, with
  /// the ground truth of a simulated session, the TRE).
  static const char* TargetsRole() { return "targets"; }
  /// Optional (simulation only): the true ModelToTracker before and after resection.
  static const char* TruePrimaryRole() { return "groundTruthPrimary"; }
  static const char* TrueSecondaryRole() { return "groundTruthSecondary"; }

  /// Stored in the parameter node; change them with SetSettings.
  struct Settings
  {
    int MinimumLandmarks = 4;
    int MinimumSurfacePoints = 200;
    double SurfacePointSpacing = 2.0; ///< mm of travel between two recorded surface points
    int FiducialCount = 4;
    /// Refuse surface points, fiducials and planned landmarks farther than
    /// this from the model surface (mm).
    double MaximumDistanceFromSurface = 10.0;
    /// Refuse an initial alignment in which a landmark misses its planned point by more than this (mm).
    double MaximumLandmarkResidual = 15.0;
    /// Two recordings closer than this (mm) are the same point twice.
    double DuplicateTolerance = 1.0;
    /// Second singular value / first of the centred points below this: collinear.
    double CollinearityTolerance = 1e-2;
    lapnav::registration::IcpMethod IcpMethod = lapnav::registration::IcpMethod::PointToSurface;
    /// Hidden-surface removal in the ICP: only the model part facing Viewpoint
    /// (tracker coordinates, e.g. the laparoscope) is matched.
    bool HiddenSurfaceRemoval = false;
    Eigen::Vector3d Viewpoint = Eigen::Vector3d(0.0, 0.0, 500.0);
    int MaximumIcpIterations = 100;
  };

  struct Result
  {
    bool Success = false;
    std::string Message; ///< why it was refused, or what was done
  };

  /// Creates a parameter node and the nodes it keeps (empty markups, point
  /// cloud and transforms) for `model`, which must be in the scene, at the
  /// top of the transform hierarchy, with triangles. Makes it current.
  /// Returns nullptr (GetLastError says why) on bad input.
  vtkMRMLScriptedModuleNode* StartWorkflow(vtkMRMLModelNode* model, const std::string& name = "RegistrationWorkflow");
  /// Resumes the workflow kept in `node` (for instance from a reloaded scene).
  /// False, with the current workflow unchanged, when it is not a complete
  /// workflow parameter node.
  bool SetParameterNode(vtkMRMLScriptedModuleNode* node);
  vtkMRMLScriptedModuleNode* GetParameterNode() const;
  /// The first workflow parameter node in `scene`, or nullptr.
  static vtkMRMLScriptedModuleNode* FindParameterNode(vtkMRMLScene* scene);
  const std::string& GetLastError() const { return this->LastError; }

  Step GetCurrentStep() const;
  Settings GetSettings() const;
  Result SetSettings(const Settings& settings);

  /// The node kept under `role` (nullptr without a workflow).
  vtkMRMLNode* GetNode(const char* role) const;
  vtkMRMLModelNode* GetModelNode() const;

  /// Sets when the current step started (the source's clock, s). Without it a
  /// step starts when the previous one completed.
  Result StartStep(double timestamp);
  /// Task completion time of a completed step (s), or -1.
  double GetTaskCompletionTime(Step step) const;

  // --- 1. planning ---
  /// The planned landmarks in model coordinates, with labels (empty: "L1", ...).
  Result PlanLandmarks(const lapnav::registration::Points& modelPoints, const std::vector<std::string>& labels,
    double timestamp);
  // --- 2. landmark acquisition ---
  /// Index of the landmark to touch next (highlighted: the only selected one), -1 when done.
  int GetNextLandmarkIndex() const;
  std::string GetNextLandmarkLabel() const;
  Result AcquireLandmark(const Eigen::Vector3d& trackerPoint, double timestamp);
  /// Paired-point registration of the planned onto the acquired landmarks.
  Result RegisterInitialAlignment(double timestamp);
  // --- 3. surface acquisition ---
  /// One stroke (pedal held): the tips in order; one point per
  /// SurfacePointSpacing of travel is kept. Refused as a whole when a kept
  /// point is too far from the model under the initial alignment.
  Result AddSurfaceStroke(const lapnav::registration::Points& tips, const std::vector<double>& timestamps);
  int GetNumberOfSurfacePoints() const;
  /// ICP of the surface points onto the model from the initial alignment:
  /// PreparePrimary, ComputePrimaryJob and ApplyPrimary in one call.
  Result RegisterPrimary(double timestamp);

  /// RegisterPrimary split so that a GUI can run the ICP (seconds on a large
  /// trace) on a worker thread while the scene stays responsive:
  /// PreparePrimary (GUI thread) checks the step and copies every input (the
  /// surface points, the model surface, the ICP options) into the job, or
  /// returns nullptr with `refusal` saying why (the state is unchanged either way);
  /// ComputePrimaryJob touches no node and no logic, so it may run on any
  /// thread, while the GUI thread keeps reading (and even changing) the scene;
  /// ApplyPrimary (GUI thread) writes the result exactly as RegisterPrimary
  /// does, undoable, and refuses, changing nothing, when the workflow changed
  /// since Prepare (an undo, a new stroke, new settings, an edited point
  /// cloud, another workflow) or the job failed or was not computed.
  struct PrimaryJob;
  std::shared_ptr<PrimaryJob> PreparePrimary(double timestamp, Result& refusal);
  /// `progress` (may be empty) gets 0 before the ICP and 1 after it: the ICP
  /// has no progress of its own. Never throws: failures go to job.Error.
  static void ComputePrimaryJob(PrimaryJob& job, const std::function<void(double fraction)>& progress);
  Result ApplyPrimary(const PrimaryJob& job);
  // --- 4. fiducial placement and storage ---
  Result AcquireFiducial(const Eigen::Vector3d& trackerPoint, double timestamp);
  /// Stores the recorded fiducials in model coordinates (inverse primary registration).
  Result StoreAcquiredFiducials(double timestamp);
  // --- 5. secondary registration ---
  int GetNextFiducialIndex() const;
  std::string GetNextFiducialLabel() const;
  Result ReacquireFiducial(const Eigen::Vector3d& trackerPoint, double timestamp);
  /// The next stored fiducial cannot be found any more (lost in the resection).
  Result SkipFiducial(double timestamp);
  /// Paired-point registration of the stored onto the re-acquired fiducials.
  Result RegisterSecondary(double timestamp);

  // --- optional: FFD refinement of the secondary registration ---
  /// After the secondary registration, when a surface has been traced again
  /// after the resection: a B-spline free-form deformation (Rueckert et al.
  /// 1999; Logic/Deformable with its defaults, except that each traced point
  /// is matched to the model, as a partial view needs) of the model under the
  /// secondary registration onto `trackerSurfacePoints`. The result goes into
  /// a new B-spline transform node (role secondaryRefinement) above the
  /// secondary registration, so the model, the stored fiducials and the
  /// targets under it follow; records "refinementRmseBefore",
  /// "refinementRmseAfter" (closest-point RMSE trace -> model, mm),
  /// "refinementMinimumJacobian" (min det J over the model's box),
  /// "refinementSurfacePoints" and the TCT "tct.secondaryRefinement"
  /// (timestamp - the step's start: call StartStep when the trace begins).
  /// Undoable; refused, changing nothing, with fewer than
  /// MinimumRefinementPoints() points, NaN, points farther than
  /// MaximumDistanceFromSurface from the model, or when already refined.
  Result RefineSecondary(const lapnav::registration::Points& trackerSurfacePoints, double timestamp);
  static int MinimumRefinementPoints() { return 100; }
  /// Model points where the workflow places them now (tracker coordinates):
  /// through the newest registration and, when refined, the FFD.
  lapnav::registration::Points GetModelPointsInTracker(const lapnav::registration::Points& modelPoints) const;

  /// Re-computes every registration from the recorded inputs up to and
  /// including `lastStep` (LandmarkAcquisition: initial alignment, SurfaceAcquisition:
  /// primary, FiducialStorage: storage, SecondaryRegistration: secondary), as a
  /// scripted regression run does. The recordings are kept; undoable.
  Result Recompute(Step lastStep);

  /// ModelToTracker matrices (identity when not computed yet).
  Eigen::Matrix4d GetInitialAlignment() const;
  Eigen::Matrix4d GetPrimaryRegistration() const;
  Eigen::Matrix4d GetSecondaryRegistration() const;
  /// A numeric result kept in the parameter node ("initialAlignmentFre",
  /// "primaryRms", "secondaryFre", ...), NaN when absent.
  double GetResult(const std::string& name) const;

  /// Plays a simulated OR session (Logic/Simulation) into the workflow, which
  /// must be at landmark acquisition with the session's planned landmarks:
  /// every recording is read back through a simulated tracked-tool source
  /// (the path a tracker's poses take), step by step up to and including
  /// `lastStep`. A refused surface stroke is skipped, as a participant traces
  /// again; any other refusal stops the session (Success false, Message why).
  struct SessionReport
  {
    bool Success = false;
    std::string Message;
    int RefusedStrokes = 0;
    std::vector<std::string> Refusals;
  };
  SessionReport PlaySimulatedSession(const lapnav::simulation::Session& session, Step lastStep = SecondaryRegistration);
  /// The same session through `player`: the in-process simulated source
  /// (what PlaySimulatedSession uses) or OpenIGTLink on loopback, the path of
  /// a real OR. A transport failure (timeout, lost message) stops the session
  /// with the player's message.
  SessionReport PlaySession(const lapnav::simulation::Session& session, lapnav::simulation::SamplePlayer& player,
    Step lastStep = SecondaryRegistration);

  /// Restores the state before the last accepted action.
  bool Undo();
  int GetNumberOfUndoSteps() const { return static_cast<int>(this->UndoStack.size()); }
  /// What the next Undo would undo ("acquire landmark 'upper pole'").
  std::string GetUndoDescription() const;

protected:
  vtkSlicerRegistrationWorkflowLogic();
  ~vtkSlicerRegistrationWorkflowLogic() override;
  vtkSlicerRegistrationWorkflowLogic(const vtkSlicerRegistrationWorkflowLogic&) = delete;
  void operator=(const vtkSlicerRegistrationWorkflowLogic&) = delete;

  struct Snapshot
  {
    std::string Description;
    std::map<std::string, vtkSmartPointer<vtkMRMLNode>> Nodes; ///< copies by node ID
    std::string ModelParentID;
    std::string SecondaryParentID; ///< the refinement moves the secondary registration under it
  };
  Snapshot TakeSnapshot(const std::string& description) const;
  void RestoreSnapshot(const Snapshot& snapshot);
  void PushUndo(Snapshot snapshot);

  Result Refuse(const std::string& message);
  Result Accept(const std::string& message);
  /// "" when a workflow is current and at `step`, else why not.
  std::string CheckStep(Step step, const char* action) const;
  void SetStep(Step step, double timestamp);
  void CompleteStep(Step step, double timestamp);
  void SetNumber(const std::string& name, double value);
  double GetNumber(const std::string& name, double fallback) const;

  vtkMRMLMarkupsFiducialNode* GetMarkups(const char* role) const;
  vtkMRMLLinearTransformNode* GetTransform(const char* role) const;
  vtkMRMLPointCloudNode* GetSurfacePoints() const;
  /// Distances from the model surface (model coordinates) of `points`.
  std::vector<double> DistancesFromModel(const lapnav::registration::Points& modelPoints) const;
  /// "" or why `points` are degenerate (duplicates, collinear).
  std::string CheckConfiguration(const lapnav::registration::Points& points, const std::vector<std::string>& labels,
    const std::string& what) const;
  /// The two point-by-point acquisitions in a given order (landmarks against
  /// the plan, fiducials against the stored ones): what differs between them.
  struct OrderedAcquisition
  {
    Step AcquisitionStep;
    const char* OrderRole;  ///< the list whose order is followed
    const char* RecordRole; ///< the list the points are recorded into
    const char* Task;       ///< "landmark acquisition"
    const char* Exhausted;  ///< the refusal once every point is handled
    const char* NotSeen;    ///< added to the refusal of a NaN position
    const char* UndoVerb;   ///< "acquire landmark"
    const char* Done;       ///< "acquired"
    const char* AllDone;    ///< "all landmarks acquired"
  };
  static const OrderedAcquisition& LandmarkAcquisitionOrder();
  static const OrderedAcquisition& FiducialReacquisitionOrder();
  int GetNextIndex(const OrderedAcquisition& order) const;
  std::string GetNextLabel(const OrderedAcquisition& order) const;
  /// PlaySession's steps; the player's transport errors propagate.
  SessionReport PlaySessionSteps(const lapnav::simulation::Session& session, lapnav::simulation::SamplePlayer& player,
    Step lastStep);
  Result RecordNextPoint(const OrderedAcquisition& order, const Eigen::Vector3d& trackerPoint, double timestamp);
  std::string CheckNotDuplicate(vtkMRMLMarkupsFiducialNode* list, const Eigen::Vector3d& point,
    const std::string& label) const;
  void Highlight(vtkMRMLMarkupsFiducialNode* list, int index);

  // The computations shared by the actions and Recompute; they write their
  // results and return "" or why they failed (nothing written then).
  /// The two paired-point registrations (initial alignment, secondary) as
  /// one undoable action: check the step, compute, clear the highlight of
  /// the list followed, complete the step; `describe` words the result.
  Result RegisterPairedPointStep(Step step, const std::string& task,
    std::string (vtkSlicerRegistrationWorkflowLogic::*compute)(), const char* orderRole, double timestamp,
    const std::function<std::string()>& describe);
  std::string ComputeInitialAlignment();
  std::string ComputePrimary();
  /// The primary registration's inputs into `job` ("" or why they do not suffice).
  std::string GatherPrimaryInputs(PrimaryJob& job) const;
  /// Writes a computed job's result into the nodes ("" or why it failed).
  std::string WritePrimary(const PrimaryJob& job);
  /// What a PrimaryJob remembers of the state it was prepared from.
  std::vector<vtkMTimeType> PrimaryInputTimes() const;
  std::string ComputeStorage();
  std::string ComputeSecondary();
  /// Fits `refinement` to `cloud` and records its results; leaves the
  /// secondary registration under `refinement`.
  std::string ComputeRefinement(vtkMRMLBSplineTransformNode* refinement, vtkMRMLPointCloudNode* cloud);

  /// The model's surface and its closest-point locator, rebuilt only when the
  /// model's poly data changes (every acquisition checks distances to it).
  struct ModelCache
  {
    vtkPolyData* PolyData = nullptr;
    vtkMTimeType MTime = 0;
    std::shared_ptr<lapnav::registration::Surface> Surface;
    std::shared_ptr<lapnav::registration::TriangleLocator> Locator;
  };
  const ModelCache& GetModelCache() const;
  mutable ModelCache Cache;

  vtkSmartPointer<vtkMRMLScene> Scene;
  vtkSmartPointer<vtkMRMLScriptedModuleNode> ParameterNode;
  vtkSmartPointer<vtkSlicerRegistrationLogic> RegistrationLogic;
  vtkSmartPointer<vtkSlicerDeformableRegistrationLogic> DeformableLogic;
  std::vector<Snapshot> UndoStack;
  std::string LastError;
  /// Counts every change of the workflow state (accepted actions, undo, a new
  /// parameter node): a prepared job applies only to the revision it saw.
  unsigned long Revision = 0;
  static constexpr size_t MaximumUndoSteps = 200;
};

/// The inputs and the result of one primary registration (see PreparePrimary).
struct vtkSlicerRegistrationWorkflowLogic::PrimaryJob
{
  // Inputs, copied by PreparePrimary.
  lapnav::registration::Points SurfacePoints; ///< tracker coordinates
  /// Model coordinates; shared read-only with the logic's cache.
  std::shared_ptr<const lapnav::registration::Surface> ModelSurface;
  lapnav::registration::IcpOptions Options; ///< initialTransform: TrackerToModel of the initial alignment
  double Timestamp = 0.0;                    ///< when the step completes (s)

  // Output, written by ComputePrimaryJob.
  bool Computed = false;
  std::string Error; ///< "" on success
  lapnav::registration::IcpResult Icp;

  // The workflow state the job was prepared from (checked by ApplyPrimary).
  const vtkSlicerRegistrationWorkflowLogic* Owner = nullptr;
  std::string ParameterNodeID;
  unsigned long Revision = 0;
  std::vector<vtkMTimeType> InputTimes;
};

#endif
