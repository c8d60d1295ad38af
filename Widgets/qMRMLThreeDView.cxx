#include "qMRMLThreeDView.h"

#include "qMRMLObservations.h"

#include "vtkMRMLDisplayNode.h"
#include "vtkMRMLMarkupsFiducialNode.h"
#include "vtkMRMLModelNode.h"
#include "vtkMRMLScene.h"
#include "vtkMRMLTransformableNode.h"

#include <QTimer>
#include <QVBoxLayout>
#include <QVTKOpenGLNativeWidget.h>

#include <vtkActor.h>
#include <vtkCamera.h>
#include <vtkCommand.h>
#include <vtkGeneralTransform.h>
#include <vtkGenericOpenGLRenderWindow.h>
#include <vtkGlyph3D.h>
#include <vtkNew.h>
#include <vtkPoints.h>
#include <vtkPolyData.h>
#include <vtkPolyDataMapper.h>
#include <vtkProperty.h>
#include <vtkRenderer.h>
#include <vtkSmartPointer.h>
#include <vtkSphereSource.h>
#include <vtkTransformPolyDataFilter.h>

#include <map>
#include <string>
#include <vector>

class qMRMLThreeDViewPrivate
{
public:
  explicit qMRMLThreeDViewPrivate(qMRMLThreeDView* q) : Q(q) {}

  qMRMLThreeDView* Q;
  QVTKOpenGLNativeWidget* Widget = nullptr;
  vtkNew<vtkGenericOpenGLRenderWindow> Window;
  vtkNew<vtkRenderer> Renderer;
  vtkSmartPointer<vtkMRMLScene> Scene;
  qMRMLObservations Observations{ &qMRMLThreeDViewPrivate::OnEvent, this };
  std::map<std::string, vtkSmartPointer<vtkActor>> Actors;
  QTimer* UpdateTimer = nullptr;
  bool FirstContent = true;

  void RequestUpdate()
  {
    // Coalesces bursts of events (a slider drag) into one render per event-loop turn.
    this->UpdateTimer->start();
  }

  static void OnEvent(vtkObject*, unsigned long, void* clientData, void*)
  {
    static_cast<qMRMLThreeDViewPrivate*>(clientData)->RequestUpdate();
  }

  vtkSmartPointer<vtkActor> ActorFor(vtkMRMLNode* node)
  {
    auto& actor = this->Actors[node->GetID()];
    if (!actor)
    {
      actor = vtkSmartPointer<vtkActor>::New();
      vtkNew<vtkPolyDataMapper> mapper;
      actor->SetMapper(mapper);
      this->Renderer->AddActor(actor);
    }
    return actor;
  }

  static vtkSmartPointer<vtkPolyData> InWorld(vtkMRMLTransformableNode* node, vtkPolyData* data)
  {
    vtkNew<vtkGeneralTransform> toWorld;
    node->GetParentTransformToWorld(toWorld);
    vtkNew<vtkTransformPolyDataFilter> filter;
    filter->SetInputData(data);
    filter->SetTransform(toWorld);
    filter->Update();
    vtkSmartPointer<vtkPolyData> result = filter->GetOutput();
    return result;
  }

  void ApplyDisplay(vtkActor* actor, vtkMRMLDisplayNode* display)
  {
    double color[3] = { 0.9, 0.75, 0.6 };
    double opacity = 1.0;
    bool visible = true;
    if (display)
    {
      display->GetColor(color);
      opacity = display->GetOpacity();
      visible = display->GetVisibility();
    }
    actor->GetProperty()->SetColor(color);
    actor->GetProperty()->SetOpacity(opacity);
    actor->SetVisibility(visible);
  }

