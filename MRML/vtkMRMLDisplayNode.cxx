#include "vtkMRMLDisplayNode.h"

#include "vtkMRMLXMLHelpers.h"

#include <vtkObjectFactory.h>

#include <cstring>
#include <stdexcept>

vtkStandardNewMacro(vtkMRMLModelDisplayNode);
vtkStandardNewMacro(vtkMRMLMarkupsDisplayNode);
vtkStandardNewMacro(vtkMRMLScalarVolumeDisplayNode);
vtkStandardNewMacro(vtkMRMLSegmentationDisplayNode);

namespace
{
void ReadColor(const char* name, const char* value, double out[3])
{
  std::vector<double> c = mrmlxml::ParseDoubles(name, value, 3);
  for (int i = 0; i < 3; ++i)
  {
    if (c[static_cast<size_t>(i)] < 0 || c[static_cast<size_t>(i)] > 1)
    {
      throw std::runtime_error(std::string("attribute '") + name + "': colour components must lie in [0, 1]");
    }
    out[i] = c[static_cast<size_t>(i)];
  }
}
} // namespace

void vtkMRMLDisplayNode::ReadXMLAttributes(const char** atts)
{
  int wasModifying = this->StartModify();
  this->Superclass::ReadXMLAttributes(atts);
  for (const char** a = atts; a && a[0] && a[1]; a += 2)
  {
    const char* n = a[0];
    const char* v = a[1];
    if (!std::strcmp(n, "color"))
    {
      ReadColor(n, v, this->Color);
    }
    else if (!std::strcmp(n, "selectedColor"))
    {
      ReadColor(n, v, this->SelectedColor);
    }
    else if (!std::strcmp(n, "opacity"))
    {
      double o = mrmlxml::ParseDouble(n, v);
      if (o < 0 || o > 1)
      {
        throw std::runtime_error("attribute 'opacity': must lie in [0, 1]");
      }
      this->Opacity = o;
    }
    else if (!std::strcmp(n, "visibility"))
    {
      this->Visibility = mrmlxml::ParseBool(n, v);
    }
    else if (!std::strcmp(n, "visibility2D") || !std::strcmp(n, "sliceIntersectionVisibility"))
    {
      this->Visibility2D = mrmlxml::ParseBool(n, v);
    }
    else if (!std::strcmp(n, "lineWidth"))
    {
      this->LineWidth = mrmlxml::ParseDouble(n, v);
    }
  }
  this->Modified();
  this->EndModify(wasModifying);
}

void vtkMRMLDisplayNode::WriteXML(ostream& of, int indent)
{
  this->Superclass::WriteXML(of, indent);
  mrmlxml::WriteAttribute(of, indent, "color", mrmlxml::FormatDoubles(this->Color, 3));
  mrmlxml::WriteAttribute(of, indent, "selectedColor", mrmlxml::FormatDoubles(this->SelectedColor, 3));
  mrmlxml::WriteAttribute(of, indent, "opacity", mrmlxml::FormatDouble(this->Opacity));
  mrmlxml::WriteAttribute(of, indent, "visibility", mrmlxml::FormatBool(this->Visibility));
  mrmlxml::WriteAttribute(of, indent, "visibility2D", mrmlxml::FormatBool(this->Visibility2D));
  mrmlxml::WriteAttribute(of, indent, "lineWidth", mrmlxml::FormatDouble(this->LineWidth));
}

void vtkMRMLDisplayNode::Copy(vtkMRMLNode* node)
{
  int wasModifying = this->StartModify();
  this->Superclass::Copy(node);
  if (auto* other = vtkMRMLDisplayNode::SafeDownCast(node))
  {
    this->SetColor(other->Color);
    this->SetSelectedColor(other->SelectedColor);
    this->SetOpacity(other->Opacity);
    this->SetVisibility(other->Visibility);
    this->SetVisibility2D(other->Visibility2D);
    this->SetLineWidth(other->LineWidth);
  }
  this->EndModify(wasModifying);
}

void vtkMRMLDisplayNode::PrintSelf(ostream& os, vtkIndent indent)
{
  this->Superclass::PrintSelf(os, indent);
  os << indent << "Color: " << mrmlxml::FormatDoubles(this->Color, 3) << "\n";
  os << indent << "Opacity: " << this->Opacity << "\n";
  os << indent << "Visibility: " << this->Visibility << "\n";
}

