#include "qMRMLDataTreeWidget.h"

#include "qMRMLObservations.h"

#include "vtkMRMLDisplayNode.h"
#include "vtkMRMLDisplayableNode.h"
#include "vtkMRMLScene.h"
#include "vtkMRMLTransformNode.h"

#include <QColorDialog>
#include <QDoubleSpinBox>
#include <QHeaderView>
#include <QSignalBlocker>
#include <QTimer>
#include <QTreeWidget>
#include <QVBoxLayout>

#include <vtkCommand.h>
#include <vtkNew.h>
#include <vtkSmartPointer.h>

#include <map>
#include <string>
#include <vector>

namespace
{
const int NodeIDRole = Qt::UserRole + 1;

QString TypeName(vtkMRMLNode* node)
{
  // Slicer's tag is the name users know ("Model", "LinearTransform").
  return QString::fromUtf8(node->GetNodeTagName());
}

QColor ToQColor(const double c[3])
{
  return QColor::fromRgbF(c[0], c[1], c[2]);
}
} // namespace

class qMRMLDataTreeWidgetPrivate
{
public:
  explicit qMRMLDataTreeWidgetPrivate(qMRMLDataTreeWidget* q) : Q(q) {}

  qMRMLDataTreeWidget* Q;
  QTreeWidget* Tree = nullptr;
  QTimer* UpdateTimer = nullptr;
  vtkSmartPointer<vtkMRMLScene> Scene;
  qMRMLObservations Observations{ &qMRMLDataTreeWidgetPrivate::OnEvent, this };
  std::map<std::string, QTreeWidgetItem*> Items;

  static void OnEvent(vtkObject*, unsigned long, void* clientData, void*)
  {
    static_cast<qMRMLDataTreeWidgetPrivate*>(clientData)->UpdateTimer->start();
  }

  static bool Listed(vtkMRMLNode* node)
  {
    return !node->GetHideFromEditors() &&
      (vtkMRMLDisplayableNode::SafeDownCast(node) || vtkMRMLTransformNode::SafeDownCast(node));
  }

  QTreeWidgetItem* ItemFor(vtkMRMLNode* node, std::map<std::string, QTreeWidgetItem*>& built)
  {
    auto found = built.find(node->GetID());
    if (found != built.end())
    {
      return found->second;
    }
    auto* item = new QTreeWidgetItem;
    item->setText(qMRMLDataTreeWidget::NameColumn, QString::fromUtf8(node->GetName() ? node->GetName() : ""));
    item->setData(qMRMLDataTreeWidget::NameColumn, NodeIDRole, QString::fromUtf8(node->GetID()));
    item->setToolTip(qMRMLDataTreeWidget::NameColumn, QString::fromUtf8(node->GetID()));
    item->setText(qMRMLDataTreeWidget::TypeColumn, TypeName(node));
    built[node->GetID()] = item;
    auto* transformable = vtkMRMLTransformableNode::SafeDownCast(node);
    vtkMRMLTransformNode* parent = transformable ? transformable->GetParentTransformNode() : nullptr;
    if (parent && Listed(parent))
    {
      this->ItemFor(parent, built)->addChild(item);
    }
    else
    {
      this->Tree->addTopLevelItem(item);
    }
    return item;
  }

  void DecorateDisplay(QTreeWidgetItem* item, vtkMRMLDisplayableNode* node)
  {
    vtkMRMLDisplayNode* display = node->GetDisplayNode();
    if (!display)
    {
      return;
    }
    item->setFlags(item->flags() | Qt::ItemIsUserCheckable);
    item->setCheckState(qMRMLDataTreeWidget::VisibleColumn, display->GetVisibility() ? Qt::Checked : Qt::Unchecked);
    double color[3];
    display->GetColor(color);
    item->setBackground(qMRMLDataTreeWidget::ColorColumn, ToQColor(color));
    item->setToolTip(qMRMLDataTreeWidget::ColorColumn, QObject::tr("Double-click to change the colour"));
    auto* opacity = new QDoubleSpinBox;
    opacity->setRange(0.0, 1.0);
    opacity->setSingleStep(0.1);
    opacity->setDecimals(2);
    opacity->setValue(display->GetOpacity());
    const std::string id = node->GetID();
    QObject::connect(opacity, QOverload<double>::of(&QDoubleSpinBox::valueChanged), this->Q, [this, id](double v) {
      if (vtkMRMLNode* n = this->Scene ? this->Scene->GetNodeByID(id) : nullptr)
      {
        this->Q->setNodeOpacity(n, v);
      }
    });
    this->Tree->setItemWidget(item, qMRMLDataTreeWidget::OpacityColumn, opacity);
  }

