#!/usr/bin/env bash
# Installs fmloc from build/ (after scripts/test.sh) into a temporary prefix and builds examples/ as
# a separate project against it with find_package(fmloc), then runs the installed command and the
# examples on the tiny reference model. The exported package must need no other package: fmloc
# links everything privately. Reference data: ../shared, or FMLOC_SHARED_DIR.
set -euo pipefail
cd "$(dirname "$0")/.."
shared="${FMLOC_SHARED_DIR:-$(pwd)/../shared}"
images="$shared/testdata/clip/images"
prefix="$(mktemp -d)"
work="$(mktemp -d)"
trap 'rm -rf "$prefix" "$work"' EXIT

# Only the data path compiled into the library changes with the prefix.
cmake -S . -B build -DCMAKE_INSTALL_PREFIX="$prefix" >/dev/null
cmake --build build
cmake --install build >/dev/null
config="$prefix/lib/cmake/fmloc"
if grep -q "find_dependency" "$config/fmlocConfig.cmake" || grep -q "INTERFACE_LINK_LIBRARIES" "$config"/fmlocTargets*.cmake; then
  echo "test-install: the installed fmloc::fmloc depends on other packages:" >&2
  grep -h "find_dependency\|INTERFACE_LINK_LIBRARIES" "$config"/*.cmake >&2
  exit 1
fi
[ ! -e "$prefix/include/fmloc/synthetic.hpp" ] || { echo "test-install: fmloc_sim's header was installed" >&2; exit 1; }
cmake -S examples -B "$work/examples" -G Ninja -DCMAKE_BUILD_TYPE=Release -DCMAKE_PREFIX_PATH="$prefix" >/dev/null
cmake --build "$work/examples"

mkdir -p "$work/ref"
cp "$images/pillow_hopper.jpg" "$images/pillow_flower.jpg" "$work/ref/"
printf 'image,tx,ty,tz,qx,qy,qz,qw\npillow_hopper.jpg,1,0,0,0,0,0,1\npillow_flower.jpg,2,0,0,0,0,0,1\n' > "$work/ref/poses.csv"
# The installed command finds its data (label lists, room vocabulary) under <prefix>/share/fmloc.
env -u FMLOC_DATA_DIR "$prefix/bin/fmloc" map build --model "$shared/testdata/clip/tiny-a" --sequence "$work/ref" \
  --out "$work/map.sqlite"
out="$("$work/examples/localize_image" "$work/map.sqlite" "$images/pillow_hopper_gray.jpg")"
echo "$out"
grep -q "best reference pillow_hopper.jpg" <<<"$out"
env -u FMLOC_DATA_DIR "$work/examples/build_map" "$shared/testdata/clip/tiny-a" "$work/ref" "$work/example.sqlite"
out="$("$work/examples/localize_frames" "$work/example.sqlite" "$images/pillow_hopper_gray.jpg" "$images/pillow_flower.jpg")"
echo "$out"
grep -q "pillow_hopper_gray.jpg: room .*best reference pillow_hopper.jpg" <<<"$out"
grep -q "pillow_flower.jpg: room .*best reference pillow_flower.jpg" <<<"$out"
# Leave build/ configured as scripts/test.sh configures it.
cmake -S . -B build -UCMAKE_INSTALL_PREFIX >/dev/null
echo "install + find_package(fmloc): ok"
