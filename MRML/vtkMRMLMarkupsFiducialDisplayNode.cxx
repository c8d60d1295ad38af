#include "vtkMRMLMarkupsFiducialDisplayNode.h"

#include <vtkObjectFactory.h>

vtkStandardNewMacro(vtkMRMLMarkupsFiducialDisplayNode);

vtkMRMLNode* vtkMRMLMarkupsFiducialDisplayNode::CreateNodeInstance()
{
  return vtkMRMLMarkupsFiducialDisplayNode::New();
}

void vtkMRMLMarkupsFiducialDisplayNode::PrintSelf(ostream& os, vtkIndent indent)
{
  this->Superclass::PrintSelf(os, indent);
}