  void Synchronise()
  {
    this->Observations.RemoveAll();
    std::map<std::string, vtkSmartPointer<vtkActor>> kept;
    if (this->Scene)
    {
      this->Observations.ObserveSceneContent(this->Scene);
      for (vtkMRMLNode* n : this->Scene->GetNodesByClass("vtkMRMLModelNode"))
      {
        auto* model = vtkMRMLModelNode::SafeDownCast(n);
        if (!model->GetPolyData() || model->GetNumberOfPoints() == 0)
        {
          continue;
        }
        this->Observations.Observe(model, vtkCommand::ModifiedEvent);
        this->Observations.Observe(model, vtkMRMLTransformableNode::TransformModifiedEvent);
        vtkMRMLDisplayNode* display = model->GetDisplayNode();
        if (display)
        {
          this->Observations.Observe(display, vtkCommand::ModifiedEvent);
        }
        vtkSmartPointer<vtkActor> actor = this->ActorFor(model);
        vtkPolyDataMapper::SafeDownCast(actor->GetMapper())->SetInputData(InWorld(model, model->GetPolyData()));
        this->ApplyDisplay(actor, display);
        // Point clouds (no cells) are drawn as points.
        actor->GetProperty()->SetPointSize(model->GetNumberOfCells() == 0 ? 3.0 : 1.0);
        actor->GetProperty()->SetRepresentation(model->GetNumberOfCells() == 0 ? VTK_POINTS : VTK_SURFACE);
        kept[model->GetID()] = actor;
      }
      for (vtkMRMLNode* n : this->Scene->GetNodesByClass("vtkMRMLMarkupsFiducialNode"))
      {
        auto* markups = vtkMRMLMarkupsFiducialNode::SafeDownCast(n);
        this->Observations.Observe(markups, vtkCommand::ModifiedEvent);
        this->Observations.Observe(markups, vtkMRMLTransformableNode::TransformModifiedEvent);
        vtkMRMLDisplayNode* display = markups->GetDisplayNode();
        if (display)
        {
          this->Observations.Observe(display, vtkCommand::ModifiedEvent);
        }
        vtkNew<vtkPoints> points;
        for (int i = 0; i < markups->GetNumberOfControlPoints(); ++i)
        {
          double world[3];
          if (markups->GetNthControlPointPositionWorld(i, world))
          {
            points->InsertNextPoint(world);
          }
        }
        if (points->GetNumberOfPoints() == 0)
        {
          continue;
        }
        vtkNew<vtkPolyData> centres;
        centres->SetPoints(points);
        vtkNew<vtkSphereSource> sphere;
        sphere->SetRadius(2.0);
        vtkNew<vtkGlyph3D> glyphs;
        glyphs->SetInputData(centres);
        glyphs->SetSourceConnection(sphere->GetOutputPort());
        glyphs->ScalingOff();
        glyphs->Update();
        vtkSmartPointer<vtkActor> actor = this->ActorFor(markups);
        vtkNew<vtkPolyData> copy;
        copy->DeepCopy(glyphs->GetOutput());
        vtkPolyDataMapper::SafeDownCast(actor->GetMapper())->SetInputData(copy);
        this->ApplyDisplay(actor, display);
        kept[markups->GetID()] = actor;
      }
    }
    for (auto& entry : this->Actors)
    {
      if (!kept.count(entry.first))
      {
        this->Renderer->RemoveActor(entry.second);
      }
    }
    this->Actors.swap(kept);
    if (this->FirstContent && !this->Actors.empty())
    {
      this->FirstContent = false;
      this->Renderer->ResetCamera();
    }
    this->Window->Render();
    emit this->Q->sceneRendered();
  }
};

qMRMLThreeDView::qMRMLThreeDView(QWidget* parent) : QWidget(parent), d(new qMRMLThreeDViewPrivate(this))
{
  auto* layout = new QVBoxLayout(this);
  layout->setContentsMargins(0, 0, 0, 0);
  d->Widget = new QVTKOpenGLNativeWidget(this);
  d->Widget->setRenderWindow(d->Window);
  d->Window->AddRenderer(d->Renderer);
  d->Renderer->SetBackground(0.75, 0.78, 0.9);
  d->Renderer->SetBackground2(0.2, 0.22, 0.35);
  d->Renderer->GradientBackgroundOn();
  layout->addWidget(d->Widget);
  d->UpdateTimer = new QTimer(this);
  d->UpdateTimer->setSingleShot(true);
  d->UpdateTimer->setInterval(0);
  connect(d->UpdateTimer, &QTimer::timeout, this, [this] { d->Synchronise(); });
  this->setMinimumSize(200, 200);
}

qMRMLThreeDView::~qMRMLThreeDView() = default;

vtkMRMLScene* qMRMLThreeDView::mrmlScene() const
{
  return d->Scene;
}

void qMRMLThreeDView::setMRMLScene(vtkMRMLScene* scene)
{
  d->Observations.RemoveAll();
  d->Scene = scene;
  d->FirstContent = true;
  d->Synchronise();
}

vtkRenderer* qMRMLThreeDView::renderer() const
{
  return d->Renderer;
}

vtkRenderWindow* qMRMLThreeDView::renderWindow() const
{
  return d->Window;
}

vtkCamera* qMRMLThreeDView::camera() const
{
  return d->Renderer->GetActiveCamera();
}

int qMRMLThreeDView::visibleActorCount() const
{
  int n = 0;
  for (const auto& entry : d->Actors)
  {
    n += entry.second->GetVisibility() ? 1 : 0;
  }
  return n;
}

bool qMRMLThreeDView::isUpdatePending() const
{
  return d->UpdateTimer->isActive();
}

void qMRMLThreeDView::resetCamera()
{
  d->Renderer->ResetCamera();
  d->Window->Render();
}

void qMRMLThreeDView::updateNow()
{
  d->UpdateTimer->stop();
  d->Synchronise();
}
