# Loadable modules: each module's logic (no Qt), as Slicer's Modules/Loadable.
add_subdirectory(Registration)
