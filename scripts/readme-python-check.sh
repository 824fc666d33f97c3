#!/usr/bin/env bash
# The README's Python section, as written: its install command (a venv in .venv, pip install of
# ./python, offline) and its example, on the office of the test photos. Run from the checkout;
# scripts/fresh-machine-check.sh runs it in a new Debian 12 root after the test suite.
set -euo pipefail
cd "$(dirname "$0")/.."
# The fenced block of a language that follows "## Python" in README.md.
block() { awk -v lang="$1" '/^## /{python = ($0 == "## Python")} python && $0 == "```" lang {on = 1; next}
                            on && /^```/ {exit} on' README.md; }
install=$(block sh)
example=$(block python)
[ -n "$install" ] && [ -n "$example" ] || { echo "readme-python-check: README.md has no Python section blocks" >&2; exit 1; }
rm -rf .venv office office.fmloc
/usr/bin/python3 examples/python/office_of_test_photos.py office
echo "+ $install" >&2
bash -c "$install"
echo "+ the README's Python example" >&2
.venv/bin/python -c "$example"
rm -rf .venv office office.fmloc
