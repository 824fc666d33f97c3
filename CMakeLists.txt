cmake_minimum_required(VERSION 3.25)
project(fmloc VERSION 0.2.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)  # the shared library and the Python module need it
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

option(FMLOC_SHARED "Build libfmloc as a shared library (OFF: static)" ON)
option(FMLOC_BUILD_TESTS "Build the test suite" ON)
option(FMLOC_BUILD_BENCH "Build the Google Benchmark programs (bench/)" ON)
option(FMLOC_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(FMLOC_TSAN "Build with ThreadSanitizer" OFF)
option(FMLOC_PYTHON "Build the Python package's extension module (python/)" OFF)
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
# PyTorch checkpoints (Patch-NetVLAD's .pth.tar) are zip archives.
pkg_check_modules(LIBZIP REQUIRED IMPORTED_TARGET libzip)
find_package(tomlplusplus REQUIRED)
# ORB keypoints, descriptor matching and RANSAC for the local-feature score.
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc features2d calib3d)
# oneDNN (its OpenMP build): matmul kernels with prepacked weights, chosen for the CPU at run time;
# inside our own OpenMP loops it runs single-threaded, so the two share one thread pool.
find_package(dnnl CONFIG REQUIRED)
# FAISS (Debian's libfaiss-dev, a static archive): k-means and nearest centroids of the global
# index (src/index/).
find_package(faiss REQUIRED)

# Designated initializers of option structs leave the rest at their defaults on purpose.
add_compile_options(-Wall -Wextra -Wno-unused-parameter -Wno-missing-field-initializers)
# No -march=native: a build runs on any x86-64 machine. oneDNN picks its kernels at run time, and
# our own vector loops are compiled for several instruction sets and dispatch at run time too.
if(FMLOC_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=all)
  add_link_options(-fsanitize=address,undefined)
endif()
if(FMLOC_TSAN)
  add_compile_options(-fsanitize=thread -fno-omit-frame-pointer)
  add_link_options(-fsanitize=thread)
endif()

configure_file(cmake/version.hpp.in ${CMAKE_BINARY_DIR}/include/fmloc/version.hpp @ONLY)

# The library: layers from io up to api (README, "Architecture").
set(FMLOC_SOURCES
  src/io/cpu_features.cpp src/io/csv.cpp src/io/data_files.cpp src/io/file_io.cpp src/io/frame_names.cpp src/io/http.cpp src/io/json.cpp src/io/log.cpp
  src/io/huge_page_arena.cpp src/io/ini.cpp src/io/mapped_file.cpp src/io/npy.cpp src/io/safetensors.cpp src/io/sha256.cpp src/io/text.cpp src/io/torch_checkpoint.cpp src/io/url.cpp
  src/image/decode.cpp src/image/image_input.cpp src/image/preprocess.cpp src/image/resize.cpp
  src/clip/attention_kernel.cpp src/clip/clip_model.cpp src/clip/clip_weights.cpp src/clip/linear.cpp src/clip/model_config.cpp
  src/clip/embedding_file.cpp src/clip/model_files.cpp src/clip/precision_names.cpp src/clip/profile.cpp src/clip/tokenizer.cpp src/clip/transformer.cpp src/clip/unicode_tables.cpp
  src/sequence/sequence.cpp
  src/features/local_features.cpp
  src/descriptor/clip_scene_encoder.cpp src/descriptor/describer.cpp src/descriptor/descriptor.cpp
  src/descriptor/label_list.cpp src/descriptor/landmark_file.cpp src/descriptor/room_proposer.cpp src/descriptor/scene_encoder.cpp
  src/descriptor/scene_encoders.cpp
  src/match/joint_rule.cpp src/match/matcher.cpp src/match/score_matrix.cpp src/match/similarity.cpp
  src/llm/http_client.cpp src/llm/llm_room_proposer.cpp src/llm/object_answers.cpp src/llm/openai_answers.cpp
  src/llm/openai_client.cpp src/llm/room_answers.cpp
  src/map/answer_cache.cpp src/map/map_builder.cpp src/map/map_labels.cpp src/map/map_shards.cpp src/map/map_store.cpp
  src/map/room_embeddings.cpp src/map/room_proposers.cpp src/map/sqlite.cpp
  src/hub/hub_client.cpp src/hub/hub_names.cpp
  src/index/ivf_index.cpp src/index/ivf_search.cpp
  src/localize/global_index.cpp src/localize/local_score_sources.cpp src/localize/map_matcher.cpp src/localize/map_queries.cpp
  src/localize/map_search.cpp
  src/localize/method_rankings.cpp src/localize/results_file.cpp src/localize/results_formats.cpp
  src/filter/map_connections.cpp src/filter/sequence_filter.cpp src/filter/transition_bytes.cpp src/filter/transitions.cpp
  src/patchnetvlad/match.cpp src/patchnetvlad/match_files.cpp
  src/align/align_pairs.cpp src/align/relative_pose.cpp src/align/rotations.cpp src/align/trajectory_alignment.cpp
  src/patchnetvlad/config.cpp src/patchnetvlad/extract.cpp src/patchnetvlad/image_list.cpp src/patchnetvlad/network.cpp
  src/patchnetvlad/preprocess.cpp
  src/landmarks/landmark_study.cpp
  src/eval/evaluation.cpp src/eval/evaluation_text.cpp src/eval/results_evaluation.cpp
  src/report/html_report.cpp src/report/thumbnail.cpp
  src/api/eval_api.cpp src/api/index_api.cpp src/api/label_suggestions_api.cpp src/api/landmarks_api.cpp src/api/localizer.cpp
  src/api/map_api.cpp src/api/map_set.cpp src/api/models.cpp src/api/netvlad_api.cpp src/api/option_tables.cpp
  src/api/report_api.cpp src/api/search_api.cpp src/api/transitions_api.cpp
  src/api/version.cpp)
