#!/usr/bin/env bash
# Installs the Debian packages that building and testing fmloc need, those that are missing only.
# As root it installs them; as another user it prints the one apt-get line to run as root and
# exits 1, so that a missing package is named here instead of failing later in CMake.
# Packages go in without their Recommends: what a -dev package's CMake or pkg-config files need
# beyond its Depends is listed here (checked in a minimal Debian 12 root, ../shared/tools/fresh-debian).
# With --fuzz it also installs what the fuzz targets need (fuzz/, scripts/fuzz.sh); with --slurm
# what CI's Slurm stage runs (scripts/slurm/ci-check.sh).
set -euo pipefail
packages=(
  build-essential cmake ninja-build pkg-config
  libdnnl-dev                 # oneDNN: the matmul kernels (OpenMP threading, like our own loops)
  ocl-icd-opencl-dev          # OpenCL headers and loader: dnnl-config.cmake requires them (Debian's
                              # oneDNN is built with its GPU runtime; only a Recommends of libdnnl-dev)
  libjpeg62-turbo-dev libpng-dev zlib1g-dev   # decoding as Pillow does; gzip for the BPE file
  libpcre2-dev                # Unicode \p{L} / \p{N} classes for the CLIP tokenizer
  nlohmann-json3-dev libfmt-dev
  libsqlite3-dev              # the map file
  libfaiss-dev                # FAISS (static, with BLAS): k-means and nearest centroids of a map's global index
  libssl-dev                  # SHA-256 of images and model files (OpenSSL's libcrypto)
  libcpp-httplib-dev          # language-model, embedding and Hugging Face hub servers over HTTP(S); fmloc serve
  libtomlplusplus-dev         # --config files
  libzip-dev                  # PyTorch checkpoints (zip archives): Patch-NetVLAD's models
  libopencv-dev               # ORB features, matching and RANSAC (the local-feature score)
  chromium                    # the tests open fmloc report's page in headless Chromium
  libgtest-dev libgmock-dev libbenchmark-dev
  python3-dev pybind11-dev python3-numpy python3-pytest   # the Python package and its tests
  python3-venv python3-setuptools python3-wheel           # pip install ./python into a venv, offline
  python3-opencv              # cv2 in the README's Python example (frames as robot programs read them)
)
if [ "${1:-}" = --fuzz ]; then
  packages+=(
    clang-14                  # the fuzz build's compiler
    libclang-rt-14-dev        # libFuzzer, AddressSanitizer and UBSan runtimes (only a Recommends of clang-14)
  )
fi
if [ "${1:-}" = --slurm ]; then
  packages+=(
    slurm-wlm munge           # slurmctld, slurmd and the client commands; munged, mungekey
  )
fi
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
[ ${#missing[@]} -eq 0 ] && exit 0
if [ "$(id -u)" != 0 ]; then
  echo "fmloc: ${#missing[@]} Debian packages it needs are missing; install them as root, then run this again:" >&2
  echo "apt-get install -y --no-install-recommends ${missing[*]}" >&2
  exit 1
fi
echo "fmloc: installing ${#missing[@]} Debian packages: ${missing[*]}" >&2
export DEBIAN_FRONTEND=noninteractive
apt-get update -qq
apt-get install -y -q --no-install-recommends "${missing[@]}"
