// vtkSlicerRegistrationReportLogic: the accuracy report of a two-step OR
// registration workflow (Joeres, Mielke and Hansen, IJCARS): for every
// registration the workflow has computed (IA, ICP, SR, and an FFD-refined SR
// when the workflow has one), the target registration error at each target
// (Fitzpatrick and West 2001), the TRE Fitzpatrick, West and Maurer (IEEE TMI
// 1998) predict for the paired-point registrations, the FRE or ICP RMS, each
// fiducial's residual with the worst flagged, mean/SD/max per step and the
// TRE increase primary -> secondary (the paper's fiducial storage error).
// The numbers come from Logic/Metrics and Logic/Registration; this class only
// reads the workflow's nodes (no Qt: the panel and `lapnav run` show it).
//
// Ground truth, per step, in this order:
//  1. true target positions in tracker coordinates: a markups list under the
//     step's measured-targets role, paired with the targets by label -- a
//     phantom's targets measured with the pointer ("measuredTargets" before
//     the resection, "measuredTargetsSecondary" after it), or where a
//     simulated deformation put them (a rigid truth cannot say that);
//  2. the true ModelToTracker transforms groundTruthPrimary /
//     groundTruthSecondary (a simulated session stores them);
//  3. "measuredTargets" for the steps after the resection when the phantom
//     did not move (no "measuredTargetsSecondary");
//  4. none: the TRE is NaN; the prediction, FRE and residuals are still given.
//
// Where a step puts a target: its transform's own to-parent mapping (the
// registration, as the workflow computed it), after the base step's for a
// refinement (the FFD sits above the secondary registration), whatever the
// transform hierarchy above them.
//
// FLE of the Fitzpatrick prediction (the RMS 3-D FLE of both point sets), in
// this order: Options::Fle; the parameter "reportFle" of the workflow node
// (mm); for the secondary registration of a simulated session, the simulated
// pointer FLE (sqrt(6) sigma: both fiducial sets touched with the pointer);
// otherwise estimated from the step's FRE as Fitzpatrick does,
// FLE = FRE / sqrt(1 - 2/N). Each step says which one it used.
#ifndef vtkSlicerRegistrationReportLogic_h
#define vtkSlicerRegistrationReportLogic_h

#include "Statistics.h"

#include <Eigen/Core>

#include <vtkObject.h>

#include <limits>
#include <string>
#include <vector>

class vtkMRMLScriptedModuleNode;

class vtkSlicerRegistrationReportLogic : public vtkObject
{
public:
  static vtkSlicerRegistrationReportLogic* New();
  vtkTypeMacro(vtkSlicerRegistrationReportLogic, vtkObject);
  void PrintSelf(ostream& os, vtkIndent indent) override;

  static const char* MeasuredTargetsRole() { return "measuredTargets"; }
  static const char* MeasuredTargetsSecondaryRole() { return "measuredTargetsSecondary"; }
  /// The FFD refinement of the secondary registration (the workflow's B-spline node).
  static const char* RefinedSecondaryRole();

  /// One registration of the workflow, as data: adding a step to the list
  /// adds a column to every table, chart and CSV.
  struct StepDefinition
  {
    std::string Key;           ///< "IA": the short name in tables and the CSV
    std::string Name;          ///< "initial alignment"
    std::string TransformRole; ///< its ModelToTracker transform on the workflow node
    /// A refinement: this step's transform applies after the base's (empty: none).
    std::string BaseTransformRole;
    /// The workflow step that computes it: done once the workflow is past it.
    /// Empty: done when TransformRole references a node.
    std::string CompletedStep;
    std::string TruthRole;           ///< true ModelToTracker (simulation)
    std::string MeasuredTargetsRole; ///< true target positions in tracker coordinates (wins over TruthRole)
    std::string FallbackMeasuredTargetsRole; ///< used when neither of the above exists
    /// Paired-point steps: the model-side points (the Fitzpatrick configuration)
    /// and the tracker-side points, paired by index; empty for surface steps.
    std::string ModelPointsRole;
    std::string TrackerPointsRole;
    std::string ErrorResult; ///< the workflow's result holding its FRE or RMS
    std::string ErrorName;   ///< "FRE" or "RMS"
    bool UsesSimulatedPointerFle = false;
  };
  /// IA, ICP, SR and the refined SR (shown only when the workflow has it).
  static std::vector<StepDefinition> DefaultSteps();
  void SetSteps(const std::vector<StepDefinition>& steps) { this->Steps = steps; }
  const std::vector<StepDefinition>& GetSteps() const { return this->Steps; }

  struct Options
  {
    /// RMS 3-D FLE (mm) for every prediction; NaN: see the header comment.
    double Fle = std::numeric_limits<double>::quiet_NaN();
  };

  struct StepReport
  {
    StepDefinition Definition;
    std::vector<double> Tre; ///< per target (mm), NaN without ground truth
    bool HasTre = false;
    lapnav::metrics::Summary TreSummary; ///< of Tre when HasTre
    std::vector<double> PredictedTre;    ///< per target (mm); empty for surface steps
    double Fle = std::numeric_limits<double>::quiet_NaN();
    std::string FleSource;
    double Error = std::numeric_limits<double>::quiet_NaN(); ///< FRE or RMS the workflow recorded (mm)
    std::vector<std::string> FiducialLabels;
    std::vector<double> Residuals; ///< |T model_i - tracker_i| (mm)
    double ResidualRms = std::numeric_limits<double>::quiet_NaN();
    int WorstFiducial = -1; ///< index of the largest residual
  };

  struct Report
  {
    std::string WorkflowStep; ///< "complete", ...
    std::vector<std::string> TargetLabels;
    std::vector<Eigen::Vector3d> Targets; ///< model coordinates
    std::string GroundTruth; ///< "transforms", "measured targets", "measured targets and transforms" or "none"
    std::vector<StepReport> Steps;        ///< only the steps done, in definition order
    /// SR - ICP per target (mm), the fiducial storage error; empty unless both have a TRE.
    std::vector<double> TreIncrease;
    lapnav::metrics::Summary TreIncreaseSummary;
    /// Index in Steps, -1 when absent.
    int FindStep(const std::string& key) const;
  };

  /// Throws std::invalid_argument when `workflow` is null, not a workflow
  /// parameter node or not in a scene, and when Options::Fle is negative.
  Report Compute(vtkMRMLScriptedModuleNode* workflow, const Options& options) const;
  Report Compute(vtkMRMLScriptedModuleNode* workflow) const { return this->Compute(workflow, Options()); }

  /// Header row with units, then one row per target x step:
  /// target,step,tre_mm,predicted_tre_mm,tre_increase_from_primary_mm,step_error_mm,step_error_kind.
  /// NaN cells are empty; numbers with 17 significant digits.
  static std::string ToCsv(const Report& report);
  /// ToCsv written to a temporary file beside `path`, then renamed over it:
  /// a failed write leaves the old file. Throws std::runtime_error naming the path.
  static void WriteCsv(const Report& report, const std::string& path);

protected:
  vtkSlicerRegistrationReportLogic();
  ~vtkSlicerRegistrationReportLogic() override;
  vtkSlicerRegistrationReportLogic(const vtkSlicerRegistrationReportLogic&) = delete;
  void operator=(const vtkSlicerRegistrationReportLogic&) = delete;

  std::vector<StepDefinition> Steps;
};

#endif
