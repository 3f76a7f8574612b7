#!/usr/bin/env bash
# Installs the Debian 12 packages blobtree needs to build and test (root, or sudo). With the
# argument `sanitizers`, also clang with its sanitizer and libFuzzer runtimes and
# llvm-symbolizer, for scripts/test-sanitizers.sh and scripts/fuzz.sh.
set -euo pipefail
packages=(build-essential cmake ccache pkg-config libeigen3-dev libopenvdb-dev libopenmesh-dev
          catch2 nlohmann-json3-dev libcli11-dev libtbb-dev libpng-dev libboost-iostreams-dev)
for group in "$@"; do
    case "$group" in
        sanitizers) packages+=(clang libclang-rt-14-dev llvm) ;;
        *) echo "install-deps.sh: unknown package group '$group' (known: sanitizers)" >&2; exit 2 ;;
    esac
done
missing=()
for p in "${packages[@]}"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
    exit 0
fi
echo "installing: ${missing[*]}" >&2
SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO=sudo; fi
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -q
$SUDO apt-get install -y -q --no-install-recommends "${missing[@]}"
