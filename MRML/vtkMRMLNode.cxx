#include "vtkMRMLNode.h"

#include "vtkMRMLScene.h"
#include "vtkMRMLXMLHelpers.h"

#include <vtkCallbackCommand.h>
#include <vtkCommand.h>

#include <algorithm>
#include <cstring>
#include <sstream>
#include <stdexcept>

vtkMRMLNode::vtkMRMLNode()
{
  this->ReferenceCallback = vtkCallbackCommand::New();
  this->ReferenceCallback->SetClientData(this);
  this->ReferenceCallback->SetCallback(&vtkMRMLNode::ReferencedNodeCallback);
}

vtkMRMLNode::~vtkMRMLNode()
{
  for (auto& o : this->Observations)
  {
    if (o.Node)
    {
      o.Node->RemoveObserver(o.Tag);
    }
  }
  this->ReferenceCallback->Delete();
  this->SetName(nullptr);
  this->SetDescription(nullptr);
}

void vtkMRMLNode::SetID(const std::string& id)
{
  if (this->ID == id)
  {
    return;
  }
  std::string oldID = this->ID;
  this->ID = id;
  if (this->Scene)
  {
    this->Scene->NodeIDChanged(this, oldID);
  }
  this->InvokeEvent(IDChangedEvent);
}

void vtkMRMLNode::SetAttribute(const std::string& name, const std::string& value)
{
  auto it = this->Attributes.find(name);
  if (it != this->Attributes.end() && it->second == value)
  {
    return;
  }
  this->Attributes[name] = value;
  this->Modified();
}

void vtkMRMLNode::RemoveAttribute(const std::string& name)
{
  if (this->Attributes.erase(name))
  {
    this->Modified();
  }
}

const char* vtkMRMLNode::GetAttribute(const std::string& name) const
{
  auto it = this->Attributes.find(name);
  return it == this->Attributes.end() ? nullptr : it->second.c_str();
}

std::vector<std::string> vtkMRMLNode::GetAttributeNames() const
{
  std::vector<std::string> names;
  for (const auto& kv : this->Attributes)
  {
    names.push_back(kv.first);
  }
  return names;
}

void vtkMRMLNode::SetNodeReferenceID(const std::string& role, const std::string& id)
{
  std::vector<std::string> wanted;
  if (!id.empty())
  {
    wanted.push_back(id);
  }
  auto it = this->References.find(role);
  if (it == this->References.end() ? wanted.empty() : it->second == wanted)
  {
    return;
  }
  if (wanted.empty())
  {
    this->References.erase(role);
  }
  else
  {
    this->References[role] = wanted;
  }
  this->UpdateReferenceObservers();
  this->InvokeEvent(ReferenceModifiedEvent, const_cast<char*>(role.c_str()));
  this->Modified();
}

void vtkMRMLNode::AddNodeReferenceID(const std::string& role, const std::string& id)
{
  if (id.empty())
  {
    return;
  }
  this->References[role].push_back(id);
  this->UpdateReferenceObservers();
  this->InvokeEvent(ReferenceAddedEvent, const_cast<char*>(role.c_str()));
  this->Modified();
}

void vtkMRMLNode::RemoveNodeReferenceIDs(const std::string& role)
{
  if (this->References.erase(role))
  {
    this->UpdateReferenceObservers();
    this->InvokeEvent(ReferenceRemovedEvent, const_cast<char*>(role.c_str()));
    this->Modified();
  }
}

void vtkMRMLNode::RemoveNodeReferenceID(const std::string& role, const std::string& id)
{
  auto it = this->References.find(role);
  if (it == this->References.end())
  {
    return;
  }
  auto& ids = it->second;
  auto newEnd = std::remove(ids.begin(), ids.end(), id);
  if (newEnd == ids.end())
  {
    return;
  }
  ids.erase(newEnd, ids.end());
  if (ids.empty())
  {
    this->References.erase(it);
  }
  this->UpdateReferenceObservers();
  this->InvokeEvent(ReferenceRemovedEvent, const_cast<char*>(role.c_str()));
  this->Modified();
}

int vtkMRMLNode::GetNumberOfNodeReferences(const std::string& role) const
{
  auto it = this->References.find(role);
  return it == this->References.end() ? 0 : static_cast<int>(it->second.size());
}

const char* vtkMRMLNode::GetNodeReferenceID(const std::string& role, int n) const
{
  auto it = this->References.find(role);
  if (it == this->References.end() || n < 0 || n >= static_cast<int>(it->second.size()))
  {
    return nullptr;
  }
  return it->second[static_cast<size_t>(n)].c_str();
}

vtkMRMLNode* vtkMRMLNode::GetNodeReference(const std::string& role, int n) const
{
  const char* id = this->GetNodeReferenceID(role, n);
  if (!id || !this->Scene)
  {
    return nullptr;
  }
  return this->Scene->GetNodeByID(id);
}

