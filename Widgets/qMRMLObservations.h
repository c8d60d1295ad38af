// The VTK observations a widget holds, dropped together: widgets rebuild
// what they observe after every scene change, and a stale observer on a
// removed node would call back into a deleted widget.
#ifndef qMRMLObservations_h
#define qMRMLObservations_h

#include "vtkMRMLScene.h"

#include <vtkCallbackCommand.h>
#include <vtkNew.h>
#include <vtkObject.h>
#include <vtkSmartPointer.h>

#include <utility>
#include <vector>

class qMRMLObservations
{
public:
  /// `callback(clientData)` is called for every observed event.
  qMRMLObservations(void (*callback)(vtkObject*, unsigned long, void*, void*), void* clientData)
  {
    this->Command->SetCallback(callback);
    this->Command->SetClientData(clientData);
  }
  ~qMRMLObservations() { this->RemoveAll(); }
  qMRMLObservations(const qMRMLObservations&) = delete;
  qMRMLObservations& operator=(const qMRMLObservations&) = delete;

  void Observe(vtkObject* object, unsigned long event)
  {
    if (object)
    {
      this->Tags.emplace_back(object, object->AddObserver(event, this->Command));
    }
  }
  /// The events after which a scene's node list is different.
  void ObserveSceneContent(vtkMRMLScene* scene)
  {
    for (unsigned long event : { static_cast<unsigned long>(vtkMRMLScene::NodeAddedEvent),
           static_cast<unsigned long>(vtkMRMLScene::NodeRemovedEvent),
           static_cast<unsigned long>(vtkMRMLScene::EndImportEvent),
           static_cast<unsigned long>(vtkMRMLScene::EndCloseEvent) })
    {
      this->Observe(scene, event);
    }
  }
  void RemoveAll()
  {
    for (auto& tag : this->Tags)
    {
      tag.first->RemoveObserver(tag.second);
    }
    this->Tags.clear();
  }

private:
  vtkNew<vtkCallbackCommand> Command;
  std::vector<std::pair<vtkSmartPointer<vtkObject>, unsigned long>> Tags;
};

#endif
