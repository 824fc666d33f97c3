#!/usr/bin/env bash
# The README's two commands on a machine that has nothing installed yet, as root and as a normal
# user. Run it in a new minimal Debian 12 root, as root, from the project's folder:
#   ../shared/tools/fresh-debian scripts/fresh-machine-check.sh      (.ci/run does)
# 1. A normal user's ./fmloc demo names the missing packages in one apt-get line and exits 1.
# 2. As root, ./fmloc demo installs the packages, builds and runs.
# 3. That apt-get line, run as root, then leaves nothing missing, and the user's ./fmloc demo and
#    scripts/test.sh pass; so do the install + find_package(fmloc) check and the README's Python
#    install commands and example. (The tests run once, as the user: twice would only cost time.)
# 4. As root, install-deps.sh --slurm and the Slurm check (scripts/slurm/ci-check.sh) pass too.
set -euo pipefail
cd "$(dirname "$0")/.."
[ "$(id -u)" = 0 ] || { echo "fresh-machine-check: run as root (in a fresh root)" >&2; exit 2; }
timed() { local start=$SECONDS; "$@"; echo "fresh-machine-check: '$*' took $((SECONDS - start)) s" >&2; }

id u >/dev/null 2>&1 || useradd -m u
chown -R u "$(pwd)"
set +e
as_user=$(su u -c "./fmloc demo" 2>&1)
status=$?
set -e
echo "$as_user"
line=$(grep -m1 '^apt-get install ' <<<"$as_user" || true)
[ "$status" -ne 0 ] && [ -n "$line" ] && [ -z "$(grep -v '^fmloc: \|^apt-get install ' <<<"$as_user")" ] ||
  { echo "fresh-machine-check: FAILED: a normal user's ./fmloc demo did not stop at one apt-get line (exit $status)" >&2; exit 1; }

timed ./fmloc demo

timed bash -c "$line"
chown -R u "$(pwd)"
su u -c "bash scripts/install-deps.sh" ||
  { echo "fresh-machine-check: FAILED: packages are still missing after '$line'" >&2; exit 1; }
timed su u -c "./fmloc demo && scripts/test.sh"
timed su u -c scripts/test-install.sh
timed su u -c scripts/readme-python-check.sh
timed bash scripts/install-deps.sh --slurm
timed timeout -k 30 300 bash scripts/slurm/ci-check.sh build/fmloc
echo "fresh-machine-check: ok"
