// vtkMRMLDisplayNode: how a displayable node is drawn (colour, opacity,
// visibility), kept apart from the data as in Slicer. Subclasses only add
// their own tag name and, where they have them, extra properties.
#ifndef vtkMRMLDisplayNode_h
#define vtkMRMLDisplayNode_h

#include "vtkMRMLNode.h"

class vtkMRMLDisplayNode : public vtkMRMLNode
{
public:
  vtkTypeMacro(vtkMRMLDisplayNode, vtkMRMLNode);
  void PrintSelf(ostream& os, vtkIndent indent) override;

  void ReadXMLAttributes(const char** atts) override;
  void WriteXML(ostream& of, int indent) override;
  void Copy(vtkMRMLNode* node) override;

  vtkSetVector3Macro(Color, double);
  vtkGetVector3Macro(Color, double);
  vtkSetVector3Macro(SelectedColor, double);
  vtkGetVector3Macro(SelectedColor, double);
  vtkSetClampMacro(Opacity, double, 0.0, 1.0);
  vtkGetMacro(Opacity, double);
  vtkSetMacro(Visibility, bool);
  vtkGetMacro(Visibility, bool);
  vtkBooleanMacro(Visibility, bool);
  /// Contour/outline drawn in 2D views and overlays (Slicer's Visibility2D).
  vtkSetMacro(Visibility2D, bool);
  vtkGetMacro(Visibility2D, bool);
  vtkSetClampMacro(LineWidth, double, 0.0, 100.0);
  vtkGetMacro(LineWidth, double);

protected:
  vtkMRMLDisplayNode() = default;
  ~vtkMRMLDisplayNode() override = default;

  double Color[3] = { 0.5, 0.5, 0.5 };
  double SelectedColor[3] = { 1.0, 0.0, 0.0 };
  double Opacity = 1.0;
  bool Visibility = true;
  bool Visibility2D = false;
  double LineWidth = 1.0;
};

/// Display properties of models and point clouds.
class vtkMRMLModelDisplayNode : public vtkMRMLDisplayNode
{
public:
  static vtkMRMLModelDisplayNode* New();
  vtkTypeMacro(vtkMRMLModelDisplayNode, vtkMRMLDisplayNode);
  vtkMRMLNode* CreateNodeInstance() override;
  const char* GetNodeTagName() override { return "ModelDisplay"; }

protected:
  vtkMRMLModelDisplayNode() = default;
};

/// Display properties of markups (glyph scale besides colour and opacity).
class vtkMRMLMarkupsDisplayNode : public vtkMRMLDisplayNode
{
public:
  static vtkMRMLMarkupsDisplayNode* New();
  vtkTypeMacro(vtkMRMLMarkupsDisplayNode, vtkMRMLDisplayNode);
  vtkMRMLNode* CreateNodeInstance() override;
  const char* GetNodeTagName() override { return "MarkupsDisplay"; }
  void ReadXMLAttributes(const char** atts) override;
  void WriteXML(ostream& of, int indent) override;
  void Copy(vtkMRMLNode* node) override;

  vtkSetClampMacro(GlyphScale, double, 0.0, 1000.0);
  vtkGetMacro(GlyphScale, double);
  vtkSetMacro(TextScale, double);
  vtkGetMacro(TextScale, double);

protected:
  vtkMRMLMarkupsDisplayNode();
  double GlyphScale = 3.0;
  double TextScale = 3.0;
};

/// Window/level of a scalar volume.
class vtkMRMLScalarVolumeDisplayNode : public vtkMRMLDisplayNode
{
public:
  static vtkMRMLScalarVolumeDisplayNode* New();
  vtkTypeMacro(vtkMRMLScalarVolumeDisplayNode, vtkMRMLDisplayNode);
  vtkMRMLNode* CreateNodeInstance() override;
  const char* GetNodeTagName() override { return "VolumeDisplay"; }
  void ReadXMLAttributes(const char** atts) override;
  void WriteXML(ostream& of, int indent) override;
  void Copy(vtkMRMLNode* node) override;

  vtkSetMacro(Window, double);
  vtkGetMacro(Window, double);
  vtkSetMacro(Level, double);
  vtkGetMacro(Level, double);

protected:
  vtkMRMLScalarVolumeDisplayNode() = default;
  double Window = 400.0; // soft-tissue CT window
  double Level = 40.0;
};

/// Display of segmentations: per-segment colours live in the segmentation node.
class vtkMRMLSegmentationDisplayNode : public vtkMRMLDisplayNode
{
public:
  static vtkMRMLSegmentationDisplayNode* New();
  vtkTypeMacro(vtkMRMLSegmentationDisplayNode, vtkMRMLDisplayNode);
  vtkMRMLNode* CreateNodeInstance() override;
  const char* GetNodeTagName() override { return "SegmentationDisplay"; }

protected:
  vtkMRMLSegmentationDisplayNode() = default;
};

#endif
