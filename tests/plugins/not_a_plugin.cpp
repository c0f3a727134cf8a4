// A shared object without the plugin entry point.
extern "C" __attribute__((visibility("default"))) int sgflow_test_not_a_plugin() { return 42; }