std::vector<std::string> vtkMRMLNode::GetNodeReferenceRoles() const
{
  std::vector<std::string> roles;
  for (const auto& kv : this->References)
  {
    roles.push_back(kv.first);
  }
  return roles;
}

bool vtkMRMLNode::HasNodeReferenceTo(const std::string& id) const
{
  for (const auto& kv : this->References)
  {
    if (std::find(kv.second.begin(), kv.second.end(), id) != kv.second.end())
    {
      return true;
    }
  }
  return false;
}

void vtkMRMLNode::UpdateReferenceID(const std::string& oldID, const std::string& newID)
{
  bool changed = false;
  for (auto& kv : this->References)
  {
    for (auto& id : kv.second)
    {
      if (id == oldID)
      {
        id = newID;
        changed = true;
      }
    }
  }
  if (changed)
  {
    this->UpdateReferenceObservers();
    this->Modified();
  }
}

void vtkMRMLNode::SetScene(vtkMRMLScene* scene)
{
  if (this->Scene == scene)
  {
    return;
  }
  this->Scene = scene;
  this->UpdateReferenceObservers();
}

void vtkMRMLNode::UpdateScene(vtkMRMLScene* scene)
{
  this->SetScene(scene);
  this->UpdateReferenceObservers();
}

void vtkMRMLNode::OnNodeReferenceRemoved(const std::string& role, const std::string& id)
{
  this->RemoveNodeReferenceID(role, id);
}

void vtkMRMLNode::ObserveReferenceRole(const std::string& role, unsigned long eventToInvoke)
{
  this->ObservedRoles[role] = eventToInvoke;
  this->UpdateReferenceObservers();
}

void vtkMRMLNode::UpdateReferenceObservers()
{
  for (auto& o : this->Observations)
  {
    if (o.Node)
    {
      o.Node->RemoveObserver(o.Tag);
    }
  }
  this->Observations.clear();
  if (!this->Scene)
  {
    return;
  }
  for (const auto& roleEvent : this->ObservedRoles)
  {
    int n = this->GetNumberOfNodeReferences(roleEvent.first);
    for (int i = 0; i < n; ++i)
    {
      vtkMRMLNode* node = this->GetNodeReference(roleEvent.first, i);
      if (!node || node == this)
      {
        continue;
      }
      // Also follow the forwarded event itself, so that a change high in a
      // hierarchy reaches every level below it.
      unsigned long tag = node->AddObserver(vtkCommand::ModifiedEvent, this->ReferenceCallback);
      this->Observations.push_back(Observation{ roleEvent.first, node, tag });
      tag = node->AddObserver(roleEvent.second, this->ReferenceCallback);
      this->Observations.push_back(Observation{ roleEvent.first, node, tag });
    }
  }
}

void vtkMRMLNode::ReferencedNodeCallback(vtkObject* caller, unsigned long, void* clientData, void*)
{
  auto* self = static_cast<vtkMRMLNode*>(clientData);
  auto* node = vtkMRMLNode::SafeDownCast(caller);
  for (const auto& o : self->Observations)
  {
    if (o.Node == node)
    {
      self->OnReferencedNodeModified(o.Role, node);
      return;
    }
  }
}

void vtkMRMLNode::OnReferencedNodeModified(const std::string& role, vtkMRMLNode* node)
{
  auto it = this->ObservedRoles.find(role);
  unsigned long event = it == this->ObservedRoles.end() ? static_cast<unsigned long>(ReferencedNodeModifiedEvent) : it->second;
  this->InvokeEvent(event, node);
}

int vtkMRMLNode::StartModify()
{
  int previous = this->DisableModified;
  ++this->DisableModified;
  return previous;
}

void vtkMRMLNode::EndModify(int previousState)
{
  this->DisableModified = previousState;
  if (this->DisableModified == 0 && this->ModifiedWhileDisabled)
  {
    this->ModifiedWhileDisabled = false;
    this->Modified();
  }
}

void vtkMRMLNode::Modified()
{
  if (this->DisableModified > 0)
  {
    this->ModifiedWhileDisabled = true;
    // Keep the modification time right even while events are held.
    this->MTime.Modified();
    return;
  }
  this->Superclass::Modified();
}

