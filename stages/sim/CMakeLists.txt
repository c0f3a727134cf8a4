# The simulated worlds. world/ holds what every world shares (meshes, the Embree ray tracer, cameras,
# the RGB-D renderer, OMPL motion planning); each world (tabletop, and later building and farm) builds
# its stage plugin and its part of the `sgflow sim` command on top of it.
add_subdirectory(catalog)
add_subdirectory(world)
add_subdirectory(tabletop)
add_subdirectory(farm)