  void Rebuild()
  {
    const std::string current = this->Q->currentNode() ? this->Q->currentNode()->GetID() : std::string();
    this->Observations.RemoveAll();
    QSignalBlocker block(this->Tree);
    this->Tree->clear();
    std::map<std::string, QTreeWidgetItem*> built;
    if (this->Scene)
    {
      this->Observations.ObserveSceneContent(this->Scene);
      for (int i = 0; i < this->Scene->GetNumberOfNodes(); ++i)
      {
        vtkMRMLNode* node = this->Scene->GetNthNode(i);
        if (!Listed(node))
        {
          continue;
        }
        this->Observations.Observe(node, vtkCommand::ModifiedEvent);
        QTreeWidgetItem* item = this->ItemFor(node, built);
        if (auto* displayable = vtkMRMLDisplayableNode::SafeDownCast(node))
        {
          if (vtkMRMLDisplayNode* display = displayable->GetDisplayNode())
          {
            this->Observations.Observe(display, vtkCommand::ModifiedEvent);
          }
          this->DecorateDisplay(item, displayable);
        }
      }
    }
    this->Items.swap(built);
    this->Tree->expandAll();
    auto selected = this->Items.find(current);
    if (selected != this->Items.end())
    {
      this->Tree->setCurrentItem(selected->second);
    }
  }
};

qMRMLDataTreeWidget::qMRMLDataTreeWidget(QWidget* parent) : QWidget(parent), d(new qMRMLDataTreeWidgetPrivate(this))
{
  auto* layout = new QVBoxLayout(this);
  layout->setContentsMargins(0, 0, 0, 0);
  d->Tree = new QTreeWidget(this);
  d->Tree->setColumnCount(ColumnCount);
  d->Tree->setHeaderLabels({ tr("Node"), tr("Type"), tr("Visible"), tr("Colour"), tr("Opacity") });
  d->Tree->header()->setSectionResizeMode(NameColumn, QHeaderView::Stretch);
  d->Tree->header()->setSectionResizeMode(TypeColumn, QHeaderView::ResizeToContents);
  for (int column : { VisibleColumn, ColorColumn, OpacityColumn })
  {
    d->Tree->header()->setSectionResizeMode(column, QHeaderView::Fixed);
  }
  d->Tree->header()->resizeSection(VisibleColumn, 56);
  d->Tree->header()->resizeSection(ColorColumn, 56);
  d->Tree->header()->resizeSection(OpacityColumn, 70);
  d->Tree->header()->setStretchLastSection(false);
  layout->addWidget(d->Tree);
  d->UpdateTimer = new QTimer(this);
  d->UpdateTimer->setSingleShot(true);
  d->UpdateTimer->setInterval(0);
  connect(d->UpdateTimer, &QTimer::timeout, this, [this] { d->Rebuild(); });

  connect(d->Tree, &QTreeWidget::itemChanged, this, [this](QTreeWidgetItem* item, int column) {
    auto* node = vtkMRMLDisplayableNode::SafeDownCast(this->nodeForItem(item));
    if (column != VisibleColumn || !node || !node->GetDisplayNode())
    {
      return;
    }
    node->GetDisplayNode()->SetVisibility(item->checkState(VisibleColumn) == Qt::Checked);
  });
  connect(d->Tree, &QTreeWidget::itemDoubleClicked, this, [this](QTreeWidgetItem* item, int column) {
    auto* node = vtkMRMLDisplayableNode::SafeDownCast(this->nodeForItem(item));
    if (column != ColorColumn || !node || !node->GetDisplayNode())
    {
      return;
    }
    double c[3];
    node->GetDisplayNode()->GetColor(c);
    const QColor chosen = QColorDialog::getColor(ToQColor(c), this, tr("Colour of %1").arg(item->text(NameColumn)));
    if (chosen.isValid())
    {
      node->GetDisplayNode()->SetColor(chosen.redF(), chosen.greenF(), chosen.blueF());
    }
  });
  connect(d->Tree, &QTreeWidget::currentItemChanged, this,
    [this](QTreeWidgetItem* item, QTreeWidgetItem*) { emit this->currentNodeChanged(this->nodeForItem(item)); });
}

qMRMLDataTreeWidget::~qMRMLDataTreeWidget() = default;

vtkMRMLScene* qMRMLDataTreeWidget::mrmlScene() const
{
  return d->Scene;
}

QTreeWidget* qMRMLDataTreeWidget::treeWidget() const
{
  return d->Tree;
}

void qMRMLDataTreeWidget::setMRMLScene(vtkMRMLScene* scene)
{
  d->Observations.RemoveAll();
  d->Scene = scene;
  d->Rebuild();
}

void qMRMLDataTreeWidget::updateNow()
{
  d->UpdateTimer->stop();
  d->Rebuild();
}

QTreeWidgetItem* qMRMLDataTreeWidget::itemForNode(vtkMRMLNode* node) const
{
  if (!node)
  {
    return nullptr;
  }
  auto found = d->Items.find(node->GetID());
  return found == d->Items.end() ? nullptr : found->second;
}

vtkMRMLNode* qMRMLDataTreeWidget::nodeForItem(QTreeWidgetItem* item) const
{
  if (!item || !d->Scene)
  {
    return nullptr;
  }
  return d->Scene->GetNodeByID(item->data(NameColumn, NodeIDRole).toString().toStdString());
}

vtkMRMLNode* qMRMLDataTreeWidget::currentNode() const
{
  return this->nodeForItem(d->Tree->currentItem());
}

void qMRMLDataTreeWidget::setNodeOpacity(vtkMRMLNode* node, double opacity)
{
  auto* displayable = vtkMRMLDisplayableNode::SafeDownCast(node);
  if (displayable && displayable->GetDisplayNode())
  {
    displayable->GetDisplayNode()->SetOpacity(opacity);
  }
}
