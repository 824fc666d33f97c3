"""The README's install with a python3 first on PATH that is not Debian's (pyenv, conda): it names
/usr/bin/python3, and the same command with the bare python3 stops at once with one line naming
/usr/bin/python3 and what that python lacks, instead of pip's "invalid command 'bdist_wheel'"."""
import os
import pathlib
import re
import shutil
import subprocess

import pytest

REPO = pathlib.Path(__file__).resolve().parents[2]


def readme_install():
    """The sh block of the README's "## Python" section (scripts/readme-python-check.sh runs it)."""
    section = re.search(r"^## Python\n(.*?)^## ", (REPO / "README.md").read_text(), re.S | re.M).group(1)
    return re.search(r"^```sh\n(.*?)^```", section, re.S | re.M).group(1).strip()


@pytest.fixture(scope="module")
def pyenv_style(tmp_path_factory):
    """A folder with a python3 like pyenv's first on PATH: its venvs hold none of Debian's site
    packages (no wheel, numpy), as a python3 of another prefix has none of them."""
    if not pathlib.Path("/usr/bin/python3").exists():
        pytest.skip("no /usr/bin/python3")
    bin_dir = tmp_path_factory.mktemp("pyenv") / "bin"
    bin_dir.mkdir()
    wrapper = bin_dir / "python3"
    wrapper.write_text('#!/bin/sh\n'
                       '# pyenv-style: the system site packages are not this python\'s\n'
                       'for a; do shift; [ "$a" = --system-site-packages ] || set -- "$@" "$a"; done\n'
                       'exec /usr/bin/python3 "$@"\n')
    wrapper.chmod(0o755)
    return bin_dir


def run_install(command, cwd, bin_dir):
    env = dict(os.environ, PATH=f"{bin_dir}:{os.environ['PATH']}", PIP_NO_INDEX="1", PIP_DISABLE_PIP_VERSION_CHECK="1")
    env.pop("PYTHONPATH", None)
    return subprocess.run(["bash", "-c", command], cwd=cwd, env=env, capture_output=True, text=True, timeout=300)


def test_the_readme_install_names_debians_python():
    install = readme_install()
    assert install.startswith("/usr/bin/python3 -m venv --system-site-packages .venv && "), install
    assert not re.search(r"(^|[\s;&|])python3\b", install), install  # no bare python3 that PATH picks


def test_a_python_without_the_build_dependencies_stops_with_one_line(pyenv_style, tmp_path):
    # A copy of the package's build files: the checkout's python/ is not written.
    (tmp_path / "python").mkdir()
    for name in ["setup.py", "pyproject.toml"]:
        shutil.copy(REPO / "python" / name, tmp_path / "python" / name)
    bare = readme_install().replace("/usr/bin/python3", "python3")
    done = run_install(bare, tmp_path, pyenv_style)
    assert done.returncode != 0, done.stdout + done.stderr
    output = done.stdout + done.stderr
    assert "bdist_wheel" not in output, output
    lines = [line.strip() for line in output.splitlines() if line.strip().startswith("fmloc: ")]
    assert len(lines) == 1, output
    line = lines[0]
    assert "lacks wheel, numpy" in line, line
    assert "/usr/bin/python3 -m venv --system-site-packages .venv" in line, line
    assert "python3-wheel python3-numpy" in line, line
