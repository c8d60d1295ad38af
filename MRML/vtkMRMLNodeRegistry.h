// The list of node classes every scene knows. Adding a node class to LapNav's
// scene library means adding it here (see Documentation/DeveloperGuide.md).
#ifndef vtkMRMLNodeRegistry_h
#define vtkMRMLNodeRegistry_h

namespace vtkMRMLNodeRegistry
{
void RegisterDefaultNodeClasses();
}

#endif
