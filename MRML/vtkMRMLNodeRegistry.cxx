#include "vtkMRMLNodeRegistry.h"

#include "vtkMRMLBSplineTransformNode.h"
#include "vtkMRMLDisplayNode.h"
#include "vtkMRMLLabelMapVolumeDisplayNode.h"
#include "vtkMRMLLabelMapVolumeNode.h"
#include "vtkMRMLLinearTransformNode.h"
#include "vtkMRMLMarkupsFiducialDisplayNode.h"
#include "vtkMRMLMarkupsFiducialNode.h"
#include "vtkMRMLMarkupsFiducialStorageNode.h"
#include "vtkMRMLMarkupsJsonStorageNode.h"
#include "vtkMRMLModelNode.h"
#include "vtkMRMLModelStorageNode.h"
#include "vtkMRMLPointCloudNode.h"
#include "vtkMRMLPointCloudStorageNode.h"
#include "vtkMRMLScalarVolumeNode.h"
#include "vtkMRMLScene.h"
#include "vtkMRMLSegmentationNode.h"
#include "vtkMRMLSegmentationStorageNode.h"
#include "vtkMRMLScriptedModuleNode.h"
#include "vtkMRMLTableNode.h"
#include "vtkMRMLTableStorageNode.h"
#include "vtkMRMLTransformStorageNode.h"
#include "vtkMRMLVolumeArchetypeStorageNode.h"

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
  Register<vtkMRMLBSplineTransformNode>();
  Register<vtkMRMLTransformStorageNode>();
  Register<vtkMRMLModelDisplayNode>();
  Register<vtkMRMLModelNode>();
  Register<vtkMRMLModelStorageNode>();
  Register<vtkMRMLPointCloudNode>();
  Register<vtkMRMLPointCloudStorageNode>();
  Register<vtkMRMLMarkupsDisplayNode>();
  Register<vtkMRMLMarkupsFiducialNode>();
  Register<vtkMRMLMarkupsFiducialDisplayNode>();
  Register<vtkMRMLMarkupsJsonStorageNode>();
  Register<vtkMRMLMarkupsFiducialStorageNode>();
  Register<vtkMRMLTableNode>();
  Register<vtkMRMLTableStorageNode>();
  Register<vtkMRMLScriptedModuleNode>();
  Register<vtkMRMLScalarVolumeDisplayNode>();
  Register<vtkMRMLSegmentationDisplayNode>();
  Register<vtkMRMLScalarVolumeNode>();
  Register<vtkMRMLLabelMapVolumeNode>();
  Register<vtkMRMLLabelMapVolumeDisplayNode>();
  Register<vtkMRMLVolumeArchetypeStorageNode>();
  Register<vtkMRMLSegmentationNode>();
  Register<vtkMRMLSegmentationStorageNode>();
}
