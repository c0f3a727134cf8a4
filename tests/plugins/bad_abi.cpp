// A plugin built for another plugin ABI: the loader must refuse it before touching its table.
#include <sgflow/plugin.hpp>

extern "C" SGFLOW_EXPORT const sgflow_plugin_info* sgflow_plugin_entry() {
  static const sgflow_plugin_info info{999u, "9.9.9", nullptr};
  return &info;
}
