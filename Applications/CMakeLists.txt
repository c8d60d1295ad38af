add_subdirectory(lapnav)
