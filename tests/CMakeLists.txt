find_package(GTest REQUIRED)
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs)
include(GoogleTest)

file(GLOB FMLOC_TEST_SOURCES CONFIGURE_DEPENDS *_test.cpp)
add_executable(fmloc_tests ${FMLOC_TEST_SOURCES} test_support.cpp openai_test_server.cpp hub_test_server.cpp)
target_include_directories(fmloc_tests PRIVATE ${CMAKE_SOURCE_DIR}/src ${CMAKE_CURRENT_SOURCE_DIR})
# The image tests write PNG and JPEG files with libpng and libjpeg themselves, the local-feature
# tests transform photographs with OpenCV; the language-model tests serve the OpenAI API with
# cpp-httplib.
target_link_libraries(fmloc_tests PRIVATE fmloc GTest::gtest GTest::gtest_main
                      nlohmann_json::nlohmann_json PNG::PNG JPEG::JPEG ZLIB::ZLIB PkgConfig::HTTPLIB
                      fmt::fmt opencv_core opencv_imgproc opencv_imgcodecs)
target_compile_definitions(fmloc_tests PRIVATE
  FMLOC_CLI_PATH="$<TARGET_FILE:fmloc_cli>" FMLOC_REPO_DATA_DIR="${CMAKE_SOURCE_DIR}/data"
  FMLOC_CONFIGURED_SHARED_DIR="${FMLOC_SHARED_DIR}")
add_dependencies(fmloc_tests fmloc_cli)
# GoogleTest and nlohmann-json are parsed once, not once per test file (CI builds the suite twice).
target_precompile_headers(fmloc_tests PRIVATE <gtest/gtest.h> <nlohmann/json.hpp> <filesystem> <string> <vector>)
# The reference data location is read at run time, so one build can be pointed elsewhere.
gtest_discover_tests(fmloc_tests
  PROPERTIES ENVIRONMENT "FMLOC_SHARED_DIR=${FMLOC_SHARED_DIR}"
  DISCOVERY_TIMEOUT 60)
