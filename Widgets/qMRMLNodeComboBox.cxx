#include "qMRMLNodeComboBox.h"

#include "qMRMLObservations.h"

#include "vtkMRMLNode.h"
#include "vtkMRMLScene.h"

#include <QComboBox>
#include <QHBoxLayout>
#include <QSignalBlocker>

#include <vtkCommand.h>
#include <vtkNew.h>
#include <vtkSmartPointer.h>

#include <vector>

class qMRMLNodeComboBoxPrivate
{
public:
  explicit qMRMLNodeComboBoxPrivate(qMRMLNodeComboBox* q) : Q(q) {}

  qMRMLNodeComboBox* Q;
  QComboBox* Combo = nullptr;
  QStringList Types;
  bool NoneEnabled = false;
  vtkSmartPointer<vtkMRMLScene> Scene;
  qMRMLObservations SceneObservations{ &qMRMLNodeComboBoxPrivate::OnSceneEvent, this };
  qMRMLObservations NodeObservations{ &qMRMLNodeComboBoxPrivate::OnNodeModified, this };
  QString LastEmittedID = QStringLiteral("<unset>");

  bool Accepts(vtkMRMLNode* node) const
  {
    for (const QString& type : this->Types)
    {
      if (node->IsA(type.toStdString().c_str()))
      {
        return true;
      }
    }
    return false;
  }

  // Rebuilds the entries from the scene, keeping the selection when it still exists.
  void Rebuild(vtkMRMLNode* removing = nullptr)
  {
    const QString previous = this->Combo->currentData().toString();
    this->NodeObservations.RemoveAll();
    {
      QSignalBlocker block(this->Combo);
      this->Combo->clear();
      if (this->NoneEnabled)
      {
        this->Combo->addItem(QObject::tr("None"), QString());
      }
      if (this->Scene)
      {
        for (int i = 0; i < this->Scene->GetNumberOfNodes(); ++i)
        {
          vtkMRMLNode* node = this->Scene->GetNthNode(i);
          if (!node || node == removing || node->GetHideFromEditors() || !this->Accepts(node))
          {
            continue;
          }
          this->Combo->addItem(QString::fromUtf8(node->GetName() ? node->GetName() : node->GetID()),
            QString::fromUtf8(node->GetID()));
          this->NodeObservations.Observe(node, vtkCommand::ModifiedEvent);
        }
      }
      int index = this->Combo->findData(previous);
      if (index < 0)
      {
        index = this->Combo->count() > 0 ? 0 : -1;
      }
      this->Combo->setCurrentIndex(index);
    }
    this->EmitIfChanged();
  }

  void RenameEntries()
  {
    for (int i = 0; i < this->Combo->count(); ++i)
    {
      vtkMRMLNode* node = this->Q->nodeAt(i);
      if (node)
      {
        this->Combo->setItemText(i, QString::fromUtf8(node->GetName() ? node->GetName() : node->GetID()));
      }
    }
  }

  void EmitIfChanged()
  {
    const QString id = this->Combo->currentData().toString();
    if (id == this->LastEmittedID)
    {
      return;
    }
    this->LastEmittedID = id;
    emit this->Q->currentNodeChanged(this->Q->currentNode());
    emit this->Q->currentNodeIDChanged(id);
  }

  static void OnSceneEvent(vtkObject*, unsigned long event, void* clientData, void* callData)
  {
    auto* self = static_cast<qMRMLNodeComboBoxPrivate*>(clientData);
    if (event == vtkMRMLScene::NodeAddedEvent || event == vtkMRMLScene::EndImportEvent ||
      event == vtkMRMLScene::EndCloseEvent)
    {
      self->Rebuild();
    }
    else if (event == vtkMRMLScene::NodeAboutToBeRemovedEvent)
    {
      self->Rebuild(static_cast<vtkMRMLNode*>(callData));
    }
  }

  static void OnNodeModified(vtkObject*, unsigned long, void* clientData, void*)
  {
    static_cast<qMRMLNodeComboBoxPrivate*>(clientData)->RenameEntries();
  }
};

qMRMLNodeComboBox::qMRMLNodeComboBox(QWidget* parent) : QWidget(parent), d(new qMRMLNodeComboBoxPrivate(this))
{
  auto* layout = new QHBoxLayout(this);
  layout->setContentsMargins(0, 0, 0, 0);
  d->Combo = new QComboBox(this);
  d->Combo->setSizeAdjustPolicy(QComboBox::AdjustToMinimumContentsLengthWithIcon);
  layout->addWidget(d->Combo);
  connect(d->Combo, QOverload<int>::of(&QComboBox::currentIndexChanged), this, [this](int) { d->EmitIfChanged(); });
}

qMRMLNodeComboBox::~qMRMLNodeComboBox() = default;

void qMRMLNodeComboBox::setNodeTypes(const QStringList& classNames)
{
  d->Types = classNames;
  d->Rebuild();
}

QStringList qMRMLNodeComboBox::nodeTypes() const
{
  return d->Types;
}

void qMRMLNodeComboBox::setNoneEnabled(bool enabled)
{
  d->NoneEnabled = enabled;
  d->Rebuild();
}

bool qMRMLNodeComboBox::noneEnabled() const
{
  return d->NoneEnabled;
}

vtkMRMLScene* qMRMLNodeComboBox::mrmlScene() const
{
  return d->Scene;
}

void qMRMLNodeComboBox::setMRMLScene(vtkMRMLScene* scene)
{
  if (d->Scene == scene)
  {
    return;
  }
  d->SceneObservations.RemoveAll();
  d->Scene = scene;
  for (unsigned long event : { static_cast<unsigned long>(vtkMRMLScene::NodeAddedEvent),
         static_cast<unsigned long>(vtkMRMLScene::NodeAboutToBeRemovedEvent),
         static_cast<unsigned long>(vtkMRMLScene::EndImportEvent),
         static_cast<unsigned long>(vtkMRMLScene::EndCloseEvent) })
  {
    d->SceneObservations.Observe(scene, event);
  }
  d->Rebuild();
}

vtkMRMLNode* qMRMLNodeComboBox::nodeAt(int index) const
{
  if (!d->Scene || index < 0 || index >= d->Combo->count())
  {
    return nullptr;
  }
  const QString id = d->Combo->itemData(index).toString();
  return id.isEmpty() ? nullptr : d->Scene->GetNodeByID(id.toStdString());
}

vtkMRMLNode* qMRMLNodeComboBox::currentNode() const
{
  return this->nodeAt(d->Combo->currentIndex());
}

QString qMRMLNodeComboBox::currentNodeID() const
{
  return d->Combo->currentData().toString();
}

int qMRMLNodeComboBox::count() const
{
  return d->Combo->count();
}

void qMRMLNodeComboBox::setCurrentNode(vtkMRMLNode* node)
{
  this->setCurrentNodeID(node ? QString::fromUtf8(node->GetID()) : QString());
}

void qMRMLNodeComboBox::setCurrentNodeID(const QString& id)
{
  const int index = d->Combo->findData(id);
  if (index >= 0)
  {
    d->Combo->setCurrentIndex(index);
  }
}
