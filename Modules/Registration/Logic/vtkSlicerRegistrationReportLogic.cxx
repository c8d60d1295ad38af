#include "vtkSlicerRegistrationReportLogic.h"

#include "vtkSlicerRegistrationWorkflowLogic.h"

#include "FiducialErrors.h"
#include "RegistrationErrors.h"

#include "vtkMRMLAtomicFile.h"
#include "vtkMRMLLinearTransformNode.h"
#include "vtkMRMLMarkupsFiducialNode.h"
#include "vtkMRMLScene.h"
#include "vtkMRMLScriptedModuleNode.h"
#include "vtkMRMLTransformNode.h"

#include <vtkAbstractTransform.h>
#include <vtkMatrix4x4.h>
#include <vtkNew.h>
#include <vtkObjectFactory.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <iomanip>
#include <map>
#include <optional>
#include <sstream>
#include <stdexcept>

vtkStandardNewMacro(vtkSlicerRegistrationReportLogic);

namespace met = lapnav::metrics;
namespace reg = lapnav::registration;
using Workflow = vtkSlicerRegistrationWorkflowLogic;

namespace
{
constexpr double NaN = std::numeric_limits<double>::quiet_NaN();

struct LabelledPoints
{
  std::vector<Eigen::Vector3d> Points;
  std::vector<std::string> Labels;
  std::vector<bool> Defined; ///< per control point, in list order
};

LabelledPoints ReadPoints(vtkMRMLNode* node)
{
  LabelledPoints out;
  auto* list = vtkMRMLMarkupsFiducialNode::SafeDownCast(node);
  if (!list)
  {
    return out;
  }
  for (const auto& c : list->GetControlPoints())
  {
    const Eigen::Vector3d p(c.Position[0], c.Position[1], c.Position[2]);
    const bool defined = c.PositionStatus == vtkMRMLMarkupsNode::PositionDefined && p.allFinite();
    out.Defined.push_back(defined);
    out.Points.push_back(p);
    out.Labels.push_back(c.Label);
  }
  return out;
}

double ParseNumber(const char* text)
{
  if (!text || !*text)
  {
    return NaN;
  }
  char* end = nullptr;
  const double value = std::strtod(text, &end);
  return end && *end == '\0' ? value : NaN;
}

/// The to-parent matrix of a linear transform node.
std::optional<Eigen::Matrix4d> LinearMatrix(vtkMRMLNode* node)
{
  auto* linear = vtkMRMLLinearTransformNode::SafeDownCast(node);
  if (!linear)
  {
    return std::nullopt;
  }
  vtkNew<vtkMatrix4x4> m;
  linear->GetMatrixTransformToParent(m);
  Eigen::Matrix4d e;
  for (int r = 0; r < 4; ++r)
  {
    for (int c = 0; c < 4; ++c)
    {
      e(r, c) = m->GetElement(r, c);
    }
  }
  return e;
}

/// Points carried by `node`'s to-parent mapping (linear or not).
std::vector<Eigen::Vector3d> MapToParent(vtkMRMLTransformNode* node, const std::vector<Eigen::Vector3d>& points)
{
  std::vector<Eigen::Vector3d> out;
  if (std::optional<Eigen::Matrix4d> m = LinearMatrix(node))
  {
    for (const Eigen::Vector3d& p : points)
    {
      out.push_back((*m * p.homogeneous()).head<3>());
    }
    return out;
  }
  vtkAbstractTransform* toParent = node->GetTransformToParent();
  for (const Eigen::Vector3d& p : points)
  {
    double q[3] = { NaN, NaN, NaN };
    if (toParent)
    {
      toParent->TransformPoint(p.data(), q);
    }
    out.push_back(Eigen::Vector3d(q[0], q[1], q[2]));
  }
  return out;
}

std::string CsvNumber(double v)
{
  if (!std::isfinite(v))
  {
    return "";
  }
  std::ostringstream s;
  s << std::setprecision(17) << v;
  return s.str();
}

std::string CsvText(const std::string& text)
{
  if (text.find_first_of(",\"\n\r") == std::string::npos)
  {
    return text;
  }
  std::string quoted = "\"";
  for (char c : text)
  {
    quoted += c == '"' ? std::string("\"\"") : std::string(1, c);
  }
  return quoted + "\"";
}
} // namespace

const char* vtkSlicerRegistrationReportLogic::RefinedSecondaryRole()
{
  return Workflow::SecondaryRefinementRole();
}

vtkSlicerRegistrationReportLogic::vtkSlicerRegistrationReportLogic()
  : Steps(DefaultSteps())
{
}

vtkSlicerRegistrationReportLogic::~vtkSlicerRegistrationReportLogic() = default;

