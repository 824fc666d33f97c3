find_package(GTest REQUIRED)
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs calib3d)
include(GoogleTest)

# One folder per layer of the library (docs/architecture.md), as src/ has them.
add_executable(fmloc_tests
  io/frame_names_test.cpp io/huge_page_arena_test.cpp io/ini_test.cpp io/npy_test.cpp io/prefetch_test.cpp
    io/safetensors_test.cpp io/sha256_test.cpp io/torch_checkpoint_test.cpp
  image/image_decode_test.cpp image/image_preprocess_test.cpp
  clip/attention_kernel_test.cpp clip/clip_model_load_test.cpp clip/clip_model_test.cpp clip/linear_test.cpp
    clip/model_config_test.cpp clip/precision_test.cpp clip/tokenizer_test.cpp clip/vector_math_test.cpp
  sequence/sequence_test.cpp
  features/local_features_test.cpp
  descriptor/descriptor_test.cpp descriptor/label_list_test.cpp
  match/joint_rule_test.cpp match/matcher_test.cpp match/score_matrix_test.cpp match/similarity_test.cpp
  llm/llm_client_test.cpp llm/llm_room_proposer_test.cpp
  map/answer_cache_test.cpp map/map_builder_test.cpp map/map_shards_test.cpp map/map_store_test.cpp
  hub/hub_names_test.cpp hub/models_pull_test.cpp
  index/ivf_index_test.cpp
  localize/map_search_test.cpp localize/results_file_test.cpp localize/results_formats_test.cpp
  filter/sequence_filter_test.cpp filter/transition_bytes_test.cpp
  align/align_images_test.cpp align/align_test.cpp
  api/netvlad_modes_test.cpp patchnetvlad/patchnetvlad_config_test.cpp patchnetvlad/patchnetvlad_extract_test.cpp
    patchnetvlad/patchnetvlad_image_list_test.cpp patchnetvlad/patchnetvlad_match_test.cpp
  landmarks/landmark_study_test.cpp
  eval/evaluation_test.cpp eval/pose_evaluation_test.cpp
  report/report_test.cpp
  serve/serve_test.cpp
  api/api_test.cpp api/faults_test.cpp api/global_index_test.cpp api/hostile_inputs_test.cpp api/several_maps_test.cpp
  cli/cli_embed_test.cpp cli/cli_escapes_test.cpp cli/cli_filter_test.cpp cli/cli_joint_test.cpp cli/cli_llm_test.cpp
    cli/cli_options_test.cpp cli/cli_pipeline_test.cpp cli/cli_precision_test.cpp cli/cli_recordings_test.cpp
    cli/cli_search_test.cpp cli/cli_shards_test.cpp
  sim/simulated_scene_encoder_test.cpp sim/synthetic_claims_test.cpp sim/synthetic_filter_test.cpp
    sim/synthetic_search_test.cpp sim/synthetic_world_test.cpp
  test_support.cpp openai_test_server.cpp hub_test_server.cpp)
target_include_directories(fmloc_tests PRIVATE ${CMAKE_SOURCE_DIR}/src ${CMAKE_CURRENT_SOURCE_DIR})
# The image tests write PNG and JPEG files with libpng and libjpeg themselves, the local-feature
# tests transform photographs with OpenCV, the alignment tests render views of them (calib3d's
# rotation vectors); the language-model tests serve the OpenAI API with
# cpp-httplib; the checkpoint tests write zip archives with libzip.
target_link_libraries(fmloc_tests PRIVATE fmloc_serve fmloc_internal fmloc_sim OpenMP::OpenMP_CXX GTest::gtest GTest::gtest_main
                      nlohmann_json::nlohmann_json PNG::PNG JPEG::JPEG ZLIB::ZLIB PkgConfig::HTTPLIB
                      fmt::fmt SQLite::SQLite3 PkgConfig::LIBZIP opencv_core opencv_imgproc opencv_imgcodecs opencv_calib3d)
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
