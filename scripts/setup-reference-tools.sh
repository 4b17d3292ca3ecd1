#!/usr/bin/env bash
# Installs the reference tools the tests compare against, from the package registries:
# Python packages into a virtual environment outside the checkout, FreeCAD from Debian.
# Idempotent; prints the interpreter path on its last line.
set -euo pipefail
VENV="${QDCONVERT_VENV:-$HOME/.cache/qdconvert-venv}"
if [ ! -x "$VENV/bin/python" ]; then
  python3 -m venv "$VENV"
fi
"$VENV/bin/python" -m pip install --quiet --upgrade pip
"$VENV/bin/python" -m pip install --quiet -r "$(dirname "$0")/reference-requirements.txt"
if [ "${QDCONVERT_NO_FREECAD:-0}" != 1 ] && ! command -v freecadcmd >/dev/null 2>&1; then
  export DEBIAN_FRONTEND=noninteractive
  SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO=sudo
  $SUDO apt-get update -qq
  $SUDO apt-get install -y -qq --no-install-recommends freecad >/dev/null
fi
echo "$VENV/bin/python"