void vtkSlicerRegistrationReportLogic::PrintSelf(ostream& os, vtkIndent indent)
{
  this->Superclass::PrintSelf(os, indent);
  os << indent << "Steps:";
  for (const StepDefinition& s : this->Steps)
  {
    os << " " << s.Key;
  }
  os << "\n";
}

std::vector<vtkSlicerRegistrationReportLogic::StepDefinition> vtkSlicerRegistrationReportLogic::DefaultSteps()
{
  StepDefinition ia;
  ia.Key = "IA";
  ia.Name = "initial alignment";
  ia.TransformRole = Workflow::InitialAlignmentRole();
  ia.CompletedStep = Workflow::GetStepName(Workflow::LandmarkAcquisition);
  ia.TruthRole = Workflow::TruePrimaryRole();
  ia.MeasuredTargetsRole = MeasuredTargetsRole();
  ia.ModelPointsRole = Workflow::PlannedLandmarksRole();
  ia.TrackerPointsRole = Workflow::AcquiredLandmarksRole();
  ia.ErrorResult = "initialAlignmentFre";
  ia.ErrorName = "FRE";

  StepDefinition icp;
  icp.Key = "ICP";
  icp.Name = "primary (ICP)";
  icp.TransformRole = Workflow::PrimaryRegistrationRole();
  icp.CompletedStep = Workflow::GetStepName(Workflow::SurfaceAcquisition);
  icp.TruthRole = Workflow::TruePrimaryRole();
  icp.MeasuredTargetsRole = MeasuredTargetsRole();
  icp.ErrorResult = "primaryRms";
  icp.ErrorName = "RMS";

  StepDefinition sr;
  sr.Key = "SR";
  sr.Name = "secondary";
  sr.TransformRole = Workflow::SecondaryRegistrationRole();
  sr.CompletedStep = Workflow::GetStepName(Workflow::SecondaryRegistration);
  sr.TruthRole = Workflow::TrueSecondaryRole();
  sr.MeasuredTargetsRole = MeasuredTargetsSecondaryRole();
  sr.FallbackMeasuredTargetsRole = MeasuredTargetsRole();
  sr.ModelPointsRole = Workflow::StoredFiducialsRole();
  sr.TrackerPointsRole = Workflow::ReacquiredFiducialsRole();
  sr.ErrorResult = "secondaryFre";
  sr.ErrorName = "FRE";
  sr.UsesSimulatedPointerFle = true;

  StepDefinition refined;
  refined.Key = "SR+FFD";
  refined.Name = "secondary + FFD";
  refined.TransformRole = RefinedSecondaryRole();
  refined.BaseTransformRole = Workflow::SecondaryRegistrationRole();
  refined.TruthRole = Workflow::TrueSecondaryRole();
  refined.MeasuredTargetsRole = MeasuredTargetsSecondaryRole();
  refined.FallbackMeasuredTargetsRole = MeasuredTargetsRole();
  refined.ErrorResult = "refinementRmseAfter";
  refined.ErrorName = "RMS";
  return { ia, icp, sr, refined };
}

int vtkSlicerRegistrationReportLogic::Report::FindStep(const std::string& key) const
{
  for (size_t i = 0; i < this->Steps.size(); ++i)
  {
    if (this->Steps[i].Definition.Key == key)
    {
      return static_cast<int>(i);
    }
  }
  return -1;
}

