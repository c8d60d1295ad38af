#include "vtkMRMLNodeRegistry.h"

#include "vtkMRMLDisplayNode.h"
#include "vtkMRMLLinearTransformNode.h"
#include "vtkMRMLScene.h"

#include <vtkNew.h>


namespace
{
template <class T>
void Register()
{
  vtkNew<T> prototype;
  vtkMRMLScene::RegisterNodeClass(prototype);
}
} // namespace

void vtkMRMLNodeRegistry::RegisterDefaultNodeClasses()
{
  Register<vtkMRMLLinearTransformNode>();
  Register<vtkMRMLModelDisplayNode>();
  Register<vtkMRMLMarkupsDisplayNode>();
  Register<vtkMRMLScalarVolumeDisplayNode>();
  Register<vtkMRMLSegmentationDisplayNode>();
}
