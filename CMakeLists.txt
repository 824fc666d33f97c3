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

include(GNUInstallDirs)
include(CMakePackageConfigHelpers)
find_package(PkgConfig REQUIRED)
find_package(OpenMP REQUIRED)
find_package(JPEG REQUIRED)
find_package(PNG REQUIRED)
find_package(ZLIB REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(fmt REQUIRED)
find_package(SQLite3 REQUIRED)
find_package(OpenSSL REQUIRED COMPONENTS Crypto)
pkg_check_modules(PCRE2 REQUIRED IMPORTED_TARGET libpcre2-8)
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)
find_package(tomlplusplus REQUIRED)
# ORB keypoints, descriptor matching and RANSAC for the local-feature score.
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc features2d calib3d)
# oneDNN (its OpenMP build): matmul kernels with prepacked weights; inside our own OpenMP loops it
# runs single-threaded, so the two share one thread pool.
find_package(dnnl CONFIG REQUIRED)

# Designated initializers of option structs leave the rest at their defaults on purpose.
add_compile_options(-Wall -Wextra -Wno-unused-parameter -Wno-missing-field-initializers)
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
add_library(fmloc::fmloc ALIAS fmloc)
target_include_directories(fmloc PUBLIC $<BUILD_INTERFACE:${CMAKE_SOURCE_DIR}/include>
                                        $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>
                                 PRIVATE ${CMAKE_SOURCE_DIR}/src)
target_link_libraries(fmloc
  PUBLIC OpenMP::OpenMP_CXX
  PRIVATE DNNL::dnnl JPEG::JPEG PNG::PNG ZLIB::ZLIB PkgConfig::PCRE2 nlohmann_json::nlohmann_json fmt::fmt
          SQLite::SQLite3 OpenSSL::Crypto PkgConfig::HTTPLIB tomlplusplus::tomlplusplus
          opencv_core opencv_imgproc opencv_features2d opencv_calib3d)
target_precompile_headers(fmloc PRIVATE <nlohmann/json.hpp> <filesystem> <string> <vector> <span>)
# On the one file that uses them, so that installing elsewhere recompiles that file alone.
set_source_files_properties(src/io/data_files.cpp PROPERTIES COMPILE_DEFINITIONS
  "FMLOC_DATA_DIR=\"${CMAKE_SOURCE_DIR}/data\";FMLOC_INSTALLED_DATA_DIR=\"${CMAKE_INSTALL_FULL_DATADIR}/fmloc\"")

file(GLOB FMLOC_CLI_SOURCES CONFIGURE_DEPENDS src/cli/*.cpp)
add_executable(fmloc_cli ${FMLOC_CLI_SOURCES})
set_target_properties(fmloc_cli PROPERTIES OUTPUT_NAME fmloc)
target_include_directories(fmloc_cli PRIVATE ${CMAKE_SOURCE_DIR}/src)
target_link_libraries(fmloc_cli PRIVATE fmloc nlohmann_json::nlohmann_json fmt::fmt tomlplusplus::tomlplusplus)

# cmake --install: the command, the data it needs, and the library with its public headers for
# find_package(fmloc) (target fmloc::fmloc).
install(TARGETS fmloc_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY data/ DESTINATION ${CMAKE_INSTALL_DATADIR}/fmloc)
install(TARGETS fmloc EXPORT fmlocTargets ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY include/fmloc DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(EXPORT fmlocTargets NAMESPACE fmloc:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/fmloc)
configure_package_config_file(cmake/fmlocConfig.cmake.in ${CMAKE_BINARY_DIR}/fmlocConfig.cmake
                              INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/fmloc)
write_basic_package_version_file(${CMAKE_BINARY_DIR}/fmlocConfigVersion.cmake COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_BINARY_DIR}/fmlocConfig.cmake ${CMAKE_BINARY_DIR}/fmlocConfigVersion.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/fmloc)
add_subdirectory(examples)

if(FMLOC_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(FMLOC_BUILD_BENCH)
  add_subdirectory(bench)
endif()
