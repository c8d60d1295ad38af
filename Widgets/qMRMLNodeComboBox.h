// qMRMLNodeComboBox: picks a node of given classes from a scene, after
// Slicer's qMRMLNodeComboBox (Libs/MRML/Widgets). It follows the scene
// (NodeAdded/NodeRemoved) and node renames without polling.
#ifndef qMRMLNodeComboBox_h
#define qMRMLNodeComboBox_h

#include <QStringList>
#include <QWidget>

#include <memory>

class vtkMRMLNode;
class vtkMRMLScene;
class qMRMLNodeComboBoxPrivate;

class qMRMLNodeComboBox : public QWidget
{
  Q_OBJECT
public:
  explicit qMRMLNodeComboBox(QWidget* parent = nullptr);
  ~qMRMLNodeComboBox() override;

  /// Class names listed (derived classes included), e.g. {"vtkMRMLModelNode"}.
  void setNodeTypes(const QStringList& classNames);
  QStringList nodeTypes() const;
  /// Whether a "None" entry is offered (first in the list).
  void setNoneEnabled(bool enabled);
  bool noneEnabled() const;

  vtkMRMLScene* mrmlScene() const;
  vtkMRMLNode* currentNode() const;
  QString currentNodeID() const;
  /// Number of entries, "None" included.
  int count() const;
  /// The node of entry `index`, nullptr for "None".
  vtkMRMLNode* nodeAt(int index) const;

public slots:
  void setMRMLScene(vtkMRMLScene* scene);
  void setCurrentNode(vtkMRMLNode* node);
  void setCurrentNodeID(const QString& id);

signals:
  /// The selection changed (nullptr for "None" or an empty list).
  void currentNodeChanged(vtkMRMLNode* node);
  void currentNodeIDChanged(const QString& id);

private:
  std::unique_ptr<qMRMLNodeComboBoxPrivate> d;
  friend class qMRMLNodeComboBoxPrivate;
};

#endif
