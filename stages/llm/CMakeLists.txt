# The chat client shared by every LLM backend (planner.llm, planner.building, vtr.ground): libcurl
# (http/https, CA store, proxies), retries with backoff, keys from the environment, structured output and
# a reply cache. Static library sgflow_llm; depends on the SDK only, no planner and no world.
find_package(CURL REQUIRED)
add_library(sgflow_llm STATIC chat_client.cpp)
target_include_directories(sgflow_llm PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(sgflow_llm PUBLIC sgflow::sdk PRIVATE CURL::libcurl nlohmann_json::nlohmann_json)
set_target_properties(sgflow_llm PROPERTIES CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)

sgflow_stage_test(test_llm SOURCES test_llm.cpp LIBS sgflow_llm sgflow::sdk nlohmann_json::nlohmann_json LABEL llm)
if(SGFLOW_BUILD_TESTS)
  find_package(OpenSSL REQUIRED)
  find_program(OPENSSL_BIN openssl REQUIRED)
  target_compile_definitions(test_llm PRIVATE SGFLOW_OPENSSL="${OPENSSL_BIN}")
  target_link_libraries(test_llm PRIVATE OpenSSL::SSL)
endif()