vtkSlicerRegistrationReportLogic::Report vtkSlicerRegistrationReportLogic::Compute(
  vtkMRMLScriptedModuleNode* workflow, const Options& options) const
{
  if (!workflow)
  {
    throw std::invalid_argument("registration report: no workflow parameter node");
  }
  if (!workflow->GetModuleName() || std::string(workflow->GetModuleName()) != Workflow::GetModuleName())
  {
    throw std::invalid_argument(std::string("registration report: '") + (workflow->GetName() ? workflow->GetName() : "") +
      "' is not a registration workflow (module '" + (workflow->GetModuleName() ? workflow->GetModuleName() : "") +
      "', expected '" + Workflow::GetModuleName() + "')");
  }
  if (!workflow->GetScene())
  {
    throw std::invalid_argument("registration report: the workflow node is not in a scene");
  }
  if (std::isnan(options.Fle) ? false : !(std::isfinite(options.Fle) && options.Fle >= 0.0))
  {
    throw std::invalid_argument("registration report: the FLE must be finite and >= 0 mm, got " +
      std::to_string(options.Fle));
  }

  Report report;
  Workflow::Step current = Workflow::Planning;
  if (const char* step = workflow->GetParameter("step"))
  {
    Workflow::GetStepFromName(step, current);
  }
  report.WorkflowStep = Workflow::GetStepName(current);

  LabelledPoints targets = ReadPoints(workflow->GetNodeReference(Workflow::TargetsRole()));
  for (size_t i = 0; i < targets.Points.size(); ++i)
  {
    if (targets.Defined[i])
    {
      report.Targets.push_back(targets.Points[i]);
      report.TargetLabels.push_back(targets.Labels[i]);
    }
  }
  const size_t nTargets = report.Targets.size();
  bool usedTransforms = false, usedMeasured = false;

  for (const StepDefinition& def : this->Steps)
  {
    auto* transform = vtkMRMLTransformNode::SafeDownCast(workflow->GetNodeReference(def.TransformRole));
    if (!transform)
    {
      continue;
    }
    if (!def.CompletedStep.empty())
    {
      Workflow::Step completes;
      if (!Workflow::GetStepFromName(def.CompletedStep, completes) || current <= completes)
      {
        continue;
      }
    }
    StepReport s;
    s.Definition = def;
    s.Tre.assign(nTargets, NaN);
    s.Error = def.ErrorResult.empty() ? NaN : ParseNumber(workflow->GetParameter(def.ErrorResult));

    // Where the step puts the targets and the residuals' model points.
    auto* base = def.BaseTransformRole.empty() ? nullptr :
      vtkMRMLTransformNode::SafeDownCast(workflow->GetNodeReference(def.BaseTransformRole));
    if (!def.BaseTransformRole.empty() && !base)
    {
      continue; // a refinement without its base registration is not a step of this workflow
    }
    auto place = [&](const std::vector<Eigen::Vector3d>& model) {
      return MapToParent(transform, base ? MapToParent(base, model) : model);
    };
    const std::optional<Eigen::Matrix4d> estimate = base ? std::nullopt : LinearMatrix(transform);

    // TRE against the ground truth the scene has.
    if (nTargets > 0)
    {
      auto measuredList = [&](const std::string& role) {
        return role.empty() ? nullptr : vtkMRMLMarkupsFiducialNode::SafeDownCast(workflow->GetNodeReference(role));
      };
      vtkMRMLMarkupsFiducialNode* measured = measuredList(def.MeasuredTargetsRole);
      const std::optional<Eigen::Matrix4d> truth =
        def.TruthRole.empty() ? std::nullopt : LinearMatrix(workflow->GetNodeReference(def.TruthRole));
      if (!measured && !truth)
      {
        measured = measuredList(def.FallbackMeasuredTargetsRole);
      }
      if (measured)
      {
        LabelledPoints positions = ReadPoints(measured);
        std::map<std::string, Eigen::Vector3d> byLabel;
        for (size_t i = 0; i < positions.Points.size(); ++i)
        {
          if (positions.Defined[i])
          {
            byLabel[positions.Labels[i]] = positions.Points[i];
          }
        }
        const std::vector<Eigen::Vector3d> estimated = place(report.Targets);
        for (size_t i = 0; i < nTargets; ++i)
        {
          auto it = byLabel.find(report.TargetLabels[i]);
          if (it != byLabel.end())
          {
            s.Tre[i] = (estimated[i] - it->second).norm();
            usedMeasured = true;
          }
        }
      }
      else if (truth && estimate)
      {
        s.Tre = met::TargetRegistrationErrors(*estimate, *truth, report.Targets);
        usedTransforms = true;
      }
      else if (truth)
      {
        std::vector<Eigen::Vector3d> truePositions;
        for (const Eigen::Vector3d& p : report.Targets)
        {
          truePositions.push_back((*truth * p.homogeneous()).head<3>());
        }
        s.Tre = met::PointDistances(place(report.Targets), truePositions);
        usedTransforms = true;
      }
    }
    std::vector<double> finite;
    for (double t : s.Tre)
    {
      if (std::isfinite(t))
      {
        finite.push_back(t);
      }
    }
    s.HasTre = !finite.empty();
    if (s.HasTre)
    {
      s.TreSummary = met::Summarize(finite);
    }

    // Paired-point steps: residuals and the Fitzpatrick prediction.
    if (!def.ModelPointsRole.empty() && !def.TrackerPointsRole.empty())
    {
      LabelledPoints model = ReadPoints(workflow->GetNodeReference(def.ModelPointsRole));
      LabelledPoints tracker = ReadPoints(workflow->GetNodeReference(def.TrackerPointsRole));
      std::vector<Eigen::Vector3d> usedModel, usedTracker;
      for (size_t i = 0; i < std::min(model.Points.size(), tracker.Points.size()); ++i)
      {
        if (model.Defined[i] && tracker.Defined[i])
        {
          usedModel.push_back(model.Points[i]);
          usedTracker.push_back(tracker.Points[i]);
          s.FiducialLabels.push_back(model.Labels[i]);
        }
      }
      if (!usedModel.empty())
      {
        s.Residuals = met::PointDistances(place(usedModel), usedTracker);
        s.ResidualRms = met::RootMeanSquare(s.Residuals);
        s.WorstFiducial =
          static_cast<int>(std::max_element(s.Residuals.begin(), s.Residuals.end()) - s.Residuals.begin());
      }
      const double setting = ParseNumber(workflow->GetParameter("reportFle"));
      const double simulated = ParseNumber(workflow->GetParameter("simulatedPointerFle"));
      const double fre = std::isfinite(s.Error) ? s.Error : s.ResidualRms;
      if (std::isfinite(options.Fle))
      {
        s.Fle = options.Fle;
        s.FleSource = "given FLE";
      }
      else if (std::isfinite(setting) && setting >= 0.0)
      {
        s.Fle = setting;
        s.FleSource = "reportFle setting";
      }
      else if (def.UsesSimulatedPointerFle && std::isfinite(simulated) && simulated >= 0.0)
      {
        s.Fle = std::sqrt(6.0) * simulated;
        s.FleSource = "simulated pointer FLE, both fiducial sets";
      }
      else if (std::isfinite(fre) && usedModel.size() > 2)
      {
        s.Fle = reg::EstimateFleFromFre(usedModel.size(), fre);
        s.FleSource = "estimated from the " + def.Name + " FRE";
      }
      if (std::isfinite(s.Fle) && nTargets > 0)
      {
        try
        {
          s.PredictedTre = reg::ExpectedTre(usedModel, report.Targets, s.Fle);
        }
        catch (const std::exception& e)
        {
          // Too few or collinear fiducials: no prediction (the workflow refuses them anyway).
          s.FleSource += std::string("; no prediction: ") + e.what();
        }
      }
    }
    report.Steps.push_back(std::move(s));
  }
  report.GroundTruth = usedMeasured ? (usedTransforms ? "measured targets and transforms" : "measured targets") :
    usedTransforms                   ? "transforms" :
                                       "none";

  const int primary = report.FindStep("ICP");
  const int secondary = report.FindStep("SR");
  if (primary >= 0 && secondary >= 0 && report.Steps[primary].HasTre && report.Steps[secondary].HasTre)
  {
    // Per target where both are known (a phantom target may lack a measurement).
    const StepReport& a = report.Steps[primary];
    const StepReport& b = report.Steps[secondary];
    std::vector<double> before, after;
    std::vector<size_t> index;
    for (size_t i = 0; i < nTargets; ++i)
    {
      if (std::isfinite(a.Tre[i]) && std::isfinite(b.Tre[i]))
      {
        before.push_back(a.Tre[i]);
        after.push_back(b.Tre[i]);
        index.push_back(i);
      }
    }
    if (!index.empty())
    {
      report.TreIncrease.assign(nTargets, NaN);
      const std::vector<double> increase = met::FiducialStorageErrors(before, after);
      for (size_t k = 0; k < index.size(); ++k)
      {
        report.TreIncrease[index[k]] = increase[k];
      }
      report.TreIncreaseSummary = met::Summarize(increase);
    }
  }
  return report;
}

