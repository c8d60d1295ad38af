// `lapnav simulate-study` and `lapnav run`: the two-step registration study
// of Joeres, Mielke and Hansen simulated participant by participant through
// the Registration module's workflow logic, and scripted re-runs of a saved
// workflow scene with its metrics as JSON (the regression tests' engine).
#include "lapnavCLI.h"
#include "lapnavSceneIO.h"
#include "lapnavWorkflowSession.h"

#include "vtkSlicerRegistrationReportLogic.h"
#include "vtkSlicerRegistrationWorkflowLogic.h"

#include "FiducialErrors.h"
#include "RegistrationErrors.h"
#include "RegistrationVtk.h"
#include "ReportPictures.h"
#include "SamplePlayer.h"
#include "Statistics.h"
#include "StudyTargets.h"

#include "vtkMRMLAtomicFile.h"
#include "vtkMRMLLinearTransformNode.h"
#include "vtkMRMLMarkupsFiducialNode.h"
#include "vtkMRMLModelNode.h"
#include "vtkMRMLScene.h"
#include "vtkMRMLScriptedModuleNode.h"
#include "vtkMRMLStorableNode.h"

#include "OffScreenPicture.h"

#include <vtkMatrix4x4.h>
#include <vtkNew.h>
#include <vtkPointData.h>
#include <vtkPolyData.h>
#include <vtkSphereSource.h>
#include <vtkTransform.h>
#include <vtkTransformPolyDataFilter.h>
#include <vtkTriangleFilter.h>

#include <array>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <map>
#include <sstream>

namespace fs = std::filesystem;
namespace reg = lapnav::registration;
namespace sim = lapnav::simulation;
namespace met = lapnav::metrics;
using Workflow = vtkSlicerRegistrationWorkflowLogic;

