// `lapnav register ffd`: B-spline free-form deformation of a model onto a
// point cloud through the Registration module's deformable logic, written as
// an ITK B-spline transform (.h5/.tfm) that Slicer reads.
#include "lapnavCLI.h"
#include "lapnavSceneIO.h"

#include "vtkSlicerDeformableRegistrationLogic.h"

#include "vtkMRMLBSplineTransformNode.h"
#include "vtkMRMLLinearTransformNode.h"
#include "vtkMRMLModelNode.h"
#include "vtkMRMLScene.h"
#include "vtkMRMLTransformNode.h"

#include <vtkCallbackCommand.h>
#include <vtkCommand.h>
#include <vtkNew.h>

#include <cmath>
#include <iomanip>
#include <sstream>

namespace def = lapnav::deformable;

namespace lapnav
{
namespace cli
{
namespace
{


def::Correspondence ParseCost(const std::string& name)
{
  for (def::Correspondence c :
    { def::Correspondence::MovingToFixed, def::Correspondence::FixedToMoving, def::Correspondence::Symmetric })
  {
    if (name == def::ToString(c))
    {
      return c;
    }
  }
  throw UsageError("option --cost expects moving-to-fixed, fixed-to-moving or symmetric, got \"" + name + "\"");
}

int RegisterFfdCommand(const std::vector<std::string>& argv)
{
  Arguments args(argv,
    { "moving", "fixed", "out", "init", "spacing", "grid-fraction", "control-points", "bending", "membrane",
      "displacement", "jacobian-floor", "max-iterations", "levels", "cost" },
    { "json" });
  if (!args.Positionals().empty())
  {
    throw UsageError("unexpected argument '" + args.Positionals()[0] + "'");
  }
  const std::string movingPath = args.Required("moving");
  const std::string fixedPath = args.Required("fixed");
  const std::string outPath = args.Required("out");
  def::FfdOptions options;
  const int gridChoices = (args.Has("spacing") ? 1 : 0) + (args.Has("grid-fraction") ? 1 : 0) +
    (args.Has("control-points") ? 1 : 0);
  if (gridChoices > 1)
  {
    throw UsageError("give only one of --spacing, --grid-fraction and --control-points");
  }
  if (args.Has("spacing"))
  {
    options.grid.spacing = args.GetDouble("spacing", 0.0);
    if (!(*options.grid.spacing > 0.0))
    {
      throw UsageError("option --spacing expects a distance > 0 in mm");
    }
  }
  if (args.Has("grid-fraction"))
  {
    options.grid.gridFraction = args.GetDouble("grid-fraction", 15.0);
    if (!(options.grid.gridFraction >= 1.0))
    {
      throw UsageError("option --grid-fraction expects a number >= 1 (spacing = extent / fraction)");
    }
  }
  if (args.Has("control-points"))
  {
    options.grid.controlPoints = args.GetInt("control-points", 0);
    if (*options.grid.controlPoints < 4)
    {
      throw UsageError("option --control-points expects an integer >= 4 per axis");
    }
  }
  options.bendingWeight = args.GetDouble("bending", options.bendingWeight);
  if (!(options.bendingWeight >= 0.0))
  {
    throw UsageError("option --bending expects a weight >= 0");
  }
  options.membraneWeight = args.GetDouble("membrane", options.membraneWeight);
  if (!(options.membraneWeight >= 0.0))
  {
    throw UsageError("option --membrane expects a weight >= 0");
  }
  if (args.Has("displacement"))
  {
    options.displacementWeight = args.GetDouble("displacement", 0.0);
    if (!(*options.displacementWeight >= 0.0))
    {
      throw UsageError("option --displacement expects a weight >= 0");
    }
  }
  if (args.Has("jacobian-floor"))
  {
    if (args.Get("jacobian-floor") == "none")
    {
      options.jacobianFloor.reset();
    }
    else
    {
      options.jacobianFloor = args.GetDouble("jacobian-floor", 0.2);
      if (!(*options.jacobianFloor < 1.0))
      {
        throw UsageError("option --jacobian-floor expects a number below 1, or none");
      }
    }
  }
  options.maximumIterations = args.GetInt("max-iterations", options.maximumIterations);
  if (options.maximumIterations < 1)
  {
    throw UsageError("option --max-iterations expects a positive integer");
  }
  options.levels = args.GetInt("levels", options.levels);
  if (options.levels < 1 || options.levels > 6)
  {
    throw UsageError("option --levels expects an integer in 1..6");
  }
  options.correspondence = ParseCost(args.Get("cost", def::ToString(options.correspondence)));
  Output out(args.Flag("json"));

  vtkNew<vtkMRMLScene> scene;
  vtkMRMLNode* moving = ReadIntoScene(scene, movingPath, { "vtkMRMLModelNode", "vtkMRMLMarkupsNode" });
  vtkMRMLNode* fixed = ReadIntoScene(scene, fixedPath, { "vtkMRMLModelNode" });
  if (args.Has("init"))
  {
    // The initial (rigid) alignment moves the model first; the deformation is
    // computed in the fixed frame after it.
    auto* init = vtkMRMLLinearTransformNode::SafeDownCast(
      ReadIntoScene(scene, args.Get("init"), { "vtkMRMLLinearTransformNode" }));
    auto* transformable = vtkMRMLTransformableNode::SafeDownCast(moving);
    if (!init || !transformable || !transformable->SetAndObserveTransformNodeID(init->GetID()))
    {
      throw Failure("could not apply the initial transform " + args.Get("init"));
    }
  }
  vtkNew<vtkSlicerDeformableRegistrationLogic> logic;
  logic->SetMRMLScene(scene);
  Progress bar("register ffd");
  vtkNew<vtkCallbackCommand> command;
  command->SetClientData(&bar);
  command->SetCallback([](vtkObject*, unsigned long, void* clientData, void* callData) {
    static_cast<Progress*>(clientData)->Update(*static_cast<double*>(callData));
  });
  logic->AddObserver(vtkCommand::ProgressEvent, command);
  auto result = logic->RegisterFfd(moving, fixed, nullptr, options);
  bar.Done();
  if (!result.Success)
  {
    throw Failure(result.ErrorMessage);
  }
  const def::FfdResult& ffd = result.Ffd;
  auto& doc = out.Document();
  doc["moving"] = movingPath;
  doc["fixed"] = fixedPath;
  doc["movingPoints"] = result.NumberOfMovingPoints;
  doc["fixedPoints"] = result.NumberOfFixedPoints;
  doc["gridSize"] = { ffd.grid.size[0], ffd.grid.size[1], ffd.grid.size[2] };
  doc["gridSpacing"] = { ffd.grid.spacing[0], ffd.grid.spacing[1], ffd.grid.spacing[2] };
  doc["gridOrigin"] = { ffd.grid.origin[0], ffd.grid.origin[1], ffd.grid.origin[2] };
  doc["bendingWeight"] = options.bendingWeight;
  doc["membraneWeight"] = options.membraneWeight;
  if (options.displacementWeight)
  {
    doc["displacementWeight"] = *options.displacementWeight;
  }
  if (options.jacobianFloor)
  {
    doc["jacobianFloor"] = *options.jacobianFloor;
  }
  doc["foldRejections"] = ffd.foldRejections;
  doc["cost"] = def::ToString(options.correspondence);
  doc["rmseBefore"] = ffd.rmseBefore;
  doc["rmseAfter"] = ffd.rmseAfter;
  doc["relativeRmseReduction"] = ffd.relativeRmseReduction;
  doc["minimumJacobianDeterminant"] = ffd.minimumJacobianDeterminant;
  doc["iterations"] = ffd.iterations;
  doc["converged"] = ffd.converged;
  doc["seconds"] = ffd.seconds;
  out.Line("FFD: " + std::to_string(result.NumberOfMovingPoints) + " moving points onto " +
    std::to_string(result.NumberOfFixedPoints) + " fixed points, grid " + std::to_string(ffd.grid.size[0]) + " x " +
    std::to_string(ffd.grid.size[1]) + " x " + std::to_string(ffd.grid.size[2]) + " (spacing " +
    Fixed(ffd.grid.spacing[0], 2) + " x " + Fixed(ffd.grid.spacing[1], 2) + " x " + Fixed(ffd.grid.spacing[2], 2) +
    " mm), bending " + Fixed(options.bendingWeight, 3) + ", membrane " + Fixed(options.membraneWeight, 3) +
    ", cost " + def::ToString(options.correspondence));
  out.Line("RMSE " + Fixed(ffd.rmseBefore, 3) + " -> " + Fixed(ffd.rmseAfter, 3) + " mm, -dRMSE " +
    Fixed(ffd.relativeRmseReduction, 3));
  out.Line("Minimum Jacobian determinant " + Fixed(ffd.minimumJacobianDeterminant, 3) +
    (ffd.minimumJacobianDeterminant <= 0.0 ? " (the deformation folds: raise --bending)" : " (no folding)") +
    (ffd.foldRejections > 0 ? "; " + std::to_string(ffd.foldRejections) + " steps refused by the fold check" : ""));
  out.Line(std::to_string(ffd.iterations) + " iterations in " + Fixed(ffd.seconds, 2) + " s; " + ffd.message);
  WriteDataFile(result.OutputTransform, outPath);
  doc["output"] = outPath;
  out.Line("Wrote " + outPath + (args.Has("init") ? " (apply it after --init: place the init transform under it)" : ""));
  out.Finish();
  return ExitSuccess;
}
} // namespace

static std::vector<Command> DeformableCommands()
{
  return {
    { "register ffd", "B-spline free-form deformation of a model onto a point cloud",
      "Usage: lapnav register ffd --moving model --fixed cloud --out B.h5 [--init T.h5]\n"
      "                           [--spacing MM | --grid-fraction F | --control-points N]\n"
      "                           [--bending W] [--membrane W] [--displacement W]\n"
      "                           [--jacobian-floor F|none] [--max-iterations N] [--levels L]\n"
      "                           [--cost moving-to-fixed|fixed-to-moving|symmetric] [--json]\n\n"
      "Deforms the moving points (model vertices, point cloud or markups; world RAS,\n"
      "after --init) with a cubic B-spline grid to fit the fixed cloud, and writes the\n"
      "grid as an ITK B-spline transform (.h5/.tfm, as Slicer: the grid is the transform\n"
      "to parent, so the model placed under it is deformed). Default grid spacing extent/15\n"
      "on each axis; regularisation (relative weights, need no tuning): bending 1, membrane\n"
      "0.1, displacement 0.01 (0.1 with --cost fixed-to-moving, which keeps the unseen part\n"
      "rigid); steps that would bring det J below 0.2 are refused (--jacobian-floor none:\n"
      "no check); 3 coarse-to-fine levels, at most 1000 iterations, cost moving-to-fixed;\n"
      "use fixed-to-moving when the cloud sees only part of the organ. Prints the RMSE\n"
      "before and after, -dRMSE, the minimum Jacobian determinant (<= 0: folding),\n"
      "iterations and time. Empty, NaN or flat inputs are refused (exit 1).",
      RegisterFfdCommand },
  };
}
LAPNAV_REGISTER_COMMANDS(DeformableCommands);
} // namespace cli
} // namespace lapnav
