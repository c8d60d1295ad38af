#include "vtkMRMLNodeRegistry.h"

#include "vtkMRMLDisplayNode.h"
#include "vtkMRMLLinearTransformNode.h"
#include "vtkMRMLScene.h"

#include <vtkNew.h>

// Helpers building the library in parallel add their classes here; headers
// not yet written are skipped until they exist.
#if __has_include("vtkMRMLModelNode.h")
#include "vtkMRMLModelNode.h"
#define LAPNAV_HAS_MODELS 1
#endif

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
