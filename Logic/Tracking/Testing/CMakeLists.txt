# A scripted OpenIGTLink server process for the client tests (and the CLI's).
add_executable(LapNavIgtlTestServer LapNavIgtlTestServer.cxx)
target_link_libraries(LapNavIgtlTestServer PRIVATE LapNav::OpenIGTLink)

lapnav_add_gtest(NAME LapNavTrackingTests
  SOURCES
    PlusSequenceFileTest.cxx
    OpenIGTLinkClientTest.cxx
    PivotLandmarksTest.cxx
    PointCollectionTest.cxx
    PoseInterpolationTest.cxx
    SequenceReplayTest.cxx
  LIBRARIES LapNavTracking LapNavMetrics LapNavRegistration LapNav::OpenIGTLink)
target_include_directories(LapNavTrackingTests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(LapNavTrackingTests PRIVATE
  LAPNAV_IGTL_TEST_SERVER="$<TARGET_FILE:LapNavIgtlTestServer>")
add_dependencies(LapNavTrackingTests LapNavIgtlTestServer)
