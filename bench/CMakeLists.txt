find_package(benchmark REQUIRED)
# Developer tools: they may use fmloc's internals.
foreach(name filter_bench landmark_bench local_features_bench map_open_bench match_bench vlad_pooling_bench)
  add_executable(${name} ${name}.cpp)
  target_include_directories(${name} PRIVATE ${CMAKE_SOURCE_DIR}/src)
  target_link_libraries(${name} PRIVATE fmloc_internal fmloc_sim benchmark::benchmark benchmark::benchmark_main)
endforeach()
# A plain program with its own table: it writes a map and measures it in a second process.
add_executable(million_bench million_bench.cpp)
target_include_directories(million_bench PRIVATE ${CMAKE_SOURCE_DIR}/src)
target_link_libraries(million_bench PRIVATE fmloc_internal fmloc_sim)
# Global retrieval with FAISS: a program of its own (recall against exact search, not a timing loop).
add_executable(global_index_bench global_index_bench.cpp)
target_include_directories(global_index_bench PRIVATE ${CMAKE_SOURCE_DIR}/src)
target_link_libraries(global_index_bench PRIVATE fmloc_internal fmt::fmt)
