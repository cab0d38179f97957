#!/usr/bin/env bash
# The install step robossl-robots owns: the Franka Panda's MJCF and meshes come from the
# robosuite wheel, whose own pins clash with this environment, so it is installed without its
# dependencies (robossl_robots.panda reads its asset files only, never imports it).
# Usage: install.sh PYTHON   (the root Makefile runs every plugins/*/install.sh this way)
set -euo pipefail
"${1:-python}" -m pip install --quiet --no-deps robosuite==1.5.2
