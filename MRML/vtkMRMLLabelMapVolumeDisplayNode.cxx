#include "vtkMRMLLabelMapVolumeDisplayNode.h"

#include <vtkObjectFactory.h>

vtkStandardNewMacro(vtkMRMLLabelMapVolumeDisplayNode);

vtkMRMLNode* vtkMRMLLabelMapVolumeDisplayNode::CreateNodeInstance()
{
  return vtkMRMLLabelMapVolumeDisplayNode::New();
}
