// One QApplication for a GoogleTest binary of widget tests. Without an X
// display Qt runs on its "offscreen" platform, and tests that need OpenGL
// (the VTK views) skip themselves.
#ifndef qMRMLWidgetsTestEnvironment_h
#define qMRMLWidgetsTestEnvironment_h

namespace qmrmltest
{
/// Whether an X display (real or Xvfb) is available for OpenGL views.
bool HasDisplay();
/// Processes pending Qt events (the widgets update once per event-loop turn).
void ProcessEvents();
} // namespace qmrmltest

#endif
