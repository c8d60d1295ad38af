# The Overlay module's Qt view (widgets layer): the AR view.
lapnav_add_module_widgets(NAME LapNavOverlayModuleWidgets LOGIC LapNavOverlayModuleLogic
  PRIVATE_LIBRARIES VTK::CommonCore VTK::CommonMath)
