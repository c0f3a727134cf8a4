# The chat client shared by every LLM backend (planner.llm, planner.building, vtr.ground): libcurl
# (http/https, CA store, proxies), retries with backoff, keys from the environment, structured output and
# a reply cache. Static library sgflow_llm; depends on the SDK only, no planner and no world.
find_package(CURL REQUIRED)
add_library(sgflow_llm STATIC chat_client.cpp)
target_include_directories(sgflow_llm PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(sgflow_llm PUBLIC sgflow::sdk PRIVATE CURL::libcurl nlohmann_json::nlohmann_json)
set_target_properties(sgflow_llm PROPERTIES CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)

if(SGFLOW_BUILD_TESTS)
  # Test servers on 127.0.0.1 (testing/loopback_server.hpp, HTTP or HTTPS; canned_llm_server.hpp, chat
  # completions over it) for the tests of every LLM backend.
  find_package(OpenSSL REQUIRED)
  find_program(OPENSSL_BIN openssl REQUIRED)
  add_library(sgflow_llm_testing INTERFACE)
  target_include_directories(sgflow_llm_testing INTERFACE ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(sgflow_llm_testing INTERFACE OpenSSL::SSL Threads::Threads)
endif()
sgflow_stage_test(test_llm SOURCES test_llm.cpp LIBS sgflow_llm sgflow_llm_testing sgflow::sdk nlohmann_json::nlohmann_json LABEL llm)
if(SGFLOW_BUILD_TESTS)
  target_compile_definitions(test_llm PRIVATE SGFLOW_OPENSSL="${OPENSSL_BIN}")
endif()
