#include "vtkMRMLLabelMapVolumeNode.h"

#include <vtkDataArray.h>
#include <vtkImageData.h>
#include <vtkObjectFactory.h>
#include <vtkPointData.h>

vtkStandardNewMacro(vtkMRMLLabelMapVolumeNode);

vtkMRMLNode* vtkMRMLLabelMapVolumeNode::CreateNodeInstance()
{
  return vtkMRMLLabelMapVolumeNode::New();
}

vtkIdType vtkMRMLLabelMapVolumeNode::GetNumberOfVoxelsWithLabel(int label) const
{
  vtkDataArray* scalars = this->ImageData ? this->ImageData->GetPointData()->GetScalars() : nullptr;
  if (!scalars)
  {
    return 0;
  }
  vtkIdType count = 0;
  vtkIdType n = scalars->GetNumberOfTuples();
  for (vtkIdType i = 0; i < n; ++i)
  {
    count += scalars->GetTuple1(i) == label ? 1 : 0;
  }
  return count;
}

void vtkMRMLLabelMapVolumeNode::PrintSelf(ostream& os, vtkIndent indent)
{
  this->Superclass::PrintSelf(os, indent);
}
