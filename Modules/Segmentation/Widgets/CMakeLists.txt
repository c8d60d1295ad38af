# The Segmentation module's Qt panel (widgets layer).
lapnav_add_module_widgets(NAME LapNavSegmentationModuleWidgets LOGIC LapNavSegmentationModuleLogic
  PRIVATE_LIBRARIES VTK::GUISupportQt VTK::RenderingOpenGL2 VTK::RenderingCore)
