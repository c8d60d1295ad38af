// vtkMRMLScriptedModuleNode: a parameter node holding a module's state as
// named strings, after 3D Slicer's Libs/MRML/Core/vtkMRMLScriptedModuleNode.
// It lives in the scene file only (no storage node), written as Slicer writes
// it: `ModuleName="..."` and one `parameterN="name value"` attribute per
// parameter, the name's '%' and ' ' escaped as %25 and %20 (the first space
// separates name and value, so the value is written as is).
#ifndef vtkMRMLScriptedModuleNode_h
#define vtkMRMLScriptedModuleNode_h

#include "vtkMRMLNode.h"

#include <map>
#include <string>
#include <vector>

class vtkMRMLScriptedModuleNode : public vtkMRMLNode
{
public:
  static vtkMRMLScriptedModuleNode* New();
  vtkTypeMacro(vtkMRMLScriptedModuleNode, vtkMRMLNode);
  void PrintSelf(ostream& os, vtkIndent indent) override;

  vtkMRMLNode* CreateNodeInstance() override;
  const char* GetNodeTagName() override { return "ScriptedModule"; }
  void ReadXMLAttributes(const char** atts) override;
  void WriteXML(ostream& of, int indent) override;
  void Copy(vtkMRMLNode* node) override;
  /// "TwoStepRegistration: 5 parameters".
  std::string GetContentSummary() override;

  vtkGetStringMacro(ModuleName);
  vtkSetStringMacro(ModuleName);

  /// Fires ModifiedEvent when the value changes (or the parameter is new).
  void SetParameter(const std::string& name, const std::string& value);
  /// nullptr when the parameter is not set.
  const char* GetParameter(const std::string& name) const;
  bool HasParameter(const std::string& name) const;
  void UnsetParameter(const std::string& name);
  void UnsetAllParameters();
  /// Sorted by name.
  std::vector<std::string> GetParameterNames() const;
  int GetParameterCount() const { return static_cast<int>(this->Parameters.size()); }

protected:
  vtkMRMLScriptedModuleNode();
  ~vtkMRMLScriptedModuleNode() override;
  vtkMRMLScriptedModuleNode(const vtkMRMLScriptedModuleNode&) = delete;
  void operator=(const vtkMRMLScriptedModuleNode&) = delete;

  char* ModuleName = nullptr;
  std::map<std::string, std::string> Parameters;
};

#endif
