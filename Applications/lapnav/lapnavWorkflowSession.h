// Shared by `lapnav simulate-study`, `lapnav run` and `lapnav demo`: one
// simulated participant played through the Registration module's workflow
// logic in a scene, and the metrics of a workflow (defined in
// lapnavWorkflowCommands.cxx).
#ifndef lapnavWorkflowSession_h
#define lapnavWorkflowSession_h

#include "StudySimulation.h"

#include <nlohmann/json.hpp>

#include <optional>
#include <string>
#include <vector>

class vtkMRMLModelNode;
class vtkMRMLScene;
class vtkPolyData;
class vtkSlicerRegistrationWorkflowLogic;
namespace lapnav::simulation
{
class SamplePlayer;
}

namespace lapnav
{
namespace cli
{
/// The organ and what the study measures on it (model coordinates).
struct StudyCase
{
  lapnav::registration::Surface Surface;
  lapnav::registration::Points Planned;
  std::vector<std::string> PlannedLabels;
  lapnav::registration::Points Targets;
  std::vector<std::string> TargetLabels;
  std::optional<Eigen::Vector3d> Incision;
  std::string IncisionNote; ///< where the incision came from, or why not from the tumour
};

/// Landmarks (principal extremes), the pole targets (Task A's
/// KidneyPoleTargets) and, with a tumour model, the incision at its centroid.
StudyCase PrepareStudyCase(vtkPolyData* organ, vtkPolyData* tumour);

struct ParticipantResult
{
  int Participant = 0;
  std::uint64_t Seed = 0;
  std::vector<double> TreInitial, TrePrimary, TreSecondary, PredictedSecondary;
  double MeanInitial = 0, MeanPrimary = 0, MeanSecondary = 0, MeanPredicted = 0;
  double FreInitial = 0, IcpRms = 0, FreSecondary = 0;
  double TctLandmarks = 0, TctSurface = 0, TctFiducials = 0, TctSecondary = 0;
  int SurfacePoints = 0, RefusedStrokes = 0, OffSurfaceSamples = 0;
  /// With a post-resection push (options.Deformation.Amplitude > 0) the
  /// secondary TRE is measured against the pushed targets; with a trace
  /// (TracePoints > 0) the secondary registration is refined by the FFD.
  bool Refined = false;
  std::vector<double> TreRefined;
  double MeanRefined = 0, RefinementRmseBefore = 0, RefinementRmseAfter = 0, RefinementMinimumJacobian = 0;
  double TctRefinement = 0;
  int RefinementPoints = 0;
};

/// Adds a workflow for `model` (in `scene`, at the top of the hierarchy), the
/// targets and the ground-truth transforms, plays the simulated session and
/// measures it. Throws Failure when the workflow refuses the session. The
/// samples reach the workflow through `player` (nullptr: the in-process
/// simulated source; an OpenIGTLinkSamplePlayer: the OR's OpenIGTLink path).
ParticipantResult RunParticipant(vtkMRMLScene* scene, vtkMRMLModelNode* model, const StudyCase& study,
  const lapnav::simulation::SessionOptions& options, int participant,
  vtkSlicerRegistrationWorkflowLogic* logic, lapnav::simulation::SamplePlayer* player = nullptr);

/// Everything `lapnav run` reports about a workflow: step, TCTs, FRE/RMS,
/// and with targets and ground truth the TRE per target and registration.
nlohmann::json WorkflowMetrics(vtkSlicerRegistrationWorkflowLogic* logic);

/// Writes text atomically (temporary file beside it, then rename); throws Failure.
void WriteTextAtomically(const std::string& path, const std::string& text);
} // namespace cli
} // namespace lapnav

#endif
