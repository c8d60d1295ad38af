// vtkSlicerRegistrationLogic: rigid registration of scene nodes, the logic
// of the Registration module (no Qt). Paired points between two markups
// lists and ICP of a model, point cloud or markups list onto a model or point
// cloud, both in world (RAS) coordinates, with the fixed <- moving result
// written into a linear transform node that references its inputs with
// Slicer's roles `spatialRegistrationMoving` / `spatialRegistrationFixed`
// (as SlicerIGT's Fiducial Registration Wizard and Slicer's General
// Registration do). Each write can be undone.
//
// The moving node may sit under the output transform (Slicer's "model under
// the registration transform" layout): its points are then taken in the frame
// just below the output (world with the output's own matrix removed), so the
// result written into the output carries the node onto the fixed one. The
// fixed node may not be under the output.
//
// Algorithms: Logic/Registration (Arun 1987 / Umeyama 1991, Fitzpatrick,
// West and Maurer 1998, Besl and McKay 1992, Chen and Medioni 1992).
#ifndef vtkSlicerRegistrationLogic_h
#define vtkSlicerRegistrationLogic_h

#include "FiducialErrors.h"
#include "IterativeClosestPoint.h"
#include "PairedPointRegistration.h"

#include <vtkObject.h>
#include <vtkSmartPointer.h>

#include <limits>
#include <map>
#include <string>
#include <vector>

class vtkMatrix4x4;
class vtkMRMLLinearTransformNode;
class vtkMRMLMarkupsNode;
class vtkMRMLNode;
class vtkMRMLScene;

class vtkSlicerRegistrationLogic : public vtkObject
{
public:
  static vtkSlicerRegistrationLogic* New();
  vtkTypeMacro(vtkSlicerRegistrationLogic, vtkObject);
  void PrintSelf(ostream& os, vtkIndent indent) override;

  /// Held by a smart pointer; changing the scene forgets every undo step.
  void SetMRMLScene(vtkMRMLScene* scene);
  vtkMRMLScene* GetMRMLScene() const;

  static const char* MovingReferenceRole() { return "spatialRegistrationMoving"; }
  static const char* FixedReferenceRole() { return "spatialRegistrationFixed"; }

  enum class Pairing
  {
    ByLabel, ///< every label occurs once in each list and the two label sets are equal
    ByOrder  ///< otherwise: control point i with control point i
  };
  static const char* PairingAsString(Pairing pairing);

  struct PairedPointOptions
  {
    lapnav::registration::PairedPointOptions Algorithm;
    lapnav::registration::LeaveOneOutOptions LeaveOneOut;
    /// RMS 3-D fiducial localisation error (mm) for the expected errors;
    /// NaN: estimated from the FRE (EstimateFleFromFre).
    double Fle = std::numeric_limits<double>::quiet_NaN();
    /// Optional: points at which to predict the TRE. Their world positions
    /// are taken relative to the moving list's world positions.
    vtkMRMLMarkupsNode* Targets = nullptr;
  };

  struct PairedPointResult
  {
    bool Success = false;
    std::string ErrorMessage; ///< why it was refused (Success false)
    vtkMRMLLinearTransformNode* OutputTransform = nullptr; ///< the node written (owned by the scene)
    bool OutputTransformCreated = false;
    Pairing PairedBy = Pairing::ByOrder;
    /// Control point index in each list of pair i; points that are not
    /// "defined" in either list are left out.
    std::vector<int> MovingIndices;
    std::vector<int> FixedIndices;
    std::vector<std::string> Labels; ///< the moving list's label of pair i
    Eigen::Matrix4d Transform = Eigen::Matrix4d::Identity(); ///< fixed <- moving, world
    double Scale = 1.0;
    double Fre = 0.0;
    std::vector<double> Residuals; ///< |fixed_i - T(moving_i)|, mm
    int WorstPair = -1;            ///< index into the pairs of the largest residual
    /// Leave-one-out (four pairs or more; else empty / -1).
    std::vector<double> LeaveOneOutErrors;
    int Suspect = -1;
    double Fle = 0.0;          ///< the FLE used for the predictions
    bool FleEstimated = false; ///< true when Fle came from the FRE
    double ExpectedFre = 0.0;  ///< sqrt((1 - 2/N) FLE^2)
    std::vector<std::string> TargetLabels;
    std::vector<double> ExpectedTre; ///< per target, mm
  };