# The library's objects, compiled once with hidden symbols: libfmloc exports only what a public
# header declares FMLOC_API (fmloc/export.hpp; scripts/check-exports.py).
add_library(fmloc_objects OBJECT ${FMLOC_SOURCES})
set_target_properties(fmloc_objects PROPERTIES CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON
                      POSITION_INDEPENDENT_CODE ON)
target_include_directories(fmloc_objects PUBLIC ${CMAKE_SOURCE_DIR}/include ${CMAKE_BINARY_DIR}/include
                                         PRIVATE ${CMAKE_SOURCE_DIR}/src)
set(FMLOC_DEPENDENCIES OpenMP::OpenMP_CXX DNNL::dnnl JPEG::JPEG PNG::PNG ZLIB::ZLIB PkgConfig::PCRE2
    nlohmann_json::nlohmann_json fmt::fmt SQLite::SQLite3 OpenSSL::Crypto PkgConfig::HTTPLIB PkgConfig::LIBZIP
    opencv_core opencv_imgproc opencv_features2d opencv_calib3d faiss)
target_link_libraries(fmloc_objects PRIVATE ${FMLOC_DEPENDENCIES})
target_precompile_headers(fmloc_objects PRIVATE <nlohmann/json.hpp> <filesystem> <string> <vector> <span>)

# fmloc::fmloc, the installed library: its public API only.
if(FMLOC_SHARED)
  add_library(fmloc SHARED $<TARGET_OBJECTS:fmloc_objects>)
  # FAISS comes as a static archive with default visibility: keep its symbols out of our exports.
  target_link_options(fmloc PRIVATE -Wl,--exclude-libs,libfaiss.a)
else()
  add_library(fmloc STATIC $<TARGET_OBJECTS:fmloc_objects>)
endif()
add_library(fmloc::fmloc ALIAS fmloc)
set_target_properties(fmloc PROPERTIES VERSION ${PROJECT_VERSION}
                      SOVERSION ${PROJECT_VERSION_MAJOR}.${PROJECT_VERSION_MINOR})
