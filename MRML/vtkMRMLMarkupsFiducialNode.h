// vtkMRMLMarkupsFiducialNode: a list of labelled points (Slicer's "point
// list", XML tag MarkupsFiducial, markups type "Fiducial"): anatomical
// landmarks, adhesive fiducials, virtual targets. Saved as `.mrk.json` by
// default, `.fcsv` on request (Slicer's Modules/Loadable/Markups).
#ifndef vtkMRMLMarkupsFiducialNode_h
#define vtkMRMLMarkupsFiducialNode_h

#include "vtkMRMLMarkupsNode.h"

class vtkMRMLMarkupsFiducialNode : public vtkMRMLMarkupsNode
{
public:
  static vtkMRMLMarkupsFiducialNode* New();
  vtkTypeMacro(vtkMRMLMarkupsFiducialNode, vtkMRMLMarkupsNode);
  void PrintSelf(ostream& os, vtkIndent indent) override;

  vtkMRMLNode* CreateNodeInstance() override;
  const char* GetNodeTagName() override { return "MarkupsFiducial"; }
  const char* GetMarkupType() const override { return "Fiducial"; }
  const char* GetDefaultNodeNamePrefix() const override { return "F"; }

protected:
  vtkMRMLMarkupsFiducialNode() = default;
  ~vtkMRMLMarkupsFiducialNode() override = default;
  vtkMRMLMarkupsFiducialNode(const vtkMRMLMarkupsFiducialNode&) = delete;
  void operator=(const vtkMRMLMarkupsFiducialNode&) = delete;
};

#endif
