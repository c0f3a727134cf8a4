# sgflow_add_plugin(<name> <sources>...)
# Builds a stage plugin: a shared object exporting only its sgflow_plugin_entry point, linked to the SDK
# and the message types (sgflow::msgs),
# placed where the engine looks for plugins (the build tree's lib/sgflow/plugins, or the directory the
# caller sets in SGFLOW_PLUGIN_OUTPUT_DIR).
function(sgflow_add_plugin name)
  add_library(${name} SHARED ${ARGN})
  target_link_libraries(${name} PRIVATE sgflow::sdk sgflow::msgs)
  set_target_properties(${name} PROPERTIES
    CXX_VISIBILITY_PRESET hidden
    VISIBILITY_INLINES_HIDDEN ON
    PREFIX "lib")
  if(SGFLOW_PLUGIN_OUTPUT_DIR)
    set_target_properties(${name} PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${SGFLOW_PLUGIN_OUTPUT_DIR})
  endif()
  # Where the installed plugin finds libsgflow and the message library (the sgflow build sets it: its
  # plugins go to <libdir>/sgflow/plugins, two levels below <libdir>).
  if(DEFINED SGFLOW_PLUGIN_INSTALL_RPATH)
    set_target_properties(${name} PROPERTIES INSTALL_RPATH "${SGFLOW_PLUGIN_INSTALL_RPATH}")
  endif()
endfunction()
