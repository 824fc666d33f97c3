# The examples build inside fmloc's tree and, as a project of their own, against an installed
# fmloc (cmake -S examples -B build-examples -DCMAKE_PREFIX_PATH=<prefix>): what CI checks. fmloc
# needs nothing but fmloc::fmloc; localize_frames reads its frames with OpenCV, as robot programs do.
cmake_minimum_required(VERSION 3.25)
project(fmloc_examples LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT TARGET fmloc::fmloc)
  find_package(fmloc REQUIRED)
endif()
find_package(OpenCV 4 REQUIRED COMPONENTS core imgcodecs)
add_executable(localize_image localize_image.cpp)
target_link_libraries(localize_image PRIVATE fmloc::fmloc)
add_executable(build_map build_map.cpp)
target_link_libraries(build_map PRIVATE fmloc::fmloc)
add_executable(localize_frames localize_frames.cpp)
target_link_libraries(localize_frames PRIVATE fmloc::fmloc opencv_core opencv_imgcodecs)