vtkMRMLNode* vtkMRMLModelDisplayNode::CreateNodeInstance()
{
  return vtkMRMLModelDisplayNode::New();
}

vtkMRMLMarkupsDisplayNode::vtkMRMLMarkupsDisplayNode()
{
  // Slicer's default markups colours: unselected, and selected (orange-red).
  this->Color[0] = 0.4;
  this->Color[1] = 1.0;
  this->Color[2] = 1.0;
  this->SelectedColor[0] = 1.0;
  this->SelectedColor[1] = 0.5;
  this->SelectedColor[2] = 0.5;
}

vtkMRMLNode* vtkMRMLMarkupsDisplayNode::CreateNodeInstance()
{
  return vtkMRMLMarkupsDisplayNode::New();
}

void vtkMRMLMarkupsDisplayNode::ReadXMLAttributes(const char** atts)
{
  int wasModifying = this->StartModify();
  this->Superclass::ReadXMLAttributes(atts);
  for (const char** a = atts; a && a[0] && a[1]; a += 2)
  {
    if (!std::strcmp(a[0], "glyphScale"))
    {
      this->SetGlyphScale(mrmlxml::ParseDouble(a[0], a[1]));
    }
    else if (!std::strcmp(a[0], "textScale"))
    {
      this->SetTextScale(mrmlxml::ParseDouble(a[0], a[1]));
    }
  }
  this->EndModify(wasModifying);
}

void vtkMRMLMarkupsDisplayNode::WriteXML(ostream& of, int indent)
{
  this->Superclass::WriteXML(of, indent);
  mrmlxml::WriteAttribute(of, indent, "glyphScale", mrmlxml::FormatDouble(this->GlyphScale));
  mrmlxml::WriteAttribute(of, indent, "textScale", mrmlxml::FormatDouble(this->TextScale));
}

void vtkMRMLMarkupsDisplayNode::Copy(vtkMRMLNode* node)
{
  int wasModifying = this->StartModify();
  this->Superclass::Copy(node);
  if (auto* other = vtkMRMLMarkupsDisplayNode::SafeDownCast(node))
  {
    this->SetGlyphScale(other->GlyphScale);
    this->SetTextScale(other->TextScale);
  }
  this->EndModify(wasModifying);
}

vtkMRMLNode* vtkMRMLScalarVolumeDisplayNode::CreateNodeInstance()
{
  return vtkMRMLScalarVolumeDisplayNode::New();
}

void vtkMRMLScalarVolumeDisplayNode::ReadXMLAttributes(const char** atts)
{
  int wasModifying = this->StartModify();
  this->Superclass::ReadXMLAttributes(atts);
  for (const char** a = atts; a && a[0] && a[1]; a += 2)
  {
    if (!std::strcmp(a[0], "window"))
    {
      this->SetWindow(mrmlxml::ParseDouble(a[0], a[1]));
    }
    else if (!std::strcmp(a[0], "level"))
    {
      this->SetLevel(mrmlxml::ParseDouble(a[0], a[1]));
    }
  }
  this->EndModify(wasModifying);
}

void vtkMRMLScalarVolumeDisplayNode::WriteXML(ostream& of, int indent)
{
  this->Superclass::WriteXML(of, indent);
  mrmlxml::WriteAttribute(of, indent, "window", mrmlxml::FormatDouble(this->Window));
  mrmlxml::WriteAttribute(of, indent, "level", mrmlxml::FormatDouble(this->Level));
}

void vtkMRMLScalarVolumeDisplayNode::Copy(vtkMRMLNode* node)
{
  int wasModifying = this->StartModify();
  this->Superclass::Copy(node);
  if (auto* other = vtkMRMLScalarVolumeDisplayNode::SafeDownCast(node))
  {
    this->SetWindow(other->Window);
    this->SetLevel(other->Level);
  }
  this->EndModify(wasModifying);
}

vtkMRMLNode* vtkMRMLSegmentationDisplayNode::CreateNodeInstance()
{
  return vtkMRMLSegmentationDisplayNode::New();
}
