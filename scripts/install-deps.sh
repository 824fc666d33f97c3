#!/usr/bin/env bash
# Installs every Debian package that building and testing fmloc needs. Idempotent; run as root.
set -euo pipefail
packages=(
  build-essential cmake ninja-build pkg-config
  libdnnl-dev                 # oneDNN: the matmul kernels (OpenMP threading, like our own loops)
  libjpeg62-turbo-dev libpng-dev zlib1g-dev   # decoding as Pillow does; gzip for the BPE file
  libpcre2-dev                # Unicode \p{L} / \p{N} classes for the CLIP tokenizer
  nlohmann-json3-dev libfmt-dev
  libsqlite3-dev              # the map file
  libssl-dev                  # SHA-256 of images and model files (OpenSSL's libcrypto)
  libcpp-httplib-dev          # language-model, embedding and Hugging Face hub servers over HTTP(S)
  libtomlplusplus-dev         # --config files
  libopencv-dev               # ORB features, matching and RANSAC (the local-feature score)
  chromium                    # the tests open fmloc report's page in headless Chromium
  libgtest-dev libgmock-dev libbenchmark-dev
)
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq
  apt-get install -y -q --no-install-recommends "${missing[@]}"
fi
