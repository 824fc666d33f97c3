#!/usr/bin/env bash
# Installs fmloc from build/ (after scripts/test.sh) into a temporary prefix and builds examples/ as
# a separate project against it with find_package(fmloc), then runs the installed command and the
# example on the tiny reference model. Reference data: ../shared, or FMLOC_SHARED_DIR.
set -euo pipefail
cd "$(dirname "$0")/.."
shared="${FMLOC_SHARED_DIR:-$(pwd)/../shared}"
prefix="$(mktemp -d)"
work="$(mktemp -d)"
trap 'rm -rf "$prefix" "$work"' EXIT

# Only the data path compiled into the library changes with the prefix.
cmake -S . -B build -DCMAKE_INSTALL_PREFIX="$prefix" >/dev/null
cmake --build build
cmake --install build >/dev/null
cmake -S examples -B "$work/examples" -G Ninja -DCMAKE_BUILD_TYPE=Release -DCMAKE_PREFIX_PATH="$prefix" >/dev/null
cmake --build "$work/examples"

mkdir -p "$work/ref"
cp "$shared/testdata/clip/images/pillow_hopper.jpg" "$shared/testdata/clip/images/pillow_flower.jpg" "$work/ref/"
printf 'image,tx,ty,tz,qx,qy,qz,qw\npillow_hopper.jpg,1,0,0,0,0,0,1\npillow_flower.jpg,2,0,0,0,0,0,1\n' > "$work/ref/poses.csv"
# The installed command finds its data (label lists, room vocabulary) under <prefix>/share/fmloc.
env -u FMLOC_DATA_DIR "$prefix/bin/fmloc" map build --model "$shared/testdata/clip/tiny-a" --sequence "$work/ref" \
  --out "$work/map.sqlite"
out="$("$work/examples/localize_image" "$work/map.sqlite" "$shared/testdata/clip/images/pillow_hopper_gray.jpg")"
echo "$out"
grep -q "best reference pillow_hopper.jpg" <<<"$out"
# Leave build/ configured as scripts/test.sh configures it.
cmake -S . -B build -UCMAKE_INSTALL_PREFIX >/dev/null
echo "install + find_package(fmloc): ok"