target_include_directories(fmloc PUBLIC $<BUILD_INTERFACE:${CMAKE_SOURCE_DIR}/include>
                                        $<BUILD_INTERFACE:${CMAKE_BINARY_DIR}/include>
                                        $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
# Everything private: a consumer of the installed package needs no other package.
target_link_libraries(fmloc PRIVATE ${FMLOC_DEPENDENCIES})

# The same objects as a static archive, for what is built with fmloc and reaches past its public
# API: the simulator (fmloc_sim), the tests and benchmarks. The command line and the Python module
# link it too, so that each is one program with one model registry, the simulator's included.
add_library(fmloc_internal STATIC $<TARGET_OBJECTS:fmloc_objects>)
target_include_directories(fmloc_internal PUBLIC ${CMAKE_SOURCE_DIR}/include ${CMAKE_BINARY_DIR}/include
                                          ${CMAKE_SOURCE_DIR}/src)
target_link_libraries(fmloc_internal PUBLIC ${FMLOC_DEPENDENCIES})
# On the one file that uses them, so that installing elsewhere recompiles that file alone.
set_source_files_properties(src/io/data_files.cpp PROPERTIES COMPILE_DEFINITIONS
  "FMLOC_DATA_DIR=\"${CMAKE_SOURCE_DIR}/data\";FMLOC_INSTALLED_DATA_DIR=\"${CMAKE_INSTALL_FULL_DATADIR}/fmloc\"")

# The synthetic world and random-weight models (sim/synthetic.hpp): for fmloc demo, fmloc bench,
# the tests and the Python package; not part of the installed fmloc::fmloc. An object library, so
# that its registration of the simulated models (synthetic_models.cpp) is linked into each of them.
add_library(fmloc_sim OBJECT
  src/sim/random_model.cpp src/sim/simulated_local_scores.cpp src/sim/simulated_scene_encoder.cpp
  src/sim/synthetic_models.cpp src/sim/synthetic_world.cpp src/sim/vision_language_sensor.cpp)
target_include_directories(fmloc_sim PRIVATE ${CMAKE_SOURCE_DIR}/src)
target_link_libraries(fmloc_sim PUBLIC fmloc_internal PRIVATE nlohmann_json::nlohmann_json fmt::fmt)

# fmloc serve's server (src/serve/): on the public API only, above it; the command line and the
# tests link it.
add_library(fmloc_serve STATIC src/serve/page.cpp src/serve/request.cpp src/serve/request_text.cpp src/serve/server.cpp)
target_include_directories(fmloc_serve PUBLIC ${CMAKE_SOURCE_DIR}/src)
target_link_libraries(fmloc_serve PUBLIC fmloc_internal PRIVATE nlohmann_json::nlohmann_json fmt::fmt PkgConfig::HTTPLIB)

add_executable(fmloc_cli
  src/cli/main.cpp src/cli/args.cpp src/cli/commands.cpp src/cli/progress.cpp src/cli/command_options.cpp
  src/cli/align_command.cpp src/cli/bench_command.cpp src/cli/bench_localize.cpp src/cli/demo_command.cpp src/cli/embed_command.cpp src/cli/patchnetvlad_command.cpp src/cli/patchnetvlad_extract_command.cpp
  src/cli/eval_command.cpp src/cli/labels_command.cpp src/cli/landmarks_command.cpp src/cli/localize_command.cpp
  src/cli/map_command.cpp src/cli/models_command.cpp
  src/cli/report_command.cpp src/cli/search_command.cpp src/cli/serve_command.cpp src/cli/tokenize_command.cpp)
set_target_properties(fmloc_cli PROPERTIES OUTPUT_NAME fmloc)
target_include_directories(fmloc_cli PRIVATE ${CMAKE_SOURCE_DIR}/src)
target_link_libraries(fmloc_cli PRIVATE fmloc_serve fmloc_internal fmloc_sim fmt::fmt tomlplusplus::tomlplusplus nlohmann_json::nlohmann_json)

# cmake --install: the command, the data it needs, and the library with its public headers for
# find_package(fmloc) (target fmloc::fmloc). The command carries the library inside it.
install(TARGETS fmloc_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY data/ DESTINATION ${CMAKE_INSTALL_DATADIR}/fmloc)
install(TARGETS fmloc EXPORT fmlocTargets
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR} ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY include/fmloc DESTINATION ${CMAKE_INSTALL_INCLUDEDIR} PATTERN "synthetic.hpp" EXCLUDE)
install(FILES ${CMAKE_BINARY_DIR}/include/fmloc/version.hpp DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/fmloc)
install(EXPORT fmlocTargets NAMESPACE fmloc:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/fmloc)
# A static libfmloc needs its dependencies at the consumer's link.
set(FMLOC_STATIC_DEPENDENCIES "")
if(NOT FMLOC_SHARED)
  file(READ cmake/static-dependencies.cmake FMLOC_STATIC_DEPENDENCIES)
endif()
configure_package_config_file(cmake/fmlocConfig.cmake.in ${CMAKE_BINARY_DIR}/fmlocConfig.cmake
                              INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/fmloc)
write_basic_package_version_file(${CMAKE_BINARY_DIR}/fmlocConfigVersion.cmake COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_BINARY_DIR}/fmlocConfig.cmake ${CMAKE_BINARY_DIR}/fmlocConfigVersion.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/fmloc)
add_subdirectory(examples)
if(FMLOC_PYTHON)
  add_subdirectory(python)
endif()

if(FMLOC_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(FMLOC_BUILD_BENCH)
  add_subdirectory(bench)
endif()