void vtkMRMLNode::ReadXMLAttributes(const char** atts)
{
  int wasModifying = this->StartModify();
  for (const char** a = atts; a && a[0] && a[1]; a += 2)
  {
    const char* name = a[0];
    const char* value = a[1];
    if (!std::strcmp(name, "id"))
    {
      this->ID = value;
    }
    else if (!std::strcmp(name, "name"))
    {
      this->SetName(value);
    }
    else if (!std::strcmp(name, "description"))
    {
      this->SetDescription(value);
    }
    else if (!std::strcmp(name, "hideFromEditors"))
    {
      this->SetHideFromEditors(mrmlxml::ParseBool(name, value));
    }
    else if (!std::strcmp(name, "selectable"))
    {
      this->SetSelectable(mrmlxml::ParseBool(name, value));
    }
    else if (!std::strcmp(name, "attributes"))
    {
      // key:value;key:value;
      std::stringstream ss(value);
      std::string item;
      while (std::getline(ss, item, ';'))
      {
        if (item.empty())
        {
          continue;
        }
        size_t colon = item.find(':');
        if (colon == std::string::npos)
        {
          throw std::runtime_error(std::string("attribute 'attributes': item \"") + item + "\" has no ':'");
        }
        this->Attributes[mrmlxml::UnescapeListItem(item.substr(0, colon))] =
          mrmlxml::UnescapeListItem(item.substr(colon + 1));
      }
    }
    else if (!std::strcmp(name, "references"))
    {
      // role:id1 id2;role:id3;   (Slicer's syntax)
      this->References.clear();
      std::stringstream ss(value);
      std::string item;
      while (std::getline(ss, item, ';'))
      {
        if (item.empty())
        {
          continue;
        }
        size_t colon = item.find(':');
        if (colon == std::string::npos || colon == 0)
        {
          throw std::runtime_error(std::string("attribute 'references': item \"") + item + "\" is not role:ID");
        }
        std::string role = item.substr(0, colon);
        std::stringstream ids(item.substr(colon + 1));
        std::string id;
        while (ids >> id)
        {
          this->References[role].push_back(id);
        }
      }
    }
    else if (!std::strcmp(name, "transformNodeRef") || !std::strcmp(name, "storageNodeRef") ||
      !std::strcmp(name, "displayNodeRef"))
    {
      // Older Slicer scenes name these references on their own.
      std::string role = std::string(name).substr(0, std::strlen(name) - std::strlen("NodeRef"));
      if (this->References.find(role) == this->References.end())
      {
        std::stringstream ids(value);
        std::string id;
        while (ids >> id)
        {
          this->References[role].push_back(id);
        }
      }
    }
  }
  this->EndModify(wasModifying);
}

void vtkMRMLNode::WriteXML(ostream& of, int indent)
{
  mrmlxml::WriteAttribute(of, indent, "id", this->ID);
  mrmlxml::WriteAttribute(of, indent, "name", this->Name ? this->Name : "");
  if (this->Description && *this->Description)
  {
    mrmlxml::WriteAttribute(of, indent, "description", this->Description);
  }
  mrmlxml::WriteAttribute(of, indent, "hideFromEditors", mrmlxml::FormatBool(this->HideFromEditors));
  mrmlxml::WriteAttribute(of, indent, "selectable", mrmlxml::FormatBool(this->Selectable));
  if (!this->Attributes.empty())
  {
    std::string a;
    for (const auto& kv : this->Attributes)
    {
      a += mrmlxml::EscapeListItem(kv.first) + ":" + mrmlxml::EscapeListItem(kv.second) + ";";
    }
    mrmlxml::WriteAttribute(of, indent, "attributes", a);
  }
  if (!this->References.empty())
  {
    std::string r;
    for (const auto& kv : this->References)
    {
      r += kv.first + ":";
      for (size_t i = 0; i < kv.second.size(); ++i)
      {
        r += (i ? " " : "") + kv.second[i];
      }
      r += ";";
    }
    mrmlxml::WriteAttribute(of, indent, "references", r);
  }
}

void vtkMRMLNode::Copy(vtkMRMLNode* node)
{
  if (!node)
  {
    return;
  }
  int wasModifying = this->StartModify();
  this->SetName(node->GetName());
  this->SetDescription(node->GetDescription());
  this->HideFromEditors = node->HideFromEditors;
  this->Selectable = node->Selectable;
  this->Attributes = node->Attributes;
  this->References = node->References;
  this->UpdateReferenceObservers();
  this->Modified();
  this->EndModify(wasModifying);
}

void vtkMRMLNode::PrintSelf(ostream& os, vtkIndent indent)
{
  this->Superclass::PrintSelf(os, indent);
  os << indent << "ID: " << this->ID << "\n";
  os << indent << "Name: " << (this->Name ? this->Name : "(none)") << "\n";
  os << indent << "Description: " << (this->Description ? this->Description : "(none)") << "\n";
  os << indent << "HideFromEditors: " << this->HideFromEditors << "\n";
  for (const auto& kv : this->Attributes)
  {
    os << indent << "Attribute " << kv.first << ": " << kv.second << "\n";
  }
  for (const auto& kv : this->References)
  {
    os << indent << "Reference " << kv.first << ":";
    for (const auto& id : kv.second)
    {
      os << " " << id;
    }
    os << "\n";
  }
}
