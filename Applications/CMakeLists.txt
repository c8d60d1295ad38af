add_subdirectory(lapnav)
add_subdirectory(lapnav-gui)
