find_package(GTest REQUIRED)
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs calib3d)
include(GoogleTest)

add_executable(fmloc_tests
  align_images_test.cpp align_test.cpp answer_cache_test.cpp api_test.cpp attention_kernel_test.cpp cli_options_test.cpp cli_precision_test.cpp faults_test.cpp hostile_inputs_test.cpp cli_embed_test.cpp cli_joint_test.cpp cli_recordings_test.cpp cli_llm_test.cpp cli_pipeline_test.cpp clip_model_load_test.cpp
  clip_model_test.cpp precision_test.cpp descriptor_test.cpp huge_page_arena_test.cpp evaluation_test.cpp image_decode_test.cpp image_preprocess_test.cpp
  joint_rule_test.cpp label_list_test.cpp landmark_study_test.cpp linear_test.cpp llm_client_test.cpp
  llm_room_proposer_test.cpp local_features_test.cpp map_builder_test.cpp map_store_test.cpp matcher_test.cpp
  model_config_test.cpp hub_names_test.cpp models_pull_test.cpp prefetch_test.cpp report_test.cpp
  patchnetvlad_match_test.cpp results_file_test.cpp results_formats_test.cpp frame_names_test.cpp pose_evaluation_test.cpp safetensors_test.cpp score_matrix_test.cpp npy_test.cpp sha256_test.cpp
  cli_escapes_test.cpp cli_filter_test.cpp sequence_filter_test.cpp sequence_test.cpp synthetic_filter_test.cpp similarity_test.cpp
  simulated_scene_encoder_test.cpp synthetic_claims_test.cpp
  synthetic_world_test.cpp tokenizer_test.cpp torch_checkpoint_test.cpp ini_test.cpp patchnetvlad_config_test.cpp patchnetvlad_image_list_test.cpp vector_math_test.cpp
  patchnetvlad_extract_test.cpp
  test_support.cpp openai_test_server.cpp hub_test_server.cpp)
target_include_directories(fmloc_tests PRIVATE ${CMAKE_SOURCE_DIR}/src ${CMAKE_CURRENT_SOURCE_DIR})
# The image tests write PNG and JPEG files with libpng and libjpeg themselves, the local-feature
# tests transform photographs with OpenCV, the alignment tests render views of them (calib3d's
# rotation vectors); the language-model tests serve the OpenAI API with
# cpp-httplib; the checkpoint tests write zip archives with libzip.
target_link_libraries(fmloc_tests PRIVATE fmloc_internal fmloc_sim OpenMP::OpenMP_CXX GTest::gtest GTest::gtest_main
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