namespace lapnav
{
namespace cli
{
namespace
{

std::string Pad(const std::string& s, size_t width)
{
  return s.size() >= width ? s : s + std::string(width - s.size(), ' ');
}

vtkMRMLLinearTransformNode* AddTransform(vtkMRMLScene* scene, const std::string& name, const Eigen::Matrix4d& m)
{
  auto* node = vtkMRMLLinearTransformNode::SafeDownCast(scene->AddNewNodeByClass("vtkMRMLLinearTransformNode", name));
  vtkNew<vtkMatrix4x4> matrix;
  reg::ToVtkMatrix(m, matrix);
  node->SetMatrixTransformToParent(matrix);
  return node;
}

double MeanOf(const std::vector<double>& v)
{
  return v.empty() ? std::nan("") : met::Mean(v);
}
} // namespace

void WriteTextAtomically(const std::string& path, const std::string& text)
{
  fs::path target(path);
  if (target.has_parent_path())
  {
    fs::create_directories(target.parent_path());
  }
  const std::string temporary = path + ".part";
  std::string error;
  if (!vtkMRMLAtomicFileSet::WriteTextFile(temporary, text, error))
  {
    std::remove(temporary.c_str());
    throw Failure("cannot write " + path + ": " + error);
  }
  std::error_code ec;
  fs::rename(temporary, path, ec);
  if (ec)
  {
    std::remove(temporary.c_str());
    throw Failure("cannot write " + path + ": " + ec.message());
  }
}

StudyCase PrepareStudyCase(vtkPolyData* organ, vtkPolyData* tumour)
{
  StudyCase study;
  try
  {
    study.Surface = reg::SurfaceFromPolyData(organ);
    study.Planned = sim::CharacteristicLandmarks(study.Surface, &study.PlannedLabels);
    for (const lapnav::segmentation::Target& t : lapnav::segmentation::KidneyPoleTargets(study.Surface))
    {
      study.Targets.push_back(t.Position);
      study.TargetLabels.push_back(t.Label);
    }
  }
  catch (const std::exception& e)
  {
    throw Failure(std::string("the organ model cannot be used for the study: ") + e.what());
  }
  study.IncisionNote = "incision at the top of the exposed side";
  if (tumour)
  {
    try
    {
      study.Incision = lapnav::segmentation::TumourCentroid(reg::SurfaceFromPolyData(tumour));
      study.IncisionNote = "incision over the tumour's centroid";
    }
    catch (const std::exception& e)
    {
      // The markers still go on the organ; only their place is a default.
      study.IncisionNote = std::string("incision at the top of the exposed side (tumour centroid: ") + e.what() + ")";
    }
  }
  return study;
}


ParticipantResult RunParticipant(vtkMRMLScene* scene, vtkMRMLModelNode* model, const StudyCase& study,
  const sim::SessionOptions& options, int participant, Workflow* logic, sim::SamplePlayer* player)
{
  logic->SetMRMLScene(scene);
  vtkMRMLScriptedModuleNode* node = logic->StartWorkflow(model);
  if (!node)
  {
    throw Failure(logic->GetLastError());
  }
  Workflow::Result planned = logic->PlanLandmarks(study.Planned, study.PlannedLabels, 0.0);
  if (!planned.Success)
  {
    throw Failure(planned.Message);
  }
  sim::Session session;
  try
  {
    session = sim::SimulateSession(study.Surface, study.Planned, options);
  }
  catch (const std::exception& e)
  {
    throw Failure(e.what());
  }
  auto* targets =
    vtkMRMLMarkupsFiducialNode::SafeDownCast(scene->AddNewNodeByClass("vtkMRMLMarkupsFiducialNode", "StudyTargets"));
  for (size_t i = 0; i < study.Targets.size(); ++i)
  {
    targets->AddControlPoint(study.Targets[i].data(), study.TargetLabels[i]);
  }
  targets->CreateDefaultDisplayNodes();
  // Targets are model points: they ride on the newest registration, as the model does.
  targets->SetAndObserveTransformNodeID(logic->GetNode(Workflow::SecondaryRegistrationRole())->GetID());
  node->SetNodeReferenceID(Workflow::TargetsRole(), targets->GetID());
  node->SetNodeReferenceID(Workflow::TruePrimaryRole(), AddTransform(scene, "GroundTruthPrimary", session.ModelToTracker)->GetID());
  node->SetNodeReferenceID(
    Workflow::TrueSecondaryRole(), AddTransform(scene, "GroundTruthSecondary", session.ModelToTrackerSecondary)->GetID());
  std::ostringstream fle;
  fle << std::setprecision(17) << options.Noise.PointerFle;
  node->SetParameter("simulatedPointerFle", fle.str());
  node->SetParameter("simulationSeed", std::to_string(options.Seed));

  Workflow::SessionReport report =
    player ? logic->PlaySession(session, *player) : logic->PlaySimulatedSession(session);
  if (!report.Success)
  {
    throw Failure("participant " + std::to_string(participant) + " (seed " + std::to_string(options.Seed) +
      "): the workflow refused the session: " + report.Message);
  }
  ParticipantResult r;
  r.Participant = participant;
  r.Seed = options.Seed;
  if (options.Deformation.Amplitude > 0.0)
  {
    // The organ was pushed after the resection: the true targets are where
    // the push put them (tracker coordinates), not where the rigid
    // GroundTruthSecondary takes them. Kept in the scene as the report
    // logic's measured targets, so `lapnav run` and the TRE panel use them too.
    const lapnav::registration::Points moved = sim::TrueSecondaryPositions(session, study.Targets);
    auto* truth = vtkMRMLMarkupsFiducialNode::SafeDownCast(
      scene->AddNewNodeByClass("vtkMRMLMarkupsFiducialNode", "TrueTargetsAfterResection"));
    for (size_t i = 0; i < moved.size(); ++i)
    {
      truth->AddControlPoint(moved[i].data(), study.TargetLabels[i]);
    }
    truth->CreateDefaultDisplayNodes();
    node->SetNodeReferenceID(vtkSlicerRegistrationReportLogic::MeasuredTargetsSecondaryRole(), truth->GetID());
  }
  if (!session.PostResectionTrace.empty())
  {
    lapnav::registration::Points trace;
    for (const sim::PointerSample& sample : session.PostResectionTrace)
    {
      trace.push_back(sample.Tip);
    }
    Workflow::Result started = logic->StartStep(session.RefinementStart);
    Workflow::Result refined =
      started.Success ? logic->RefineSecondary(trace, session.PostResectionTrace.back().Timestamp) : started;
    if (!refined.Success)
    {
      throw Failure("participant " + std::to_string(participant) + " (seed " + std::to_string(options.Seed) +
        "): the FFD refinement was refused: " + refined.Message);
    }
    r.Refined = true;
    r.RefinementRmseBefore = logic->GetResult("refinementRmseBefore");
    r.RefinementRmseAfter = logic->GetResult("refinementRmseAfter");
    r.RefinementMinimumJacobian = logic->GetResult("refinementMinimumJacobian");
    r.TctRefinement = logic->GetResult("tct.secondaryRefinement");
    r.RefinementPoints = static_cast<int>(trace.size());
  }
  nlohmann::json m = WorkflowMetrics(logic);
  r.TreInitial = m["tre"]["initialAlignment"].get<std::vector<double>>();
  r.TrePrimary = m["tre"]["primary"].get<std::vector<double>>();
  r.TreSecondary = m["tre"]["secondary"].get<std::vector<double>>();
  r.PredictedSecondary = m["predictedSecondaryTre"].get<std::vector<double>>();
  r.MeanInitial = MeanOf(r.TreInitial);
  r.MeanPrimary = MeanOf(r.TrePrimary);
  r.MeanSecondary = MeanOf(r.TreSecondary);
  if (r.Refined)
  {
    r.TreRefined = m["tre"]["refinedSecondary"].get<std::vector<double>>();
    r.MeanRefined = MeanOf(r.TreRefined);
  }
  double squares = 0.0;
  for (double p : r.PredictedSecondary)
  {
    squares += p * p;
  }
  r.MeanPredicted = std::sqrt(squares / std::max<size_t>(1, r.PredictedSecondary.size()));
  r.FreInitial = logic->GetResult("initialAlignmentFre");
  r.IcpRms = logic->GetResult("primaryRms");
  r.FreSecondary = logic->GetResult("secondaryFre");
  r.TctLandmarks = logic->GetTaskCompletionTime(Workflow::LandmarkAcquisition);
  r.TctSurface = logic->GetTaskCompletionTime(Workflow::SurfaceAcquisition);
  r.TctFiducials = logic->GetTaskCompletionTime(Workflow::FiducialStorage);
  r.TctSecondary = logic->GetTaskCompletionTime(Workflow::SecondaryRegistration);
  r.SurfacePoints = logic->GetNumberOfSurfacePoints();
  r.RefusedStrokes = report.RefusedStrokes;
  r.OffSurfaceSamples = session.OffSurfaceSamples;
  return r;
}

nlohmann::json WorkflowMetrics(Workflow* logic)
{
  nlohmann::json m;
  m["step"] = Workflow::GetStepName(logic->GetCurrentStep());
  nlohmann::json tct = nlohmann::json::object();
  for (int s = Workflow::LandmarkAcquisition; s < Workflow::Complete; ++s)
  {
    double t = logic->GetTaskCompletionTime(static_cast<Workflow::Step>(s));
    if (t >= 0.0)
    {
      tct[Workflow::GetStepName(static_cast<Workflow::Step>(s))] = t;
    }
  }
  m["tctSeconds"] = tct;
  for (const char* name : { "initialAlignmentFre", "primaryRms", "primaryIterations", "primarySurfacePoints",
         "storedFiducialMaximumDistance", "secondaryFre", "secondaryFiducialsUsed" })
  {
    double v = logic->GetResult(name);
    if (std::isfinite(v))
    {
      m[name] = v;
    }
  }
  // Targets, TRE, storage error and the Fitzpatrick prediction come from the
  // Registration module's report logic (the numbers the TRE panel shows).
  vtkNew<vtkSlicerRegistrationReportLogic> reportLogic;
  const vtkSlicerRegistrationReportLogic::Report report = reportLogic->Compute(logic->GetParameterNode());
  if (!report.TargetLabels.empty())
  {
    m["targets"] = report.TargetLabels;
    if (report.GroundTruth != "none")
    {
      const std::map<std::string, std::string> names = { { "IA", "initialAlignment" }, { "ICP", "primary" },
        { "SR", "secondary" }, { "SR+FFD", "refinedSecondary" } };
      nlohmann::json tre = nlohmann::json::object();
      for (const vtkSlicerRegistrationReportLogic::StepReport& s : report.Steps)
      {
        if (s.HasTre)
        {
          auto name = names.find(s.Definition.Key);
          tre[name != names.end() ? name->second : s.Definition.Key] = s.Tre;
        }
      }
      if (!report.TreIncrease.empty())
      {
        m["storageError"] = report.TreIncrease;
      }
      m["tre"] = tre;
    }
    const int secondary = report.FindStep("SR");
    if (secondary >= 0 && !report.Steps[secondary].PredictedTre.empty())
    {
      m["predictedSecondaryTre"] = report.Steps[secondary].PredictedTre;
      m["predictionFle"] = report.Steps[secondary].FleSource;
    }
  }
  return m;
}

namespace
{
vtkSmartPointer<vtkPolyData> Ellipsoid()
{
  // A kidney-sized phantom of our own (semi-axes 30, 25, 55 mm), for the
  // regression scenes: nothing from ../shared/data goes into the repository.
  vtkNew<vtkSphereSource> sphere;
  sphere->SetRadius(1.0);
  sphere->SetThetaResolution(48);
  sphere->SetPhiResolution(32);
  vtkNew<vtkTransform> scale;
  scale->Scale(30.0, 25.0, 55.0);
  vtkNew<vtkTransformPolyDataFilter> filter;
  filter->SetInputConnection(sphere->GetOutputPort());
  filter->SetTransform(scale);
  vtkNew<vtkTriangleFilter> triangles;
  triangles->SetInputConnection(filter->GetOutputPort());
  triangles->Update();
  vtkSmartPointer<vtkPolyData> poly = vtkSmartPointer<vtkPolyData>::New();
  poly->DeepCopy(triangles->GetOutput());
  poly->GetPointData()->SetNormals(nullptr);
  return poly;
}

std::string PlusMinus(const met::Summary& s, int digits = 2)
{
  return Fixed(s.Mean, digits) + " ± " + Fixed(s.StandardDeviation, digits);
}

int SimulateStudy(const std::vector<std::string>& argv)
{
  Arguments args(argv,
    { "participants", "seed", "out", "data", "model", "tumour", "phantom", "fle", "landmark-error", "bending", "slip",
      "surface-points", "deformation" },
    { "json", "no-cloth", "save-scenes", "no-pictures" });
  if (!args.Positionals().empty())
  {
    throw UsageError("unexpected argument '" + args.Positionals()[0] + "'");
  }
  const int participants = args.GetInt("participants", 18);
  if (participants < 2 || participants > 1000)
  {
    throw UsageError("--participants must be in [2, 1000] (the paired tests need two), got " +
      std::to_string(participants));
  }
  const int seed = args.GetInt("seed", 1);
  if (seed < 0)
  {
    throw UsageError("--seed must be >= 0, got " + std::to_string(seed));
  }
  sim::SessionOptions options;
  options.Noise.PointerFle = args.GetDouble("fle", options.Noise.PointerFle);
  options.Noise.LandmarkIdentification = args.GetDouble("landmark-error", options.Noise.LandmarkIdentification);
  options.Noise.BendingBias = args.GetDouble("bending", options.Noise.BendingBias);
  options.Noise.SlipProbability = args.GetDouble("slip", options.Noise.SlipProbability);
  options.Noise.Cloth = !args.Flag("no-cloth");
  options.SurfacePoints = args.GetInt("surface-points", options.SurfacePoints);
  for (double v : { options.Noise.PointerFle, options.Noise.LandmarkIdentification, options.Noise.BendingBias })
  {
    if (!(std::isfinite(v) && v >= 0.0 && v <= 50.0))
    {
      throw UsageError("--fle, --landmark-error and --bending must be in [0, 50] mm");
    }
  }
  if (!(options.Noise.SlipProbability >= 0.0 && options.Noise.SlipProbability <= 1.0))
  {
    throw UsageError("--slip must be a probability in [0, 1]");
  }
  if (options.SurfacePoints < 200 || options.SurfacePoints > 5000)
  {
    throw UsageError("--surface-points must be in [200, 5000] (ICP needs 200), got " +
      std::to_string(options.SurfacePoints));
  }
  // --deformation MM: the organ is pushed after the resection, traced again
  // (400 points) and the secondary registration refined by the FFD.
  const double pushMm = args.GetDouble("deformation", 0.0);
  if (!std::isfinite(pushMm) || pushMm < 0.0 || pushMm > 30.0)
  {
    throw UsageError("--deformation must be in [0, 30] mm, got " + args.Get("deformation"));
  }
  options.Deformation.Amplitude = pushMm;
  options.Deformation.TracePoints = pushMm > 0.0 ? 400 : 0;
  Output out(args.Flag("json"));
  const fs::path data = args.Get("data", LAPNAV_DEFAULT_DATA_DIR);
  const fs::path outDir = args.Get("out", "out/study");
  const std::string phantom = args.Get("phantom", "");
  if (!phantom.empty() && phantom != "ellipsoid")
  {
    throw UsageError("--phantom knows only 'ellipsoid', got '" + phantom + "'");
  }

  vtkSmartPointer<vtkPolyData> organ;
  vtkSmartPointer<vtkPolyData> tumour;
  std::string modelName;
  if (phantom == "ellipsoid")
  {
    organ = Ellipsoid();
    modelName = "ellipsoid phantom 60 x 50 x 110 mm";
  }
  else
  {
    std::string modelFile = args.Get("model", (data / "sksvtk_kidney/kidney.vtk").string());
    vtkSmartPointer<vtkMRMLStorableNode> read = ReadDataFile(modelFile, "vtkMRMLModelNode");
    auto* node = vtkMRMLModelNode::SafeDownCast(read);
    if (!node || !node->GetPolyData())
    {
      throw Failure("not a model: " + modelFile);
    }
    organ = node->GetPolyData();
    modelName = fs::path(modelFile).filename().string();
    std::string tumourFile = args.Get("tumour", args.Has("model") ? "" : (data / "sksvtk_kidney/tumors.vtk").string());
    if (!tumourFile.empty())
    {
      vtkSmartPointer<vtkMRMLStorableNode> readTumour = ReadDataFile(tumourFile, "vtkMRMLModelNode");
      auto* t = vtkMRMLModelNode::SafeDownCast(readTumour);
      tumour = t ? t->GetPolyData() : nullptr;
    }
  }
  const StudyCase study = PrepareStudyCase(organ, tumour);

  Progress progress("simulate-study");
  std::vector<ParticipantResult> results;
  fs::create_directories(outDir);
  for (int p = 1; p <= participants; ++p)
  {
    progress.Update(static_cast<double>(p - 1) / participants, "participant " + std::to_string(p));
    vtkNew<vtkMRMLScene> scene;
    auto* model = vtkMRMLModelNode::SafeDownCast(scene->AddNewNodeByClass("vtkMRMLModelNode", "organ"));
    vtkNew<vtkPolyData> copy;
    copy->DeepCopy(organ);
    model->SetAndObservePolyData(copy);
    model->CreateDefaultDisplayNodes();
    vtkNew<Workflow> logic;
    sim::SessionOptions o = options;
    o.Seed = static_cast<std::uint64_t>(seed) * 1000003ULL + static_cast<std::uint64_t>(p);
    o.IncisionCentre = study.Incision;
    results.push_back(RunParticipant(scene, model, study, o, p, logic));
    if (args.Flag("save-scenes"))
    {
      fs::path dir = outDir / ("participant" + std::to_string(p));
      fs::create_directories(dir);
      if (!scene->Commit((dir / "scene.mrml").string()))
      {
        throw Failure(scene->GetErrorMessage());
      }
    }
  }
  progress.Update(1.0, "statistics");

  std::vector<double> ia, icp, sr, predicted, freIa, rms, freSr, tctL, tctS, tctF, tctR, points, refined;
  int refused = 0;
  for (const ParticipantResult& r : results)
  {
    if (r.Refined)
    {
      refined.push_back(r.MeanRefined);
    }
    ia.push_back(r.MeanInitial);
    icp.push_back(r.MeanPrimary);
    sr.push_back(r.MeanSecondary);
    predicted.push_back(r.MeanPredicted);
    freIa.push_back(r.FreInitial);
    rms.push_back(r.IcpRms);
    freSr.push_back(r.FreSecondary);
    tctL.push_back(r.TctLandmarks);
    tctS.push_back(r.TctSurface);
    tctF.push_back(r.TctFiducials);
    tctR.push_back(r.TctSecondary);
    points.push_back(r.SurfacePoints);
    refused += r.RefusedStrokes;
  }
  const met::TestResult tTest = met::PairedTTest(sr, ia, met::Alternative::Less);
  const met::TestResult wilcoxon = met::WilcoxonSignedRank(sr, ia, met::Alternative::Less);
  const met::Interval increase = met::MeanDifferenceInterval(sr, icp, 0.95);
  const met::Summary sIa = met::Summarize(ia), sIcp = met::Summarize(icp), sSr = met::Summarize(sr);

  // The table, as printed.
  std::vector<std::string> lines;
  lines.push_back("Simulated study: " + std::to_string(participants) + " participants, seed " + std::to_string(seed) +
    ", " + modelName + ", " + std::to_string(study.Targets.size()) + " targets (4 around each pole, 10 mm deep)");
  lines.push_back("Fiducials: 4 in a 20 mm ring, " + study.IncisionNote);
  lines.push_back("Noise: pointer FLE " + Fixed(options.Noise.PointerFle, 2) + " mm/axis, landmark identification " +
    Fixed(options.Noise.LandmarkIdentification, 1) + " mm/axis, bending " + Fixed(options.Noise.BendingBias, 1) +
    " mm, slip-off " + Fixed(100 * options.Noise.SlipProbability, 0) + " % per 2 mm (" +
    Fixed(options.Noise.SlipHeight, 1) + " mm), cloth " + (options.Noise.Cloth ? "on" : "off") +
    ", organ motion <= " + Fixed(options.Noise.MotionRotation, 0) + " deg / " +
    Fixed(options.Noise.MotionTranslation, 0) + " mm");
  lines.push_back("");
  lines.push_back(Pad("", 40) + Pad("mean ± SD", 16) + Pad("median", 9) + "[min, max]");
  auto row = [&](const std::string& name, const std::vector<double>& v, const std::string& unit) {
    met::Summary s = met::Summarize(v);
    lines.push_back(Pad(name + " (" + unit + ")", 40) + Pad(PlusMinus(s), 16) + Pad(Fixed(s.Median, 2), 9) + "[" +
      Fixed(s.Minimum, 2) + ", " + Fixed(s.Maximum, 2) + "]");
  };
  row("TRE initial alignment (IA)", ia, "mm");
  row("TRE primary registration (ICP)", icp, "mm");
  row("TRE secondary registration (SR)", sr, "mm");
  if (!refined.empty())
  {
    row("TRE SR + FFD (" + Fixed(pushMm, 1) + " mm push)", refined, "mm");
  }
  row("  predicted SR error (Fitzpatrick)", predicted, "mm");
  row("FRE IA", freIa, "mm");
  row("ICP RMS", rms, "mm");
  row("FRE SR", freSr, "mm");
  row("surface points", points, "n");
  row("TCT landmark acquisition", tctL, "s");
  row("TCT surface acquisition", tctS, "s");
  row("TCT fiducial placement", tctF, "s");
  row("TCT secondary registration", tctR, "s");
  lines.push_back("");
  lines.push_back("Paired t-test SR < IA (one-sided): t = " + Fixed(tTest.Statistic, 3) + ", df = " +
    Fixed(tTest.DegreesOfFreedom, 0) + ", p = " + (tTest.PValue < 1e-4 ? "< 0.0001" : Fixed(tTest.PValue, 4)));
  lines.push_back("Wilcoxon signed-rank SR < IA (one-sided): W+ = " + Fixed(wilcoxon.Statistic, 1) + ", p = " +
    (wilcoxon.PValue < 1e-4 ? "< 0.0001" : Fixed(wilcoxon.PValue, 4)) + (wilcoxon.Exact ? " (exact)" : ""));
  lines.push_back("TRE increase primary -> secondary: " + std::string(increase.Estimate >= 0 ? "+" : "") +
    Fixed(increase.Estimate, 2) + " mm, 95 % CI [" + Fixed(increase.Lower, 2) + ", " + Fixed(increase.Upper, 2) +
    "]   (paper: +2.35 mm, 95 % CI [0.47, 4.23])");
  lines.push_back("Surface strokes refused by the workflow (re-traced): " + std::to_string(refused));
  for (const std::string& l : lines)
  {
    out.Line(l);
  }

  // CSV, one row per participant.
  std::ostringstream csv;
  csv << "participant,seed,tre_ia_mm,tre_icp_mm,tre_sr_mm,predicted_sr_mm,fre_ia_mm,icp_rms_mm,fre_sr_mm,"
         "tct_landmarks_s,tct_surface_s,tct_fiducials_s,tct_secondary_s,surface_points,refused_strokes,"
         "off_surface_samples\n";
  csv << std::setprecision(10);
  for (const ParticipantResult& r : results)
  {
    csv << r.Participant << "," << r.Seed << "," << r.MeanInitial << "," << r.MeanPrimary << "," << r.MeanSecondary
        << "," << r.MeanPredicted << "," << r.FreInitial << "," << r.IcpRms << "," << r.FreSecondary << ","
        << r.TctLandmarks << "," << r.TctSurface << "," << r.TctFiducials << "," << r.TctSecondary << ","
        << r.SurfacePoints << "," << r.RefusedStrokes << "," << r.OffSurfaceSamples << "\n";
  }
  const std::string csvFile = (outDir / "study.csv").string();
  WriteTextAtomically(csvFile, csv.str());

  // Pictures and the HTML report.
  std::vector<std::string> pictures;
  std::string why;
  if (!args.Flag("no-pictures") && lapnav::pictures::OffScreenRenderingAvailable(&why))
  {
    progress.Update(1.0, "pictures");
    const std::array<unsigned char, 3> blue = { 31, 119, 180 }, orange = { 255, 127, 14 }, green = { 44, 160, 44 },
                                       red = { 214, 39, 40 };
    sim::WriteLinePlot((outDir / "study_tre.png").string(), "Mean TRE at the 8 targets per participant",
      "participant", "TRE (mm)",
      { { "initial alignment", ia, blue }, { "primary (ICP)", icp, orange }, { "secondary", sr, green } });
    std::vector<double> increases;
    for (size_t i = 0; i < sr.size(); ++i)
    {
      increases.push_back(sr[i] - icp[i]);
    }
    sim::WriteBarPlot((outDir / "study_tre_increase.png").string(),
      "TRE increase primary -> secondary: " + Fixed(increase.Estimate, 2) + " mm, 95 % CI [" + Fixed(increase.Lower, 2) +
        ", " + Fixed(increase.Upper, 2) + "]",
      "participant", "TRE increase (mm)", {}, { { "secondary - primary", increases, red } });
    sim::WriteBarPlot((outDir / "study_tct.png").string(), "Task completion time per step", "participant",
      "TCT (s)", {},
      { { "landmarks", tctL, blue }, { "surface", tctS, orange }, { "fiducials", tctF, green },
        { "secondary", tctR, red } });
    pictures = { "study_tre.png", "study_tre_increase.png", "study_tct.png" };
  }
  else
  {
    out.Line("No pictures: " + (args.Flag("no-pictures") ? std::string("--no-pictures") : why));
  }
  std::ostringstream html;
  html << "<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>LapNav simulated study</title>"
          "<style>body{font-family:sans-serif;max-width:60em;margin:2em auto}pre{background:#f4f4f4;padding:1em}"
          "img{max-width:100%}</style></head><body>\n<h1>Simulated two-step registration study</h1>\n"
          "<p>Joeres, Mielke and Hansen's protocol (initial alignment, ICP, fiducial storage, secondary "
          "registration) played through LapNav's workflow logic for simulated participants; noise models in "
          "Documentation/Workflow.md.</p>\n<pre>";
  for (const std::string& l : lines)
  {
    std::string escaped;
    for (char c : l)
    {
      escaped += c == '<' ? std::string("&lt;") : c == '>' ? std::string("&gt;") : c == '&' ? std::string("&amp;") : std::string(1, c);
    }
    html << escaped << "\n";
  }
  html << "</pre>\n<p>Per participant: <a href=\"study.csv\">study.csv</a></p>\n";
  for (const std::string& p : pictures)
  {
    html << "<p><img src=\"" << p << "\" alt=\"" << p << "\"></p>\n";
  }
  html << "</body></html>\n";
  const std::string htmlFile = (outDir / "report.html").string();
  WriteTextAtomically(htmlFile, html.str());
  progress.Done();
  out.Line("Wrote " + csvFile + ", " + htmlFile + (pictures.empty() ? "" : " and " + std::to_string(pictures.size()) + " PNG plots"));

  auto& doc = out.Document();
  doc["participants"] = participants;
  doc["seed"] = seed;
  doc["tre"] = { { "initialAlignment", { { "mean", sIa.Mean }, { "sd", sIa.StandardDeviation } } },
    { "primary", { { "mean", sIcp.Mean }, { "sd", sIcp.StandardDeviation } } },
    { "secondary", { { "mean", sSr.Mean }, { "sd", sSr.StandardDeviation } } } };
  doc["predictedSecondaryMean"] = met::Mean(predicted);
  doc["pairedTTest"] = { { "t", tTest.Statistic }, { "df", tTest.DegreesOfFreedom }, { "p", tTest.PValue } };
  doc["wilcoxon"] = { { "W", wilcoxon.Statistic }, { "p", wilcoxon.PValue } };
  doc["treIncrease"] = { { "mean", increase.Estimate }, { "lower", increase.Lower }, { "upper", increase.Upper } };
  doc["tctSeconds"] = { { "landmarks", met::Mean(tctL) }, { "surface", met::Mean(tctS) },
    { "fiducials", met::Mean(tctF) }, { "secondary", met::Mean(tctR) } };
  doc["csv"] = csvFile;
  doc["report"] = htmlFile;
  doc["pictures"] = pictures;
  out.Finish();
  return ExitSuccess;
}

// Every numeric leaf of `baseline` compared with the same path in `metrics`.
void CompareToBaseline(const nlohmann::json& baseline, const nlohmann::json& metrics, const std::string& path,
  double tolerance, std::vector<std::string>& drifts)
{
  if (baseline.is_object())
  {
    for (auto it = baseline.begin(); it != baseline.end(); ++it)
    {
      std::string sub = path.empty() ? it.key() : path + "." + it.key();
      if (!metrics.is_object() || !metrics.contains(it.key()))
      {
        drifts.push_back(sub + ": missing from the run");
        continue;
      }
      CompareToBaseline(it.value(), metrics[it.key()], sub, tolerance, drifts);
    }
  }
  else if (baseline.is_array())
  {
    if (!metrics.is_array() || metrics.size() != baseline.size())
    {
      drifts.push_back(path + ": " + std::to_string(baseline.size()) + " values in the baseline, " +
        (metrics.is_array() ? std::to_string(metrics.size()) : std::string("none")) + " in the run");
      return;
    }
    for (size_t i = 0; i < baseline.size(); ++i)
    {
      CompareToBaseline(baseline[i], metrics[i], path + "[" + std::to_string(i) + "]", tolerance, drifts);
    }
  }
  else if (baseline.is_number())
  {
    if (!metrics.is_number())
    {
      drifts.push_back(path + ": not a number in the run");
      return;
    }
    double b = baseline.get<double>();
    double m = metrics.get<double>();
    if (!(std::abs(m - b) <= tolerance * std::max(1.0, std::abs(b))))
    {
      std::ostringstream s;
      s << std::setprecision(10) << path << ": " << m << " (baseline " << b << ", tolerance " << tolerance << ")";
      drifts.push_back(s.str());
    }
  }
  else if (baseline != metrics)
  {
    drifts.push_back(path + ": " + metrics.dump() + " (baseline " + baseline.dump() + ")");
  }
}

int Run(const std::vector<std::string>& argv)
{
  Arguments args(argv, { "step", "out", "baseline" }, { "json" });
  if (args.Positionals().size() != 1)
  {
    throw UsageError("give exactly one scene file (.mrml or .mrb)");
  }
  const std::string sceneFile = args.Positionals()[0];
  Output out(args.Flag("json"));
  vtkNew<vtkMRMLScene> scene;
  if (!scene->Connect(sceneFile))
  {
    throw Failure(scene->GetErrorMessage());
  }
  vtkNew<Workflow> logic;
  logic->SetMRMLScene(scene);
  vtkMRMLScriptedModuleNode* node = Workflow::FindParameterNode(scene);
  if (!node)
  {
    throw Failure(sceneFile + " holds no registration workflow (a ScriptedModule node of module '" +
      Workflow::GetModuleName() + "')");
  }
  if (!logic->SetParameterNode(node))
  {
    throw Failure(logic->GetLastError());
  }
  Workflow::Step step = static_cast<Workflow::Step>(
    std::min<int>(Workflow::SecondaryRegistration, static_cast<int>(logic->GetCurrentStep()) - 1));
  if (args.Has("step") && !Workflow::GetStepFromName(args.Get("step"), step))
  {
    throw UsageError("unknown --step '" + args.Get("step") +
      "': landmarkAcquisition, surfaceAcquisition, fiducialStorage or secondaryRegistration");
  }
  nlohmann::json metrics;
  if (step >= Workflow::LandmarkAcquisition)
  {
    Progress progress("run");
    progress.Update(0.1, Workflow::GetStepName(step));
    Workflow::Result r = logic->Recompute(step);
    progress.Done();
    if (!r.Success)
    {
      throw Failure(r.Message);
    }
  }
  metrics = WorkflowMetrics(logic);
  metrics["recomputedUpTo"] = step >= Workflow::LandmarkAcquisition ? Workflow::GetStepName(step) : "nothing";
  if (logic->GetNode(Workflow::SecondaryRefinementRole()))
  {
    // The FFD refinement of the secondary registration (refitted by --step secondaryRegistration).
    metrics["refinement"] = { { "rmseBefore", logic->GetResult("refinementRmseBefore") },
      { "rmseAfter", logic->GetResult("refinementRmseAfter") },
      { "minimumJacobianDeterminant", logic->GetResult("refinementMinimumJacobian") },
      { "surfacePoints", logic->GetResult("refinementSurfacePoints") } };
  }
  out.Line("Workflow in " + sceneFile + ": at '" + metrics["step"].get<std::string>() + "', recomputed up to '" +
    metrics["recomputedUpTo"].get<std::string>() + "'");
  for (const char* name : { "initialAlignmentFre", "primaryRms", "secondaryFre" })
  {
    if (metrics.contains(name))
    {
      out.Line(Pad(std::string("  ") + name, 30) + Fixed(metrics[name].get<double>(), 3) + " mm");
    }
  }
  if (metrics.contains("refinement"))
  {
    out.Line(Pad("  FFD refinement RMSE", 30) + Fixed(metrics["refinement"]["rmseBefore"].get<double>(), 3) + " -> " +
      Fixed(metrics["refinement"]["rmseAfter"].get<double>(), 3) + " mm, min det J " +
      Fixed(metrics["refinement"]["minimumJacobianDeterminant"].get<double>(), 3));
  }
  if (metrics.contains("tre"))
  {
    for (auto it = metrics["tre"].begin(); it != metrics["tre"].end(); ++it)
    {
      out.Line(Pad("  mean TRE " + it.key(), 30) + Fixed(MeanOf(it.value().get<std::vector<double>>()), 3) + " mm");
    }
  }
  if (args.Has("out"))
  {
    nlohmann::json file = { { "scene", fs::path(sceneFile).filename().string() }, { "tolerance", 1e-6 },
      { "metrics", metrics } };
    WriteTextAtomically(args.Get("out"), file.dump(2) + "\n");
    out.Line("Wrote " + args.Get("out"));
  }
  int code = ExitSuccess;
  auto& doc = out.Document();
  doc["metrics"] = metrics;
  if (args.Has("baseline"))
  {
    std::ifstream in(args.Get("baseline"));
    if (!in)
    {
      throw Failure("cannot read the baseline " + args.Get("baseline"));
    }
    nlohmann::json baseline;
    try
    {
      baseline = nlohmann::json::parse(in);
    }
    catch (const std::exception& e)
    {
      throw Failure("the baseline " + args.Get("baseline") + " is not JSON: " + e.what());
    }
    if (!baseline.contains("metrics"))
    {
      throw Failure("the baseline " + args.Get("baseline") + " has no \"metrics\"");
    }
    const double tolerance = baseline.value("tolerance", 1e-6);
    std::vector<std::string> drifts;
    CompareToBaseline(baseline["metrics"], metrics, "", tolerance, drifts);
    doc["drifts"] = drifts;
    for (const std::string& d : drifts)
    {
      out.Line("  DRIFT " + d);
    }
    out.Line(drifts.empty() ? "Every metric matches the baseline (relative tolerance " + Fixed(tolerance, 9) + ")"
                            : std::to_string(drifts.size()) + " metrics drifted from the baseline");
    code = drifts.empty() ? ExitSuccess : ExitFailure;
    if (!drifts.empty() && !out.IsJson())
    {
      std::cerr << "lapnav run: error: " << drifts.size() << " metrics drifted past their tolerance\n";
    }
  }
  out.Finish();
  return code;
}
} // namespace

static std::vector<Command> WorkflowCommands()
{
  return {
    { "simulate-study", "simulate the two-step registration study (initial alignment, ICP, secondary)",
      "Usage: lapnav simulate-study [--participants N] [--seed N] [--out DIR] [--data DIR]\n"
      "                             [--model FILE [--tumour FILE] | --phantom ellipsoid]\n"
      "                             [--fle MM] [--landmark-error MM] [--bending MM] [--slip P] [--no-cloth]\n"
      "                             [--surface-points N] [--deformation MM] [--save-scenes] [--no-pictures] [--json]\n\n"
      "Runs Joeres, Mielke and Hansen's protocol for N simulated participants (default 18) through the\n"
      "registration workflow: a virtual phantom (the kidney model of ../shared/data in a random true pose),\n"
      "a tracked pointer with Gaussian FLE (--fle, mm per axis), landmark identification error, bending\n"
      "under lateral load, tip slip-off, a cloth over half of the organ, organ motion after resection.\n"
      "Prints the study table (TRE of IA, ICP and SR, TCT per step, one-sided paired t-test SR vs IA,\n"
      "the TRE increase primary -> secondary with its 95 % CI) and writes DIR/study.csv, DIR/report.html\n"
      "and PNG plots (default out/study). --save-scenes saves each participant's scene as\n"
      "DIR/participantK/scene.mrml (re-run them with lapnav run). --deformation MM (0-30) pushes the\n"
      "organ after the resection by MM at the incision, traces 400 points of it again and refines the\n"
      "secondary registration by the FFD (an extra table row; SR TRE against the pushed targets).",
      SimulateStudy },
    { "run", "re-run a saved registration workflow headless and print or write its metrics",
      "Usage: lapnav run <scene.mrml|scene.mrb> [--step STEP] [--out metrics.json] [--baseline FILE] [--json]\n\n"
      "Loads the scene, resumes its registration workflow and recomputes every registration from the\n"
      "recorded acquisitions up to STEP (landmarkAcquisition: initial alignment, surfaceAcquisition: ICP,\n"
      "fiducialStorage: stored fiducials, secondaryRegistration: secondary; default: the last completed).\n"
      "Prints FRE, ICP RMS, the FFD refinement's RMSE when the secondary registration was refined\n"
      "(secondaryRegistration refits it), and, with targets and ground truth (simulated sessions), the TRE.\n"
      "--out writes the metrics as JSON (a baseline); --baseline compares with one and exits 1 when a\n"
      "metric drifted past the baseline's relative tolerance.",
      Run },
  };
}
LAPNAV_REGISTER_COMMANDS(WorkflowCommands);
} // namespace cli
} // namespace lapnav
