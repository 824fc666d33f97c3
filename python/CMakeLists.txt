# The Python package's extension module fmloc._fmloc (pybind11), over the public C++ API. In a
# build tree the package is staged in ${CMAKE_BINARY_DIR}/python (PYTHONPATH for the tests);
# python/setup.py builds it with FMLOC_SHARED=OFF, so that the module carries fmloc inside it.
set(PYBIND11_FINDPYTHON ON)
find_package(Python 3 REQUIRED COMPONENTS Interpreter Development.Module)
find_package(pybind11 2.10 CONFIG REQUIRED)

set(FMLOC_PYTHON_PACKAGE ${CMAKE_BINARY_DIR}/python/fmloc)
pybind11_add_module(fmloc_python MODULE
  src/module.cpp src/common.cpp src/options.cpp src/clip.cpp src/map.cpp src/localize.cpp src/evaluation.cpp
  src/landmarks.cpp src/align.cpp src/patchnetvlad.cpp src/images.cpp src/results.cpp)
set_target_properties(fmloc_python PROPERTIES OUTPUT_NAME _fmloc LIBRARY_OUTPUT_DIRECTORY ${FMLOC_PYTHON_PACKAGE})
target_include_directories(fmloc_python PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(fmloc_python PRIVATE fmloc_internal fmloc_sim fmt::fmt)

# The pure-Python part beside the module, so that the staged package imports like the installed one.
foreach(file __init__.py py.typed)
  configure_file(fmloc/${file} ${FMLOC_PYTHON_PACKAGE}/${file} COPYONLY)
endforeach()
# The type stubs with the option keywords of the module just built (stubgen.py imports it, and so
# numpy; python/tests/test_keywords.py fails when the checked-in fmloc/__init__.pyi disagrees with
# the module). Off: the checked-in stubs are staged as they are (setup.py, whose package takes them).
option(FMLOC_PYTHON_STUBS "write the staged package's stubs from the module after building it" ON)
if(NOT FMLOC_PYTHON_STUBS)
  configure_file(fmloc/__init__.pyi ${FMLOC_PYTHON_PACKAGE}/__init__.pyi COPYONLY)
else()
  add_custom_command(TARGET fmloc_python POST_BUILD
    COMMAND ${CMAKE_COMMAND} -E env PYTHONPATH=${CMAKE_BINARY_DIR}/python
            ${Python_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/stubgen.py ${CMAKE_CURRENT_SOURCE_DIR}/fmloc/__init__.pyi
            --out ${FMLOC_PYTHON_PACKAGE}/__init__.pyi
    COMMENT "fmloc/__init__.pyi: the options tables' keywords from the module"
    VERBATIM)
endif()
