# The libFuzzer targets of fmloc's parsers (docs/security.md), a build of its own beside the main
# one: the parsing sources compiled with clang, libFuzzer's coverage, AddressSanitizer and
# UndefinedBehaviorSanitizer. scripts/fuzz.sh configures, builds and runs them:
#   cmake -S fuzz -B build-fuzz -G Ninja -DCMAKE_CXX_COMPILER=clang++-14
cmake_minimum_required(VERSION 3.25)
project(fmloc_fuzz LANGUAGES CXX)

if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  message(FATAL_ERROR "fuzz/ needs clang and its libFuzzer (-DCMAKE_CXX_COMPILER=clang++-14); found ${CMAKE_CXX_COMPILER_ID}")
endif()
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Fuzz)
endif()
# -O1 and line tables: fast enough to fuzz, readable sanitizer reports. Every report aborts.
set(CMAKE_CXX_FLAGS_FUZZ "-O1 -gline-tables-only")
add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer
                    -Wall -Wextra -Wno-unused-parameter -Wno-missing-field-initializers)
add_link_options(-fsanitize=fuzzer,address,undefined)

set(FMLOC_ROOT ${CMAKE_CURRENT_SOURCE_DIR}/..)
find_package(PkgConfig REQUIRED)
find_package(JPEG REQUIRED)
find_package(PNG REQUIRED)
find_package(ZLIB REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(fmt REQUIRED)
find_package(SQLite3 REQUIRED)
pkg_check_modules(PCRE2 REQUIRED IMPORTED_TARGET libpcre2-8)
pkg_check_modules(LIBZIP REQUIRED IMPORTED_TARGET libzip)
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc features2d calib3d)

# The parsing sources and the few they call, instrumented for coverage; a target links only the
# objects it uses.
add_library(fmloc_parsers STATIC
  ${FMLOC_ROOT}/src/io/cpu_features.cpp ${FMLOC_ROOT}/src/io/csv.cpp ${FMLOC_ROOT}/src/io/file_io.cpp ${FMLOC_ROOT}/src/io/frame_names.cpp ${FMLOC_ROOT}/src/io/ini.cpp ${FMLOC_ROOT}/src/io/json.cpp
  ${FMLOC_ROOT}/src/io/log.cpp ${FMLOC_ROOT}/src/io/mapped_file.cpp ${FMLOC_ROOT}/src/io/npy.cpp
  ${FMLOC_ROOT}/src/io/safetensors.cpp ${FMLOC_ROOT}/src/io/text.cpp ${FMLOC_ROOT}/src/io/torch_checkpoint.cpp
  ${FMLOC_ROOT}/src/io/url.cpp
  ${FMLOC_ROOT}/src/image/decode.cpp ${FMLOC_ROOT}/src/image/image_input.cpp ${FMLOC_ROOT}/src/image/preprocess.cpp
  ${FMLOC_ROOT}/src/image/resize.cpp
  ${FMLOC_ROOT}/src/clip/model_config.cpp ${FMLOC_ROOT}/src/clip/precision_names.cpp ${FMLOC_ROOT}/src/clip/tokenizer.cpp ${FMLOC_ROOT}/src/clip/unicode_tables.cpp
  ${FMLOC_ROOT}/src/sequence/sequence.cpp ${FMLOC_ROOT}/src/align/align_pairs.cpp
  ${FMLOC_ROOT}/src/descriptor/descriptor.cpp ${FMLOC_ROOT}/src/descriptor/label_list.cpp
  ${FMLOC_ROOT}/src/descriptor/landmark_file.cpp
  ${FMLOC_ROOT}/src/features/local_features.cpp
  ${FMLOC_ROOT}/src/filter/transition_bytes.cpp
  ${FMLOC_ROOT}/src/match/score_matrix.cpp
  ${FMLOC_ROOT}/src/llm/openai_answers.cpp ${FMLOC_ROOT}/src/llm/room_answers.cpp
  ${FMLOC_ROOT}/src/map/map_store.cpp ${FMLOC_ROOT}/src/map/sqlite.cpp
  ${FMLOC_ROOT}/src/hub/hub_names.cpp ${FMLOC_ROOT}/src/index/ivf_index.cpp ${FMLOC_ROOT}/src/patchnetvlad/config.cpp
  ${FMLOC_ROOT}/src/localize/results_file.cpp ${FMLOC_ROOT}/src/localize/results_formats.cpp
  ${FMLOC_ROOT}/src/filter/map_connections.cpp)
target_include_directories(fmloc_parsers PUBLIC ${FMLOC_ROOT}/include ${FMLOC_ROOT}/src)
target_link_libraries(fmloc_parsers
  PUBLIC nlohmann_json::nlohmann_json fmt::fmt
  PRIVATE JPEG::JPEG PNG::PNG ZLIB::ZLIB PkgConfig::PCRE2 PkgConfig::LIBZIP SQLite::SQLite3
          opencv_core opencv_imgproc opencv_features2d opencv_calib3d)

# One target per kind of input (fuzz/README.md); seeds in corpus/<target>/.
set(FMLOC_FUZZ_TARGETS image_decode safetensors model_config tokenizer tables local_features llm_answers
    hub_names map_store landmark_file image_view align_pairs printable results_formats torch_checkpoint ini
    serve_request map_connections transition_graph global_index)
foreach(target IN LISTS FMLOC_FUZZ_TARGETS)
  add_executable(fuzz_${target} ${target}_fuzz.cpp)
  target_link_libraries(fuzz_${target} PRIVATE fmloc_parsers)
endforeach()
target_link_libraries(fuzz_tokenizer PRIVATE ZLIB::ZLIB)
target_link_libraries(fuzz_torch_checkpoint PRIVATE PkgConfig::LIBZIP)  # it writes the archives it reads
# The tokenizer target encodes with CLIP's own vocabulary, as fmloc ships it.
target_compile_definitions(fuzz_tokenizer PRIVATE FMLOC_FUZZ_BPE_FILE="${FMLOC_ROOT}/data/bpe_simple_vocab_16e6.txt.gz")
# fmloc serve's parsing of request text; fmloc/fmloc.hpp, which its header includes, includes the
# version header the main build generates: the same one here, from the main project() line.
target_sources(fuzz_serve_request PRIVATE ${FMLOC_ROOT}/src/serve/request_text.cpp)
file(STRINGS ${FMLOC_ROOT}/CMakeLists.txt FMLOC_PROJECT_LINE REGEX "^project\\(fmloc VERSION")
string(REGEX MATCH "([0-9]+)\\.([0-9]+)\\.([0-9]+)" PROJECT_VERSION "${FMLOC_PROJECT_LINE}")
set(PROJECT_VERSION_MAJOR ${CMAKE_MATCH_1})
set(PROJECT_VERSION_MINOR ${CMAKE_MATCH_2})
set(PROJECT_VERSION_PATCH ${CMAKE_MATCH_3})
configure_file(${FMLOC_ROOT}/cmake/version.hpp.in ${CMAKE_BINARY_DIR}/include/fmloc/version.hpp @ONLY)
target_include_directories(fuzz_serve_request PRIVATE ${CMAKE_BINARY_DIR}/include)
