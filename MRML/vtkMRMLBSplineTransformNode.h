// vtkMRMLBSplineTransformNode: a non-linear transform node holding a uniform
// cubic B-spline displacement grid as itk::BSplineTransform<double,3,3>
// defines it (see vtkLapNavBSplineTransform), after Slicer's node of the same
// name and tag. The grid is in RAS. It is either this node's transform to
// parent, or its transform from parent: ITK registration gives resampling
// (from parent) grids, and Slicer keeps whichever direction was computed and
// inverts the other on demand (Slicer vtkMRMLTransformNode,
// "SetAndObserveTransformFromParent"). The inverse is iterative (Newton).
// The grid lives in the storage file (vtkMRMLTransformStorageNode, ".h5"),
// never in the scene XML, as in Slicer.
#ifndef vtkMRMLBSplineTransformNode_h
#define vtkMRMLBSplineTransformNode_h

#include "vtkMRMLTransformNode.h"

#include <vtkNew.h>

#include <vector>

class vtkLapNavBSplineTransform;

class vtkMRMLBSplineTransformNode : public vtkMRMLTransformNode
{
public:
  static vtkMRMLBSplineTransformNode* New();
  vtkTypeMacro(vtkMRMLBSplineTransformNode, vtkMRMLTransformNode);
  void PrintSelf(ostream& os, vtkIndent indent) override;

  vtkMRMLNode* CreateNodeInstance() override;
  const char* GetNodeTagName() override { return "BSplineTransform"; }
  void ReadXMLAttributes(const char** atts) override;
  void WriteXML(ostream& of, int indent) override;
  void Copy(vtkMRMLNode* node) override;
  std::string GetContentSummary() override;

  bool IsLinear() const override { return false; }
  /// The grid itself, or its inverse when the grid is the from-parent transform.
  vtkAbstractTransform* GetTransformToParent() override;
  vtkAbstractTransform* GetTransformFromParent() override;

  /// Sets the grid geometry (RAS) and zeroes every displacement. Throws
  /// std::invalid_argument naming the problem (vtkLapNavBSplineTransform::CheckGrid).
  void SetGrid(const double origin[3], const double spacing[3], const double direction[3][3], const int size[3]);
  void GetGridOrigin(double origin[3]) const;
  void GetGridSpacing(double spacing[3]) const;
  void GetGridDirection(double direction[3][3]) const;
  void GetGridSize(int size[3]) const;
  long long GetNumberOfControlPoints() const;

  /// 3 * number of control points displacements (mm, RAS) in ITK's parameter
  /// order: all x, then all y, then all z, control points with i fastest.
  const std::vector<double>& GetCoefficients() const;
  /// Throws std::invalid_argument on a wrong count or a non-finite value.
  void SetCoefficients(const std::vector<double>& coefficients);
  /// Throws std::invalid_argument outside the grid or for a non-finite value.
  void SetDisplacementAt(int i, int j, int k, double dx, double dy, double dz);
  /// False when (i, j, k) is outside the grid.
  bool GetDisplacementAt(int i, int j, int k, double d[3]) const;

  /// Whether the grid maps parent points to this node's children (the
  /// resampling sense of ITK files) rather than children to parent (default).
  bool GetGridIsTransformFromParent() const { return this->GridIsTransformFromParent; }
  void SetGridIsTransformFromParent(bool fromParent);

  /// Replaces grid, displacements and sense by a copy of `grid` (its own
  /// inverse flag is ignored) with a single ModifiedEvent.
  void SetGridTransform(vtkLapNavBSplineTransform* grid, bool isTransformFromParent);
  /// The grid's own transform; read it, change it only through this node.
  vtkLapNavBSplineTransform* GetGridTransform() const { return this->Grid; }

  /// Hardening: a displacement grid has no linear part, so a linear transform
  /// above it cannot be folded in exactly unless it is the identity. Any
  /// other transform is refused (vtkErrorMacro) and the node is unchanged.
  bool CanApplyNonLinearTransforms() const override { return false; }
  bool ApplyTransform(vtkAbstractTransform* transform) override;

  std::string GetDefaultStorageNodeClassName() const override { return "vtkMRMLTransformStorageNode"; }
  bool HasDataToStore() const override;

protected:
  vtkMRMLBSplineTransformNode();
  ~vtkMRMLBSplineTransformNode() override = default;

  /// Whether `transform` is the identity, exactly enough to be dropped: a
  /// linear transform (or a concatenation of them) within 1e-12.
  static bool IsIdentityLinear(vtkAbstractTransform* transform, std::string& why);

  vtkNew<vtkLapNavBSplineTransform> Grid;
  bool GridIsTransformFromParent = false;
};

#endif
