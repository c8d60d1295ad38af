#include "vtkMRMLScriptedModuleNode.h"

#include "vtkMRMLXMLHelpers.h"

#include <vtkObjectFactory.h>

#include <cstring>
#include <stdexcept>

vtkStandardNewMacro(vtkMRMLScriptedModuleNode);

namespace
{
// Slicer's escaping of a parameter name: the escape character first.
std::string EncodeName(const std::string& name)
{
  std::string out;
  for (char c : name)
  {
    if (c == '%')
    {
      out += "%25";
    }
    else if (c == ' ')
    {
      out += "%20";
    }
    else
    {
      out += c;
    }
  }
  return out;
}

std::string DecodeName(const std::string& name)
{
  // Slicer undoes %20 before %25, so "%2520" (a literal "%20") decodes the
  // same way it does there.
  std::string out = name;
  for (size_t p = out.find("%20"); p != std::string::npos; p = out.find("%20", p + 1))
  {
    out.replace(p, 3, " ");
  }
  for (size_t p = out.find("%25"); p != std::string::npos; p = out.find("%25", p + 1))
  {
    out.replace(p, 3, "%");
  }
  return out;
}
} // namespace

vtkMRMLScriptedModuleNode::vtkMRMLScriptedModuleNode()
{
  // As in Slicer: parameter nodes are module state, not something to edit.
  this->HideFromEditors = true;
}

vtkMRMLScriptedModuleNode::~vtkMRMLScriptedModuleNode()
{
  this->SetModuleName(nullptr);
}

vtkMRMLNode* vtkMRMLScriptedModuleNode::CreateNodeInstance()
{
  return vtkMRMLScriptedModuleNode::New();
}

void vtkMRMLScriptedModuleNode::SetParameter(const std::string& name, const std::string& value)
{
  auto it = this->Parameters.find(name);
  if (it != this->Parameters.end() && it->second == value)
  {
    return;
  }
  this->Parameters[name] = value;
  this->Modified();
}

const char* vtkMRMLScriptedModuleNode::GetParameter(const std::string& name) const
{
  auto it = this->Parameters.find(name);
  return it == this->Parameters.end() ? nullptr : it->second.c_str();
}

bool vtkMRMLScriptedModuleNode::HasParameter(const std::string& name) const
{
  return this->Parameters.count(name) > 0;
}

void vtkMRMLScriptedModuleNode::UnsetParameter(const std::string& name)
{
  if (this->Parameters.erase(name))
  {
    this->Modified();
  }
}

void vtkMRMLScriptedModuleNode::UnsetAllParameters()
{
  if (!this->Parameters.empty())
  {
    this->Parameters.clear();
    this->Modified();
  }
}

std::vector<std::string> vtkMRMLScriptedModuleNode::GetParameterNames() const
{
  std::vector<std::string> names;
  for (const auto& kv : this->Parameters)
  {
    names.push_back(kv.first);
  }
  return names;
}

void vtkMRMLScriptedModuleNode::ReadXMLAttributes(const char** atts)
{
  int wasModifying = this->StartModify();
  this->Superclass::ReadXMLAttributes(atts);
  std::map<std::string, std::string> parameters;
  for (const char** a = atts; a && a[0] && a[1]; a += 2)
  {
    if (!std::strcmp(a[0], "ModuleName") || !std::strcmp(a[0], "moduleName"))
    {
      this->SetModuleName(a[1]);
    }
    else if (!std::strncmp(a[0], "parameter", std::strlen("parameter")))
    {
      std::string item = a[1];
      size_t space = item.find(' ');
      if (space == std::string::npos)
      {
        throw std::runtime_error(std::string("attribute '") + a[0] + "': expected \"name value\" (value \"" +
          item.substr(0, 80) + "\")");
      }
      parameters[DecodeName(item.substr(0, space))] = item.substr(space + 1);
    }
  }
  if (parameters != this->Parameters)
  {
    this->Parameters = parameters;
    this->Modified();
  }
  this->EndModify(wasModifying);
}

void vtkMRMLScriptedModuleNode::WriteXML(ostream& of, int indent)
{
  this->Superclass::WriteXML(of, indent);
  if (this->ModuleName)
  {
    mrmlxml::WriteAttribute(of, indent, "ModuleName", this->ModuleName);
  }
  int i = 0;
  for (const auto& kv : this->Parameters)
  {
    std::string attribute = "parameter" + std::to_string(i++);
    mrmlxml::WriteAttribute(of, indent, attribute.c_str(), EncodeName(kv.first) + " " + kv.second);
  }
}

void vtkMRMLScriptedModuleNode::Copy(vtkMRMLNode* node)
{
  int wasModifying = this->StartModify();
  this->Superclass::Copy(node);
  if (auto* other = vtkMRMLScriptedModuleNode::SafeDownCast(node))
  {
    this->SetModuleName(other->ModuleName);
    if (this->Parameters != other->Parameters)
    {
      this->Parameters = other->Parameters;
      this->Modified();
    }
  }
  this->EndModify(wasModifying);
}

std::string vtkMRMLScriptedModuleNode::GetContentSummary()
{
  std::string s = this->ModuleName ? std::string(this->ModuleName) + ": " : std::string();
  return s + std::to_string(this->Parameters.size()) + (this->Parameters.size() == 1 ? " parameter" : " parameters");
}

void vtkMRMLScriptedModuleNode::PrintSelf(ostream& os, vtkIndent indent)
{
  this->Superclass::PrintSelf(os, indent);
  os << indent << "ModuleName: " << (this->ModuleName ? this->ModuleName : "(none)") << "\n";
  for (const auto& kv : this->Parameters)
  {
    os << indent << "Parameter " << kv.first << ": " << kv.second << "\n";
  }
}
