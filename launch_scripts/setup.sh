#!/usr/bin/env bash
# Installs every Debian package POM needs (three.js for the browser view, chromium and its
# WebDriver for the view's browser test among them) and makes the DDS Security
# certificates of the node graph when they are missing (launch_scripts/make_certs.sh
# --if-missing). Idempotent: when everything is present it prints nothing and returns in
# well under a second. `setup.sh --fuzz` adds clang and its libFuzzer runtime
# (tests/fuzz/run_fuzzers.sh, CI).
set -euo pipefail

PACKAGES=(
  build-essential cmake ninja-build ccache pkg-config
  cyclonedds-dev cyclonedds-tools
  libeigen3-dev libopencv-dev libpcl-dev liblcm-dev libyaml-cpp-dev
  libgtest-dev libgmock-dev libbenchmark-dev libsqlite3-dev sqlite3
  nlohmann-json3-dev libcpp-httplib-dev libcli11-dev clang-format
  zlib1g-dev python3 python3-numpy python3-onnx openssl
  libjs-three chromium chromium-driver
)
if [ "${1:-}" = "--fuzz" ]; then PACKAGES+=(clang libclang-rt-dev); fi

missing=()
for p in "${PACKAGES[@]}"; do
  # dpkg-query prints "install ok installed" for a fully installed package.
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done
# The node graph's DDS Security certificates (docs/security.md), made once per user.
make_certs() { "$(dirname "${BASH_SOURCE[0]}")/make_certs.sh" --if-missing >/dev/null; }
if [ ${#missing[@]} -eq 0 ]; then make_certs; exit 0; fi

echo "setup: installing ${#missing[@]} package(s): ${missing[*]}"
SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
export DEBIAN_FRONTEND=noninteractive
apt_opts=(-y -q --no-install-recommends -o DPkg::Lock::Timeout=600)
if ! $SUDO apt-get install "${apt_opts[@]}" "${missing[@]}" >/tmp/pom-setup.log 2>&1; then
  # A fresh machine may have no package lists yet.
  $SUDO apt-get update -q >>/tmp/pom-setup.log 2>&1 || true
  if ! $SUDO apt-get install "${apt_opts[@]}" "${missing[@]}" >>/tmp/pom-setup.log 2>&1; then
    echo "setup: apt-get install failed; last lines of /tmp/pom-setup.log:" >&2
    tail -n 20 /tmp/pom-setup.log >&2
    exit 1
  fi
fi
make_certs
echo "setup: done"
