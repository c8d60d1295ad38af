// Pictures for the study and demo reports: line and bar charts (VTK's
// charts, rendered off-screen) and a 3-D view of a registered model with its
// fiducials, targets and surface points. Every function needs an X display
// (xvfb-run) and throws std::runtime_error naming the reason when there is none.
#ifndef lapnav_simulation_ReportPictures_h
#define lapnav_simulation_ReportPictures_h

#include <Eigen/Core>

#include <array>
#include <string>
#include <vector>

class vtkPolyData;

namespace lapnav::simulation
{
struct PlotSeries
{
  std::string Name;
  std::vector<double> Values;
  std::array<unsigned char, 3> Colour = { 0, 0, 0 };
};

/// Points joined by lines, one series per registration, against x = 1..n.
void WriteLinePlot(const std::string& path, const std::string& title, const std::string& xLabel,
  const std::string& yLabel, const std::vector<PlotSeries>& series, int width = 800, int height = 500);

/// Grouped bars, one group per category label (x = 1..n).
void WriteBarPlot(const std::string& path, const std::string& title, const std::string& xLabel,
  const std::string& yLabel, const std::vector<std::string>& categories, const std::vector<PlotSeries>& series,
  int width = 800, int height = 500);

struct SceneMarkers
{
  std::vector<Eigen::Vector3d> Points;
  std::array<double, 3> Colour = { 0, 0, 0 };
  double Radius = 2.0;
};

/// The model (world coordinates) half transparent with spheres at the markers.
void WriteScenePicture(const std::string& path, vtkPolyData* model, const std::vector<SceneMarkers>& markers,
  const std::string& caption, int width = 900, int height = 700);
} // namespace lapnav::simulation

#endif
