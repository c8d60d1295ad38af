# Tracking (algorithms layer: OpenIGTLink, Eigen; no MRML, no Qt).
add_library(LapNavTracking STATIC
  OpenIGTLinkClient.cxx
  OpenIGTLinkPoseServer.cxx
  PivotLandmarks.cxx
  PlusSequenceFile.cxx
  PointCollection.cxx
  PoseInterpolation.cxx
  SequenceReplay.cxx)
target_include_directories(LapNavTracking PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(LapNavTracking
  PUBLIC Eigen3::Eigen
  PRIVATE LapNav::OpenIGTLink Threads::Threads)

if(BUILD_TESTING)
  add_subdirectory(Testing)
endif()
