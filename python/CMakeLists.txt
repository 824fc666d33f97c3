# The Python package's extension module fmloc._fmloc (pybind11), over the public C++ API. In a
# build tree the package is staged in ${CMAKE_BINARY_DIR}/python (PYTHONPATH for the tests);
# python/setup.py builds it with FMLOC_SHARED=OFF, so that the module carries fmloc inside it.
set(PYBIND11_FINDPYTHON ON)
find_package(Python 3 REQUIRED COMPONENTS Interpreter Development.Module)
find_package(pybind11 2.10 CONFIG REQUIRED)

set(FMLOC_PYTHON_PACKAGE ${CMAKE_BINARY_DIR}/python/fmloc)
pybind11_add_module(fmloc_python MODULE src/bindings.cpp src/images.cpp src/results.cpp)
set_target_properties(fmloc_python PROPERTIES OUTPUT_NAME _fmloc LIBRARY_OUTPUT_DIRECTORY ${FMLOC_PYTHON_PACKAGE})
target_include_directories(fmloc_python PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(fmloc_python PRIVATE fmloc fmloc_sim fmt::fmt)

# The pure-Python part beside the module, so that the staged package imports like the installed one.
foreach(file __init__.py __init__.pyi py.typed)
  configure_file(fmloc/${file} ${FMLOC_PYTHON_PACKAGE}/${file} COPYONLY)
endforeach()
