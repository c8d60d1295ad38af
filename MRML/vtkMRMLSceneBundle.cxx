// Medical Reality Bundle (.mrb): a zip holding a scene folder, as Slicer writes it.
#include "vtkMRMLScene.h"

bool vtkMRMLScene::CommitBundle(const std::string& fileName)
{
  this->ErrorMessage = "'" + fileName + "': .mrb bundles are not supported yet";
  return false;
}

bool vtkMRMLScene::ConnectBundle(const std::string& fileName, bool)
{
  this->ErrorMessage = "'" + fileName + "': .mrb bundles are not supported yet";
  return false;
}