  /// Registers the defined control points of `moving` onto those of `fixed`
  /// (world coordinates of both). Writes the matrix into `output`, or into a
  /// new linear transform node added to the scene when `output` is null.
  /// On refusal the output is untouched and ErrorMessage says why.
  PairedPointResult RegisterPairedPoints(vtkMRMLMarkupsNode* moving, vtkMRMLMarkupsNode* fixed,
    vtkMRMLLinearTransformNode* output, const PairedPointOptions& options);
  PairedPointResult RegisterPairedPoints(
    vtkMRMLMarkupsNode* moving, vtkMRMLMarkupsNode* fixed, vtkMRMLLinearTransformNode* output);

  struct IcpResult
  {
    bool Success = false;
    std::string ErrorMessage;
    vtkMRMLLinearTransformNode* OutputTransform = nullptr;
    bool OutputTransformCreated = false;
    int NumberOfMovingPoints = 0;
    int NumberOfFixedPoints = 0; ///< after hidden-surface removal
    lapnav::registration::IcpResult Icp; ///< transform is fixed <- moving, world
  };

  /// Registers the points of `moving` (a model, point cloud or markups node)
  /// onto the surface of `fixed` (a model or point cloud; points, normals and
  /// triangles), both in world coordinates. options.initialTransform and
  /// options.visibleFrom are in world coordinates too (for a moving node under
  /// the output, initialTransform maps the frame below the output to world:
  /// pass the output's current matrix to start from where the node is drawn).
  /// Writes the result as
  /// RegisterPairedPoints does; a run that stops with TooFewInliers or
  /// Degenerate is a refusal.
  IcpResult RegisterIcp(vtkMRMLNode* moving, vtkMRMLNode* fixed, vtkMRMLLinearTransformNode* output,
    const lapnav::registration::IcpOptions& options);
  IcpResult RegisterIcp(vtkMRMLNode* moving, vtkMRMLNode* fixed, vtkMRMLLinearTransformNode* output);

  /// Restores the matrix (and the registration references) `transform` had
  /// before the last registration written into it. False when there is
  /// nothing to undo for it.
  bool Undo(vtkMRMLLinearTransformNode* transform);
  int GetNumberOfUndoSteps(vtkMRMLLinearTransformNode* transform) const;
  void ClearUndo();

protected:
  vtkSlicerRegistrationLogic();
  ~vtkSlicerRegistrationLogic() override;
  vtkSlicerRegistrationLogic(const vtkSlicerRegistrationLogic&) = delete;
  void operator=(const vtkSlicerRegistrationLogic&) = delete;

  struct UndoStep
  {
    vtkSmartPointer<vtkMatrix4x4> Matrix;
    std::string MovingID;
    std::string FixedID;
  };

  /// Checks `output` (or that a new one can be made): "" when usable.
  std::string CheckOutput(vtkMRMLNode* moving, vtkMRMLNode* fixed, vtkMRMLLinearTransformNode* output) const;
  /// Remembers the old state, writes the matrix and references; creates the
  /// node when `output` is null.
  vtkMRMLLinearTransformNode* WriteResult(const Eigen::Matrix4d& transform, vtkMRMLNode* moving,
    vtkMRMLNode* fixed, vtkMRMLLinearTransformNode* output, const std::string& newName);
  void ReportProgress(double fraction);

  vtkSmartPointer<vtkMRMLScene> Scene;
  std::map<std::string, std::vector<UndoStep>> UndoStacks;
  /// Undo steps kept per transform node (the oldest are dropped).
  static constexpr size_t MaximumUndoSteps = 20;
};

#endif
