#include "vtkMRMLMarkupsFiducialNode.h"

#include <vtkObjectFactory.h>

vtkStandardNewMacro(vtkMRMLMarkupsFiducialNode);

vtkMRMLNode* vtkMRMLMarkupsFiducialNode::CreateNodeInstance()
{
  return vtkMRMLMarkupsFiducialNode::New();
}

void vtkMRMLMarkupsFiducialNode::PrintSelf(ostream& os, vtkIndent indent)
{
  this->Superclass::PrintSelf(os, indent);
}
