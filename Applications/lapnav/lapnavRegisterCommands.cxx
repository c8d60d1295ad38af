// `lapnav register paired` and `lapnav register icp`: rigid registration of
// files through the Registration module logic, so the command line computes
// exactly what a scene would (world RAS coordinates, fixed <- moving, written
// as Slicer writes transforms: ITK .h5/.tfm in LPS, or a plain 4x4 matrix).
#include "lapnavCLI.h"
#include "lapnavSceneIO.h"

#include "vtkSlicerRegistrationLogic.h"

#include "RegistrationVtk.h"

#include "vtkMRMLLinearTransformNode.h"
#include "vtkMRMLMarkupsNode.h"
#include "vtkMRMLModelNode.h"
#include "vtkMRMLScene.h"

#include <vtkCallbackCommand.h>
#include <vtkCommand.h>
#include <vtkMatrix4x4.h>
#include <vtkNew.h>

#include <cmath>
#include <iomanip>
#include <sstream>

namespace reg = lapnav::registration;

namespace lapnav
{
namespace cli
{
namespace
{

nlohmann::json MatrixJson(const Eigen::Matrix4d& m)
{
  nlohmann::json rows = nlohmann::json::array();
  for (int r = 0; r < 4; ++r)
  {
    rows.push_back({ m(r, 0), m(r, 1), m(r, 2), m(r, 3) });
  }
  return rows;
}

void MatrixLines(const Output& out, const Eigen::Matrix4d& m)
{
  out.Line("Transform (fixed <- moving, RAS):");
  for (int r = 0; r < 4; ++r)
  {
    std::ostringstream line;
    line << " ";
    for (int c = 0; c < 4; ++c)
    {
      line << " " << std::setw(12) << Fixed(m(r, c), 6);
    }
    out.Line(line.str());
  }
}


// Forwards the logic's ProgressEvent to the terminal's progress bar.
struct ProgressForwarder
{
  Progress Bar;
  vtkNew<vtkCallbackCommand> Command;
  explicit ProgressForwarder(vtkSlicerRegistrationLogic* logic, const std::string& task)
    : Bar(task)
  {
    this->Command->SetClientData(&this->Bar);
    this->Command->SetCallback([](vtkObject*, unsigned long, void* clientData, void* callData) {
      static_cast<Progress*>(clientData)->Update(*static_cast<double*>(callData));
    });
    logic->AddObserver(vtkCommand::ProgressEvent, this->Command);
  }
};

void WriteTransform(vtkMRMLLinearTransformNode* transform, const std::string& path, Output& out)
{
  WriteDataFile(transform, path);
  out.Document()["output"] = path;
  out.Line("Wrote " + path);
}

int RegisterPaired(const std::vector<std::string>& argv)
{
  Arguments args(argv, { "moving", "fixed", "out", "fle", "targets" }, { "similarity", "json" });
  if (!args.Positionals().empty())
  {
    throw UsageError("unexpected argument '" + args.Positionals()[0] + "'");
  }
  const std::string movingPath = args.Required("moving");
  const std::string fixedPath = args.Required("fixed");
  const std::string outPath = args.Required("out");
  vtkSlicerRegistrationLogic::PairedPointOptions options;
  options.Algorithm.similarity = args.Flag("similarity");
  if (args.Has("fle"))
  {
    options.Fle = args.GetDouble("fle", 0.0);
    if (options.Fle < 0.0)
    {
      throw UsageError("option --fle expects a distance >= 0 in mm");
    }
  }
  Output out(args.Flag("json"));

  vtkNew<vtkMRMLScene> scene;
  auto* moving = vtkMRMLMarkupsNode::SafeDownCast(ReadIntoScene(scene, movingPath, { "vtkMRMLMarkupsNode" }));
  auto* fixed = vtkMRMLMarkupsNode::SafeDownCast(ReadIntoScene(scene, fixedPath, { "vtkMRMLMarkupsNode" }));
  if (args.Has("targets"))
  {
    options.Targets = vtkMRMLMarkupsNode::SafeDownCast(ReadIntoScene(scene, args.Get("targets"), { "vtkMRMLMarkupsNode" }));
  }
  vtkNew<vtkSlicerRegistrationLogic> logic;
  logic->SetMRMLScene(scene);
  ProgressForwarder progress(logic, "register paired");
  auto result = logic->RegisterPairedPoints(moving, fixed, nullptr, options);
  progress.Bar.Done();
  if (!result.Success)
  {
    throw Failure(result.ErrorMessage);
  }

  auto& doc = out.Document();
  const size_t n = result.Residuals.size();
  doc["moving"] = movingPath;
  doc["fixed"] = fixedPath;
  doc["pairedBy"] = vtkSlicerRegistrationLogic::PairingAsString(result.PairedBy);
  doc["similarity"] = options.Algorithm.similarity;
  doc["scale"] = result.Scale;
  doc["fre"] = result.Fre;
  doc["worstPair"] = result.WorstPair;
  doc["suspect"] = result.Suspect >= 0 ? nlohmann::json(result.Labels[static_cast<size_t>(result.Suspect)])
                                       : nlohmann::json(nullptr);
  doc["pairs"] = nlohmann::json::array();
  out.Line("Paired " + std::to_string(n) + " points by " + vtkSlicerRegistrationLogic::PairingAsString(result.PairedBy) +
    " (" + (options.Algorithm.similarity ? "similarity" : "rigid") + ")");
  out.Line("FRE " + Fixed(result.Fre, 3) + " mm" +
    (options.Algorithm.similarity ? ", scale " + Fixed(result.Scale, 6) : std::string()));
  out.Line(std::string("  pair  label") + std::string(10, ' ') + "residual (mm)" +
    (result.LeaveOneOutErrors.empty() ? "" : "  left out (mm)"));
  for (size_t i = 0; i < n; ++i)
  {
    nlohmann::json pair = { { "label", result.Labels[i] }, { "movingIndex", result.MovingIndices[i] },
      { "fixedIndex", result.FixedIndices[i] }, { "residual", result.Residuals[i] } };
    std::ostringstream line;
    line << "  " << std::setw(4) << i + 1 << "  " << std::left << std::setw(15) << result.Labels[i] << std::right
         << std::setw(13) << Fixed(result.Residuals[i], 3);
    if (!result.LeaveOneOutErrors.empty())
    {
      double e = result.LeaveOneOutErrors[i];
      pair["leaveOneOutError"] = std::isfinite(e) ? nlohmann::json(e) : nlohmann::json(nullptr);
      line << std::setw(16) << (std::isfinite(e) ? Fixed(e, 3) : std::string("-"));
    }
    if (static_cast<int>(i) == result.WorstPair)
    {
      line << "  <- worst";
    }
    if (static_cast<int>(i) == result.Suspect)
    {
      line << ", suspect";
    }
    doc["pairs"].push_back(pair);
    out.Line(line.str());
  }
  if (n < 4)
  {
    out.Line("Leave-one-out: needs at least 4 pairs");
  }
  else if (result.Suspect >= 0)
  {
    out.Line("Leave-one-out suspect: " + result.Labels[static_cast<size_t>(result.Suspect)] +
      " (moved or mis-picked? re-pick it or register without it)");
  }
  else
  {
    out.Line("Leave-one-out: no suspect");
  }
  doc["fle"] = result.Fle;
  doc["fleEstimated"] = result.FleEstimated;
  doc["expectedFre"] = result.ExpectedFre;
  out.Line("FLE " + Fixed(result.Fle, 3) + " mm" + (result.FleEstimated ? " (estimated from the FRE)" : " (given)") +
    ", expected FRE " + Fixed(result.ExpectedFre, 3) + " mm");
  doc["targets"] = nlohmann::json::array();
  if (options.Targets)
  {
    out.Line("Expected TRE at targets (Fitzpatrick 1998):");
    for (size_t i = 0; i < result.ExpectedTre.size(); ++i)
    {
      doc["targets"].push_back({ { "label", result.TargetLabels[i] }, { "expectedTre", result.ExpectedTre[i] } });
      out.Line("  " + result.TargetLabels[i] + "  " + Fixed(result.ExpectedTre[i], 3) + " mm");
    }
  }
  doc["transform"] = MatrixJson(result.Transform);
  MatrixLines(out, result.Transform);
  WriteTransform(result.OutputTransform, outPath, out);
  out.Finish();
  return ExitSuccess;
}

reg::IcpMethod ParseMethod(const std::string& name)
{
  for (reg::IcpMethod m : { reg::IcpMethod::PointToPlane, reg::IcpMethod::PointToPoint, reg::IcpMethod::PointToSurface })
  {
    if (name == reg::ToString(m))
    {
      return m;
    }
  }
  throw UsageError("option --method expects point-to-plane, point-to-point or point-to-surface, got \"" + name + "\"");
}

Eigen::Vector3d ParsePoint(const std::string& option, const std::string& text)
{
  std::istringstream s(text);
  s.imbue(std::locale::classic());
  Eigen::Vector3d p;
  char comma1 = 0;
  char comma2 = 0;
  if (!(s >> p.x() >> comma1 >> p.y() >> comma2 >> p.z()) || comma1 != ',' || comma2 != ',' || !(s >> std::ws).eof() ||
    !p.allFinite())
  {
    throw UsageError("option --" + option + " expects x,y,z in mm, got \"" + text + "\"");
  }
  return p;
}

int RegisterIcpCommand(const std::vector<std::string>& argv)
{
  Arguments args(argv,
    { "moving", "fixed", "out", "init", "method", "visible-from", "max-iterations", "max-distance", "trim" },
    { "similarity", "json" });
  if (!args.Positionals().empty())
  {
    throw UsageError("unexpected argument '" + args.Positionals()[0] + "'");
  }
  const std::string movingPath = args.Required("moving");
  const std::string fixedPath = args.Required("fixed");
  const std::string outPath = args.Required("out");
  reg::IcpOptions options;
  options.method = ParseMethod(args.Get("method", "point-to-plane"));
  options.similarity = args.Flag("similarity");
  options.maximumIterations = args.GetInt("max-iterations", options.maximumIterations);
  if (options.maximumIterations < 1)
  {
    throw UsageError("option --max-iterations expects a positive integer");
  }
  options.maximumCorrespondenceDistance = args.GetDouble("max-distance", options.maximumCorrespondenceDistance);
  if (!(options.maximumCorrespondenceDistance > 0.0))
  {
    throw UsageError("option --max-distance expects a distance > 0 in mm");
  }
  options.trimmedFraction = args.GetDouble("trim", options.trimmedFraction);
  if (!(options.trimmedFraction > 0.0 && options.trimmedFraction <= 1.0))
  {
    throw UsageError("option --trim expects a fraction in (0, 1]");
  }
  if (args.Has("visible-from"))
  {
    options.visibleFrom = ParsePoint("visible-from", args.Get("visible-from"));
  }
  Output out(args.Flag("json"));

  vtkNew<vtkMRMLScene> scene;
  if (args.Has("init"))
  {
    auto* init = vtkMRMLLinearTransformNode::SafeDownCast(
      ReadIntoScene(scene, args.Get("init"), { "vtkMRMLLinearTransformNode" }));
    options.initialTransform = reg::FromVtkMatrix(init->GetMatrixTransformToParent());
  }
  vtkMRMLNode* moving = ReadIntoScene(scene, movingPath, { "vtkMRMLModelNode", "vtkMRMLMarkupsNode" });
  vtkMRMLNode* fixed = ReadIntoScene(scene, fixedPath, { "vtkMRMLModelNode" });
  vtkNew<vtkSlicerRegistrationLogic> logic;
  logic->SetMRMLScene(scene);
  ProgressForwarder progress(logic, "register icp");
  auto result = logic->RegisterIcp(moving, fixed, nullptr, options);
  progress.Bar.Done();
  if (!result.Success)
  {
    throw Failure(result.ErrorMessage);
  }

  auto& doc = out.Document();
  doc["moving"] = movingPath;
  doc["fixed"] = fixedPath;
  doc["method"] = reg::ToString(options.method);
  doc["movingPoints"] = result.NumberOfMovingPoints;
  doc["fixedPoints"] = result.NumberOfFixedPoints;
  doc["rms"] = result.Icp.rms;
  doc["inlierFraction"] = result.Icp.inlierFraction;
  doc["iterations"] = result.Icp.iterations;
  doc["stopReason"] = reg::ToString(result.Icp.stopReason);
  doc["message"] = result.Icp.message;
  doc["scale"] = result.Icp.scale;
  doc["transform"] = MatrixJson(result.Icp.transform);
  out.Line("ICP " + reg::ToString(options.method) + ": " + std::to_string(result.NumberOfMovingPoints) +
    " moving points onto " + std::to_string(result.NumberOfFixedPoints) + " fixed points" +
    (options.visibleFrom ? " (visible part)" : ""));
  out.Line("RMS " + Fixed(result.Icp.rms, 3) + " mm over inliers, inlier fraction " + Fixed(result.Icp.inlierFraction, 3) +
    ", " + std::to_string(result.Icp.iterations) + " iterations");
  out.Line("Stopped: " + result.Icp.message);
  MatrixLines(out, result.Icp.transform);
  WriteTransform(result.OutputTransform, outPath, out);
  out.Finish();
  return ExitSuccess;
}
} // namespace

static std::vector<Command> RegisterCommands()
{
  return {
    { "register paired", "rigid (or similarity) registration of two corresponding markups lists",
      "Usage: lapnav register paired --moving A.mrk.json --fixed B.mrk.json --out T.h5\n"
      "                              [--similarity] [--fle MM] [--targets T.mrk.json] [--json]\n\n"
      "Registers the moving control points onto the fixed ones (world RAS coordinates) and\n"
      "writes the fixed <- moving transform (.h5/.tfm: ITK, as Slicer; .4x4: plain matrix).\n"
      "Points pair by label when every label occurs once in each list and the label sets\n"
      "are equal, else by order. Prints the FRE, each pair's residual (worst flagged), the\n"
      "leave-one-out error and suspect (4 pairs or more), and the expected FRE and TRE at\n"
      "the --targets for the RMS 3-D fiducial localisation error --fle (default: estimated\n"
      "from the FRE). Collinear, duplicate or too few points, or lists that do not pair up,\n"
      "are refused (exit 1).",
      RegisterPaired },
    { "register icp", "ICP of a model, point cloud or markups onto a model or point cloud",
      "Usage: lapnav register icp --moving model-or-points --fixed model-or-points --out T.h5\n"
      "                           [--init T.h5] [--method point-to-plane|point-to-point|point-to-surface]\n"
      "                           [--visible-from x,y,z] [--max-iterations N] [--max-distance MM]\n"
      "                           [--trim F] [--similarity] [--json]\n\n"
      "Registers the moving points onto the fixed surface with iterative closest points\n"
      "and writes the fixed <- moving transform. Inputs: any model, point cloud (.vtk, .vtp,\n"
      ".stl, .obj, .ply, plain x y z .xyz/.txt) or markups file. --init (a transform file)\n"
      "is applied to the moving points first, and the written transform includes it.\n"
      "--visible-from registers only to the part of the fixed surface facing that point\n"
      "(RAS mm). Default method point-to-plane, 100 iterations, no distance limit, no trimming.\n"
      "A run that ends with too few inliers or a degenerate configuration is refused (exit 1).",
      RegisterIcpCommand },
  };
}
LAPNAV_REGISTER_COMMANDS(RegisterCommands);
} // namespace cli
} // namespace lapnav
