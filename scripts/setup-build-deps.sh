#!/usr/bin/env bash
# Installs what building qdconvert needs beyond the Rust toolchain: a C++ compiler, CMake and
# make, and Open CASCADE's development packages where the distribution has them (Debian 12 and
# Ubuntu: libocct-*-dev, OCCT 7.6 or later), so the first build links the system's OCCT in
# minutes. Where there are none, the first build compiles OCCT 7.8.1 from source with CMake
# (40-90 minutes on two cores). Idempotent.
#
# QDCONVERT_OCCT=source skips the OCCT packages (the build then compiles OCCT from source).
set -euo pipefail
export DEBIAN_FRONTEND=noninteractive
SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO=sudo

need=()
command -v cmake >/dev/null 2>&1 || need+=(cmake)
command -v g++ >/dev/null 2>&1 || need+=(g++)
command -v make >/dev/null 2>&1 || need+=(make)
occt=(libocct-foundation-dev libocct-modeling-data-dev libocct-modeling-algorithms-dev
      libocct-visualization-dev libocct-ocaf-dev libocct-data-exchange-dev)
want_occt=()
if [ "${QDCONVERT_OCCT:-auto}" != source ] && command -v dpkg-query >/dev/null 2>&1; then
  for p in "${occt[@]}"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q 'install ok installed' || want_occt+=("$p")
  done
fi
if [ ${#need[@]} -gt 0 ] || [ ${#want_occt[@]} -gt 0 ]; then
  command -v apt-get >/dev/null 2>&1 || {
    echo "setup-build-deps: install ${need[*]} with your package manager" >&2
    exit 1
  }
  $SUDO apt-get update -qq
  [ ${#need[@]} -eq 0 ] || $SUDO apt-get install -y -qq --no-install-recommends "${need[@]}" >/dev/null
  if [ ${#want_occt[@]} -gt 0 ]; then
    # Only where the distribution has them (apt-cache knows every package of the list).
    if apt-cache show "${want_occt[@]}" >/dev/null 2>&1; then
      $SUDO apt-get install -y -qq --no-install-recommends "${want_occt[@]}" >/dev/null
    else
      echo "setup-build-deps: no Open CASCADE packages here; the first build compiles OCCT from source" >&2
    fi
  fi
fi
