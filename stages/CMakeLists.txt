# One folder per stage family; each builds one or more plugins into lib/sgflow/plugins.
add_subdirectory(core)
add_subdirectory(sim)
add_subdirectory(vision)
add_subdirectory(detector)
add_subdirectory(tracker)
add_subdirectory(sgg2d)
add_subdirectory(tools)
