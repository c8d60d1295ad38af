#include "ReportPictures.h"

#include "OffScreenPicture.h"

#include <vtkActor.h>
#include <vtkAxis.h>
#include <vtkCamera.h>
#include <vtkChartLegend.h>
#include <vtkChartXY.h>
#include <vtkContextScene.h>
#include <vtkContextActor.h>
#include <vtkDoubleArray.h>
#include <vtkGlyph3D.h>
#include <vtkNew.h>
#include <vtkPlot.h>
#include <vtkPoints.h>
#include <vtkPolyData.h>
#include <vtkPolyDataMapper.h>
#include <vtkProperty.h>
#include <vtkRenderWindow.h>
#include <vtkRenderer.h>
#include <vtkSphereSource.h>
#include <vtkStringArray.h>
#include <vtkTable.h>
#include <vtkTextActor.h>
#include <vtkTextProperty.h>

#include <stdexcept>

namespace lapnav::simulation
{
namespace
{
void RequireDisplay()
{
  std::string why;
  if (!pictures::OffScreenRenderingAvailable(&why))
  {
    throw std::runtime_error("cannot render pictures: " + why);
  }
}

// A chart in an off-screen context view; the table holds x and the series.
void WriteChart(const std::string& path, const std::string& title, const std::string& xLabel,
  const std::string& yLabel, const std::vector<PlotSeries>& series, bool bars, const std::vector<std::string>& ticks,
  int width, int height)
{
  RequireDisplay();
  size_t n = 0;
  for (const PlotSeries& s : series)
  {
    n = std::max(n, s.Values.size());
  }
  vtkNew<vtkTable> table;
  vtkNew<vtkDoubleArray> x;
  x->SetName("x");
  table->AddColumn(x);
  for (const PlotSeries& s : series)
  {
    vtkNew<vtkDoubleArray> column;
    column->SetName(s.Name.c_str());
    table->AddColumn(column);
  }
  table->SetNumberOfRows(static_cast<vtkIdType>(n));
  for (size_t r = 0; r < n; ++r)
  {
    table->SetValue(r, 0, static_cast<double>(r + 1));
    for (size_t c = 0; c < series.size(); ++c)
    {
      table->SetValue(r, c + 1, r < series[c].Values.size() ? series[c].Values[r] : 0.0);
    }
  }
  // A context actor in our own off-screen window: a vtkContextView would
  // bring an X interactor, which the pictures never need.
  vtkSmartPointer<vtkRenderWindow> window = pictures::NewOffScreenWindow(width, height);
  vtkRenderer* renderer = pictures::FirstRenderer(window);
  renderer->SetBackground(1.0, 1.0, 1.0);
  vtkNew<vtkContextActor> actor;
  vtkNew<vtkChartXY> chart;
  actor->GetScene()->AddItem(chart);
  renderer->AddActor(actor);
  chart->SetTitle(title);
  chart->GetTitleProperties()->SetFontSize(18);
  chart->SetShowLegend(true);
  chart->GetLegend()->SetHorizontalAlignment(vtkChartLegend::RIGHT);
  chart->GetLegend()->SetVerticalAlignment(vtkChartLegend::TOP);
  chart->GetAxis(vtkAxis::BOTTOM)->SetTitle(xLabel);
  chart->GetAxis(vtkAxis::LEFT)->SetTitle(yLabel);
  for (size_t c = 0; c < series.size(); ++c)
  {
    vtkPlot* plot = chart->AddPlot(bars ? vtkChart::BAR : vtkChart::LINE);
    plot->SetInputData(table, 0, static_cast<vtkIdType>(c + 1));
    plot->SetColor(series[c].Colour[0], series[c].Colour[1], series[c].Colour[2], 255);
    plot->SetWidth(2.0);
  }
  vtkAxis* bottom = chart->GetAxis(vtkAxis::BOTTOM);
  vtkNew<vtkDoubleArray> positions;
  vtkNew<vtkStringArray> labels;
  for (size_t r = 0; r < n; ++r)
  {
    positions->InsertNextValue(static_cast<double>(r + 1));
    labels->InsertNextValue(r < ticks.size() ? ticks[r] : std::to_string(r + 1));
  }
  bottom->SetCustomTickPositions(positions, labels);
  bottom->SetBehavior(vtkAxis::FIXED);
  bottom->SetRange(0.4, static_cast<double>(n) + 0.6);
  vtkAxis* left = chart->GetAxis(vtkAxis::LEFT);
  double top = 0.0;
  double lowest = 0.0;
  for (const PlotSeries& s : series)
  {
    for (double v : s.Values)
    {
      top = std::max(top, v);
      lowest = std::min(lowest, v);
    }
  }
  left->SetBehavior(vtkAxis::FIXED);
  left->SetRange(lowest < 0.0 ? 1.15 * lowest : 0.0, top > 0.0 ? 1.15 * top : 1.0);
  pictures::WritePng(window, path);
}
} // namespace

void WriteLinePlot(const std::string& path, const std::string& title, const std::string& xLabel,
  const std::string& yLabel, const std::vector<PlotSeries>& series, int width, int height)
{
  WriteChart(path, title, xLabel, yLabel, series, false, {}, width, height);
}

void WriteBarPlot(const std::string& path, const std::string& title, const std::string& xLabel,
  const std::string& yLabel, const std::vector<std::string>& categories, const std::vector<PlotSeries>& series,
  int width, int height)
{
  WriteChart(path, title, xLabel, yLabel, series, true, categories, width, height);
}

void WriteScenePicture(const std::string& path, vtkPolyData* model, const std::vector<SceneMarkers>& markers,
  const std::string& caption, int width, int height)
{
  RequireDisplay();
  vtkSmartPointer<vtkRenderWindow> window = pictures::NewOffScreenWindow(width, height);
  vtkRenderer* renderer = pictures::FirstRenderer(window);
  vtkNew<vtkPolyDataMapper> modelMapper;
  modelMapper->SetInputData(model);
  vtkNew<vtkActor> modelActor;
  modelActor->SetMapper(modelMapper);
  modelActor->GetProperty()->SetColor(0.85, 0.45, 0.35);
  modelActor->GetProperty()->SetOpacity(0.45);
  // Only the near side: unsorted translucent back faces would show as dark patches
  // (and depth peeling draws nothing under Xvfb's Mesa).
  modelActor->GetProperty()->BackfaceCullingOn();
  renderer->AddActor(modelActor);
  for (const SceneMarkers& m : markers)
  {
    vtkNew<vtkPoints> points;
    for (const Eigen::Vector3d& p : m.Points)
    {
      points->InsertNextPoint(p.x(), p.y(), p.z());
    }
    vtkNew<vtkPolyData> centres;
    centres->SetPoints(points);
    vtkNew<vtkSphereSource> sphere;
    sphere->SetRadius(m.Radius);
    sphere->SetThetaResolution(16);
    sphere->SetPhiResolution(12);
    vtkNew<vtkGlyph3D> glyphs;
    glyphs->SetInputData(centres);
    glyphs->SetSourceConnection(sphere->GetOutputPort());
    glyphs->SetScaleModeToDataScalingOff();
    vtkNew<vtkPolyDataMapper> mapper;
    mapper->SetInputConnection(glyphs->GetOutputPort());
    vtkNew<vtkActor> actor;
    actor->SetMapper(mapper);
    actor->GetProperty()->SetColor(m.Colour[0], m.Colour[1], m.Colour[2]);
    renderer->AddActor(actor);
  }
  vtkNew<vtkTextActor> text;
  text->SetInput(caption.c_str());
  text->GetTextProperty()->SetFontSize(16);
  text->GetTextProperty()->SetColor(0.1, 0.1, 0.1);
  text->SetDisplayPosition(10, 10);
  renderer->AddViewProp(text);
  renderer->ResetCamera();
  renderer->GetActiveCamera()->Elevation(25.0);
  renderer->GetActiveCamera()->Azimuth(30.0);
  renderer->ResetCameraClippingRange();
  pictures::WritePng(window, path);
}
} // namespace lapnav::simulation
