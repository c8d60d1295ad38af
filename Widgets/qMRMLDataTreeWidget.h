// qMRMLDataTreeWidget: the data panel, after Slicer's Data module
// (qMRMLSubjectHierarchyTreeView, transform hierarchy view): every
// displayable and transform node under its parent transform, with
// visibility, colour and opacity editable in place. It observes the scene and
// the nodes and rebuilds itself once per event-loop turn after a change.
#ifndef qMRMLDataTreeWidget_h
#define qMRMLDataTreeWidget_h

#include <QWidget>

#include <memory>

class QTreeWidget;
class QTreeWidgetItem;
class vtkMRMLNode;
class vtkMRMLScene;
class qMRMLDataTreeWidgetPrivate;

class qMRMLDataTreeWidget : public QWidget
{
  Q_OBJECT
public:
  enum Column
  {
    NameColumn = 0,
    TypeColumn,
    VisibleColumn,
    ColorColumn,
    OpacityColumn,
    ColumnCount
  };

  explicit qMRMLDataTreeWidget(QWidget* parent = nullptr);
  ~qMRMLDataTreeWidget() override;

  vtkMRMLScene* mrmlScene() const;
  QTreeWidget* treeWidget() const;
  /// The item showing a node, or nullptr.
  QTreeWidgetItem* itemForNode(vtkMRMLNode* node) const;
  vtkMRMLNode* nodeForItem(QTreeWidgetItem* item) const;
  vtkMRMLNode* currentNode() const;

public slots:
  void setMRMLScene(vtkMRMLScene* scene);
  /// Rebuilds now instead of at the next event-loop turn.
  void updateNow();
  /// Sets the opacity of the node's display node (as the opacity box does).
  void setNodeOpacity(vtkMRMLNode* node, double opacity);

signals:
  void currentNodeChanged(vtkMRMLNode* node);

private:
  std::unique_ptr<qMRMLDataTreeWidgetPrivate> d;
  friend class qMRMLDataTreeWidgetPrivate;
};

#endif