std::string vtkSlicerRegistrationReportLogic::ToCsv(const Report& report)
{
  std::ostringstream csv;
  csv << "target,step,tre_mm,predicted_tre_mm,tre_increase_from_primary_mm,step_error_mm,step_error_kind\n";
  for (size_t t = 0; t < report.TargetLabels.size(); ++t)
  {
    for (const StepReport& s : report.Steps)
    {
      const double predicted = t < s.PredictedTre.size() ? s.PredictedTre[t] : NaN;
      const double increase =
        s.Definition.Key == "SR" && t < report.TreIncrease.size() ? report.TreIncrease[t] : NaN;
      csv << CsvText(report.TargetLabels[t]) << "," << CsvText(s.Definition.Key) << ","
          << CsvNumber(t < s.Tre.size() ? s.Tre[t] : NaN) << "," << CsvNumber(predicted) << "," << CsvNumber(increase)
          << "," << CsvNumber(s.Error) << "," << CsvText(s.Definition.ErrorName) << "\n";
    }
  }
  return csv.str();
}

void vtkSlicerRegistrationReportLogic::WriteCsv(const Report& report, const std::string& path)
{
  if (path.empty())
  {
    throw std::runtime_error("registration report: no CSV file name");
  }
  vtkMRMLAtomicFileSet files;
  const std::string temporary = files.Stage(path);
  std::string error;
  if (!vtkMRMLAtomicFileSet::WriteTextFile(temporary, ToCsv(report), error) || !files.Commit(error))
  {
    files.Abort();
    throw std::runtime_error("registration report: cannot write " + path + ": " + error);
  }
}
