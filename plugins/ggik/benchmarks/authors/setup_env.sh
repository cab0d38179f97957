#!/usr/bin/env bash
# Build a separate virtual environment that runs the GGIK authors' own code, for the
# benchmarks in this folder to time beside ours. Nothing of theirs enters this repository:
# their three repositories are cloned at pinned commits into the environment's folder and
# put on its path, without their (unpinnable, git+ssh) dependency lists; the packages their
# imports need are installed by name instead.
#
#   bash plugins/ggik/benchmarks/authors/setup_env.sh [VENV]      # default /tmp/ggik-authors
#
# AUTHORS_REPOS=DIR takes the repositories from DIR/<name> (clones or bare git folders of
# generative-graphik, graphIK, liegroups) instead of their GitHub URLs.
set -euo pipefail

VENV=${1:-/tmp/ggik-authors}
PYTHON=${PYTHON:-python3}
# The commits measured in plugins/ggik/docs/benchmarks/authors.md: generative-graphik main,
# graphIK and liegroups on the branch generative_ik that generative-graphik's setup.py names.
declare -A COMMITS=(
  [generative-graphik]=9263453cc7e1df506e57370d6558eca5aeb4b998
  [graphIK]=8467d2f51c67153dd48a7dc9b72ce5c94d111fd6
  [liegroups]=020c9a3a1bde511a3ad5febeee9dd201146a5b02
)

"$PYTHON" -m venv "$VENV"
PIP="$VENV/bin/pip"
"$PIP" install -q "torch==2.13.0" torch-geometric "networkx==2.8.7" numpy scipy pandas \
  future tqdm lxml pycollada pillow six trimesh
# urdfpy's own requirements pin networkx 2.2 and an old numpy; its code needs neither.
"$PIP" install -q --no-deps urdfpy

# What is installed of each repository: its setup.py and package, for graphIK without the
# meshes of robots other than the Panda (whose URDF urdfpy loads with its meshes).
declare -A PATHS=(
  [generative-graphik]="setup.py generative_graphik"
  [graphIK]="setup.py graphik :(exclude)graphik/robots/urdfs/meshes|graphik/robots/urdfs/meshes/panda_arm"
  [liegroups]="setup.py liegroups"
)
mkdir -p "$VENV/src"
for name in generative-graphik graphIK liegroups; do
  git_dir="$VENV/src/$name.git"
  if [ ! -d "$git_dir" ]; then
    source="${AUTHORS_REPOS:+$AUTHORS_REPOS/$name}"
    git clone -q --bare "${source:-https://github.com/utiasSTARS/$name.git}" "$git_dir"
  fi
  dest="$VENV/src/$name"
  rm -rf "$dest" && mkdir -p "$dest"
  IFS='|' read -ra parts <<< "${PATHS[$name]}"
  for part in "${parts[@]}"; do
    # shellcheck disable=SC2086  # the pathspecs are words
    git -C "$git_dir" archive "${COMMITS[$name]}" -- $part 2>/dev/null | tar -x -C "$dest"
  done
done
# On the path as their source trees (generative_graphik has no top-level __init__.py, so
# its setup.py's find_packages would install only its utils).
site=$("$VENV/bin/python" -c "import sysconfig; print(sysconfig.get_paths()['purelib'])")
printf '%s\n' "$VENV/src/generative-graphik" "$VENV/src/graphIK" "$VENV/src/liegroups" \
  > "$site/ggik-authors-src.pth"
"$VENV/bin/python" "$(dirname "$0")/numpy_aliases.py" --check
echo "authors' environment ready: $VENV/bin/python"
