// Off-screen pictures for reports and documentation: a VTK render window that
// never opens on screen, and its PNG. VTK's X11 window aborts the process when
// there is no display, so the display is checked first and refused cleanly.
#ifndef lapnav_pictures_OffScreenPicture_h
#define lapnav_pictures_OffScreenPicture_h

#include <vtkSmartPointer.h>

#include <string>

class vtkRenderWindow;
class vtkRenderer;

namespace lapnav
{
namespace pictures
{
/// True when an X display can be opened (DISPLAY set and reachable); otherwise
/// false, with the reason in `why` ("DISPLAY is not set: run under xvfb-run").
bool OffScreenRenderingAvailable(std::string* why = nullptr);

/// A hidden render window of the given size with one renderer (white
/// background). Throws std::runtime_error naming the reason when no display.
vtkSmartPointer<vtkRenderWindow> NewOffScreenWindow(int width, int height);

/// The window's first renderer.
vtkRenderer* FirstRenderer(vtkRenderWindow* window);

/// Renders and writes the window as PNG atomically (temporary file, then
/// rename), so that a failed write never leaves half a picture. Throws
/// std::runtime_error naming the file on failure.
void WritePng(vtkRenderWindow* window, const std::string& path);
} // namespace pictures
} // namespace lapnav

#endif
