cmake_minimum_required(VERSION 3.25)
project(fmloc VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

option(FMLOC_BUILD_TESTS "Build the test suite" ON)
option(FMLOC_BUILD_BENCH "Build the Google Benchmark programs (bench/)" ON)
option(FMLOC_NATIVE "Compile for the build machine's CPU (-march=native)" ON)
option(FMLOC_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
set(FMLOC_SHARED_DIR "${CMAKE_SOURCE_DIR}/../shared" CACHE PATH
    "The shared folder with the reference test data (testdata/clip)")

find_package(PkgConfig REQUIRED)
find_package(OpenMP REQUIRED)
find_package(JPEG REQUIRED)
find_package(PNG REQUIRED)
find_package(ZLIB REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(fmt REQUIRED)
pkg_check_modules(PCRE2 REQUIRED IMPORTED_TARGET libpcre2-8)
# oneDNN (its OpenMP build): matmul kernels with prepacked weights; inside our own OpenMP loops it
# runs single-threaded, so the two share one thread pool.
find_package(dnnl CONFIG REQUIRED)

add_compile_options(-Wall -Wextra -Wno-unused-parameter)
if(FMLOC_NATIVE)
  add_compile_options(-march=native)
endif()
if(FMLOC_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=all)
  add_link_options(-fsanitize=address,undefined)
endif()

file(GLOB_RECURSE FMLOC_SOURCES CONFIGURE_DEPENDS src/*.cpp)
list(FILTER FMLOC_SOURCES EXCLUDE REGEX "/src/cli/")
add_library(fmloc ${FMLOC_SOURCES})
target_include_directories(fmloc PUBLIC ${CMAKE_SOURCE_DIR}/include PRIVATE ${CMAKE_SOURCE_DIR}/src)
target_link_libraries(fmloc
  PUBLIC OpenMP::OpenMP_CXX
  PRIVATE DNNL::dnnl JPEG::JPEG PNG::PNG ZLIB::ZLIB PkgConfig::PCRE2 nlohmann_json::nlohmann_json fmt::fmt)
target_precompile_headers(fmloc PRIVATE <nlohmann/json.hpp> <filesystem> <string> <vector> <span>)
target_compile_definitions(fmloc PRIVATE FMLOC_DATA_DIR="${CMAKE_SOURCE_DIR}/data"
                                         FMLOC_INSTALLED_DATA_DIR="${CMAKE_INSTALL_PREFIX}/share/fmloc")

file(GLOB FMLOC_CLI_SOURCES CONFIGURE_DEPENDS src/cli/*.cpp)
add_executable(fmloc_cli ${FMLOC_CLI_SOURCES})
set_target_properties(fmloc_cli PROPERTIES OUTPUT_NAME fmloc)
target_include_directories(fmloc_cli PRIVATE ${CMAKE_SOURCE_DIR}/src)
target_link_libraries(fmloc_cli PRIVATE fmloc nlohmann_json::nlohmann_json)

install(TARGETS fmloc_cli RUNTIME DESTINATION bin)
install(DIRECTORY data/ DESTINATION share/fmloc)

if(FMLOC_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(FMLOC_BUILD_BENCH)
  add_subdirectory(bench)
endif()
