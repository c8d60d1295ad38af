// vtkSlicerDeformableRegistrationLogic: B-spline free-form deformation of a
// model (or point cloud, or markups list) onto a model or point cloud, the
// deformable part of the Registration module (no Qt). Points are taken in
// world (RAS) coordinates; the result is written into a
// vtkMRMLBSplineTransformNode whose grid is the transform *to parent*
// (fixed <- moving, so a node placed under it lands where the registration
// says), referencing its inputs with Slicer's roles spatialRegistrationMoving
// / spatialRegistrationFixed. Saved as ITK .h5/.tfm, the grid is written as
// Slicer writes a to-parent grid ("InverseBSplineTransform_double_3_3",
// see vtkMRMLTransformStorageNode), which Slicer reads back unchanged.
//
// Algorithm: Logic/Deformable/FreeFormDeformation.h (Rueckert et al. 1999).
#ifndef vtkSlicerDeformableRegistrationLogic_h
#define vtkSlicerDeformableRegistrationLogic_h

#include "FreeFormDeformation.h"

#include <vtkObject.h>
#include <vtkSmartPointer.h>

#include <string>

class vtkMRMLBSplineTransformNode;
class vtkMRMLNode;
class vtkMRMLScene;

class vtkSlicerDeformableRegistrationLogic : public vtkObject
{
public:
  static vtkSlicerDeformableRegistrationLogic* New();
  vtkTypeMacro(vtkSlicerDeformableRegistrationLogic, vtkObject);
  void PrintSelf(ostream& os, vtkIndent indent) override;

  void SetMRMLScene(vtkMRMLScene* scene);
  vtkMRMLScene* GetMRMLScene() const;

  struct FfdResult
  {
    bool Success = false;
    std::string ErrorMessage;                               ///< why it was refused
    vtkMRMLBSplineTransformNode* OutputTransform = nullptr; ///< owned by the scene
    bool OutputTransformCreated = false;
    int NumberOfMovingPoints = 0;
    int NumberOfFixedPoints = 0;
    lapnav::deformable::FfdResult Ffd; ///< grid in world RAS, fixed <- moving
  };

  /// Deforms the world points of `moving` (model, point cloud or markups)
  /// onto the world points of `fixed` (model or point cloud). Writes the grid
  /// into `output`, or into a new B-spline transform node when null. Fires
  /// vtkCommand::ProgressEvent (call data: double fraction). On refusal the
  /// output is untouched and ErrorMessage says why.
  FfdResult RegisterFfd(vtkMRMLNode* moving, vtkMRMLNode* fixed, vtkMRMLBSplineTransformNode* output,
    const lapnav::deformable::FfdOptions& options);
  FfdResult RegisterFfd(vtkMRMLNode* moving, vtkMRMLNode* fixed, vtkMRMLBSplineTransformNode* output);

protected:
  vtkSlicerDeformableRegistrationLogic();
  ~vtkSlicerDeformableRegistrationLogic() override;
  vtkSlicerDeformableRegistrationLogic(const vtkSlicerDeformableRegistrationLogic&) = delete;
  void operator=(const vtkSlicerDeformableRegistrationLogic&) = delete;

  vtkSmartPointer<vtkMRMLScene> Scene;
};

#endif
