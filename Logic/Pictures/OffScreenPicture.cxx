#include "OffScreenPicture.h"

#include <vtkCallbackCommand.h>
#include <vtkCommand.h>
#include <vtkImageData.h>
#include <vtkNew.h>
#include <vtkPNGWriter.h>
#include <vtkRenderWindow.h>
#include <vtkRenderer.h>
#include <vtkRendererCollection.h>
#include <vtkWindowToImageFilter.h>

#include <X11/Xlib.h>

#include <cstdio>
#include <cstdlib>
#include <mutex>
#include <stdexcept>
#include <unistd.h>

namespace lapnav
{
namespace pictures
{
namespace
{
// One X connection for every off-screen window of the process, opened once
// with retries. Left to VTK, each window opens its own and VTK aborts the
// process when that fails, which a loaded Xvfb does now and then. Xlib is
// made thread-safe first: windows may render on worker threads (the GUI's
// AR view), and they share this connection.
Display* SharedDisplay()
{
  static std::once_flag once;
  static Display* shared = nullptr;
  std::call_once(once, [] {
    XInitThreads();
    for (int attempt = 0; attempt < 40 && !shared; ++attempt)
    {
      shared = XOpenDisplay(nullptr);
      if (!shared)
      {
        ::usleep(50000);
      }
    }
  });
  return shared;
}
} // namespace

bool OffScreenRenderingAvailable(std::string* why)
{
  const char* display = std::getenv("DISPLAY");
  if (!display || !*display)
  {
    if (why)
    {
      *why = "no X display for off-screen rendering (DISPLAY is not set): run under xvfb-run";
    }
    return false;
  }
  if (SharedDisplay())
  {
    return true;
  }
  if (why)
  {
    *why = std::string("no X display for off-screen rendering (cannot open DISPLAY=") + display +
      "): run under xvfb-run";
  }
  return false;
}

vtkSmartPointer<vtkRenderWindow> NewOffScreenWindow(int width, int height)
{
  std::string why;
  if (!OffScreenRenderingAvailable(&why))
  {
    throw std::runtime_error(why);
  }
  if (width < 16 || height < 16 || width > 8192 || height > 8192)
  {
    throw std::runtime_error("picture size " + std::to_string(width) + "x" + std::to_string(height) +
      " is outside 16..8192 pixels");
  }
  auto window = vtkSmartPointer<vtkRenderWindow>::New();
  window->SetDisplayId(SharedDisplay());
  window->SetOffScreenRendering(1);
  window->SetSize(width, height);
  window->SetMultiSamples(8);
  vtkNew<vtkRenderer> renderer;
  renderer->SetBackground(1.0, 1.0, 1.0);
  window->AddRenderer(renderer);
  return window;
}

vtkRenderer* FirstRenderer(vtkRenderWindow* window)
{
  return window ? window->GetRenderers()->GetFirstRenderer() : nullptr;
}

void WritePng(vtkRenderWindow* window, const std::string& path)
{
  if (!window)
  {
    throw std::runtime_error("cannot write " + path + ": no render window");
  }
  window->Render();
  vtkNew<vtkWindowToImageFilter> grab;
  grab->SetInput(window);
  grab->ReadFrontBufferOff();
  grab->Update();
  const std::string temporary = path + ".tmp-" + std::to_string(::getpid());
  vtkNew<vtkPNGWriter> writer;
  bool failed = false;
  vtkNew<vtkCallbackCommand> onError;
  onError->SetClientData(&failed);
  onError->SetCallback([](vtkObject*, unsigned long, void* flag, void*) { *static_cast<bool*>(flag) = true; });
  writer->AddObserver(vtkCommand::ErrorEvent, onError);
  writer->SetFileName(temporary.c_str());
  writer->SetInputConnection(grab->GetOutputPort());
  writer->Write();
  if (failed || std::rename(temporary.c_str(), path.c_str()) != 0)
  {
    std::remove(temporary.c_str());
    throw std::runtime_error("cannot write the picture " + path);
  }
}
} // namespace pictures
} // namespace lapnav
