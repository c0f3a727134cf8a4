# A stage plugin built outside the sgflow tree. Copy this folder, rename the plugin and the stage type,
# and build it against an installed sgflow (or a build tree):
#   cmake -S . -B build -Dsgflow_DIR=<prefix>/lib/cmake/sgflow     (or <sgflow build>/sdk)
#   cmake --build build && ctest --test-dir build
#   sgflow run graph.yaml --plugin-path build
cmake_minimum_required(VERSION 3.20)
project(mylab_stages LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)

find_package(sgflow 0.1 REQUIRED)

sgflow_add_plugin(mylab_stages clamp_stage.cpp)

enable_testing()
find_package(GTest REQUIRED)
add_executable(test_clamp_stage test_clamp_stage.cpp)
target_link_libraries(test_clamp_stage PRIVATE sgflow::sdk sgflow::msgs GTest::gtest_main)
target_compile_definitions(test_clamp_stage PRIVATE MYLAB_PLUGIN_DIR="$<TARGET_FILE_DIR:mylab_stages>")
add_dependencies(test_clamp_stage mylab_stages)
add_test(NAME test_clamp_stage COMMAND test_clamp_stage)
