"""Builds the fmloc package's extension module with CMake from the checkout this folder is in.

The module is the C++ library linked statically into fmloc/_fmloc*.so (FMLOC_SHARED=OFF), so the
package needs no libfmloc.so at run time; the shipped data files (label lists, BPE vocabulary) go
into fmloc/data, where the engine looks beside the module. CMake's build folder is build-python/
at the checkout's root, so a second install rebuilds only what changed.
Set CMAKE_ARGS for extra CMake options (for example -DCMAKE_CXX_FLAGS=-march=native).
"""
import importlib.util
import os
import re
import shlex
import shutil
import subprocess
import sys
import sysconfig
from pathlib import Path


def missing_build_dependencies():
    """What this interpreter lacks of the build's dependencies: (what, Debian 12's package) pairs.

    A python3 that is not Debian's (pyenv, conda) has none of the system's site packages; pip would
    fail late and obscurely ("invalid command 'bdist_wheel'")."""
    missing = [(module, package) for module, package in [("setuptools", "python3-setuptools"),
                                                          ("wheel", "python3-wheel"), ("numpy", "python3-numpy")]
               if importlib.util.find_spec(module) is None]
    if importlib.util.find_spec("pybind11") is None and not Path("/usr/lib/cmake/pybind11").is_dir():
        missing.append(("pybind11", "pybind11-dev"))
    if not (Path(sysconfig.get_paths()["include"]) / "Python.h").exists():
        missing.append(("Python.h", "python3-dev"))
    return missing


MISSING = missing_build_dependencies() if __name__ == "__main__" else []  # setuptools runs setup.py as __main__
if MISSING:
    sys.exit(f"fmloc: {getattr(sys, '_base_executable', sys.executable)} lacks {', '.join(m for m, _ in MISSING)}; "
             f"install with Debian's python (apt install python3-venv {' '.join(p for _, p in MISSING)}): "
             "/usr/bin/python3 -m venv --system-site-packages .venv && .venv/bin/pip install --no-build-isolation ./python")

from setuptools import Extension, setup  # noqa: E402
from setuptools.command.build_ext import build_ext

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent  # the checkout: CMakeLists.txt, src/, include/, data/


def cmake_version():
    """fmloc's version, from project(fmloc VERSION x.y.z): fmloc.__version__ is the C++ one."""
    text = (ROOT / "CMakeLists.txt").read_text()
    match = re.search(r"project\(fmloc\s+VERSION\s+([0-9.]+)", text)
    if not match:
        sys.exit(f"{ROOT / 'CMakeLists.txt'}: no project(fmloc VERSION ...) line")
    return match.group(1)


class CMakeBuild(build_ext):
    def build_extension(self, ext):
        build = ROOT / "build-python"
        configure = [
            "cmake", "-S", str(ROOT), "-B", str(build), "-G", "Ninja", "-DCMAKE_BUILD_TYPE=Release",
            "-DFMLOC_SHARED=OFF", "-DFMLOC_BUILD_TESTS=OFF", "-DFMLOC_BUILD_BENCH=OFF", "-DFMLOC_PYTHON=ON",
            # The package ships the checked-in stubs (the tests check them against the module), and an
            # isolated build environment may have no numpy to import the module with.
            "-DFMLOC_PYTHON_STUBS=OFF",
            f"-DPython_EXECUTABLE={sys.executable}",
        ] + shlex.split(os.environ.get("CMAKE_ARGS", ""))
        subprocess.run(configure, check=True)
        subprocess.run(["cmake", "--build", str(build), "--target", "fmloc_python"], check=True)

        module = Path(self.get_ext_fullpath(ext.name))
        module.parent.mkdir(parents=True, exist_ok=True)
        built = build / "python" / "fmloc" / module.name
        if not built.exists():
            sys.exit(f"{built}: CMake built no module of this name (is {sys.executable} the Python CMake found?)")
        shutil.copyfile(built, module)
        data = module.parent / "data"
        shutil.rmtree(data, ignore_errors=True)
        shutil.copytree(ROOT / "data", data)


setup(
    version=cmake_version(),
    ext_modules=[Extension("fmloc._fmloc", sources=[])],
    cmdclass={"build_ext": CMakeBuild},
)
