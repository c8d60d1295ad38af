# The Registration module's Qt panels (widgets layer).
lapnav_add_module_widgets(NAME LapNavRegistrationModuleWidgets LOGIC LapNavRegistrationModuleLogic
  PRIVATE_LIBRARIES VTK::GUISupportQt VTK::RenderingOpenGL2 VTK::RenderingCore)
