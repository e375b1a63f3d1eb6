#!/usr/bin/env bash
# Re-resolve the pinned toolchain: every dependency of every extra, newest versions the
# registries serve within pyproject.toml's bounds, frozen into constraints.txt.
#
#   bash scripts/update_pins.sh      # then run the README's test command; commit if it passes
#
# The linters and the type checker are pinned exactly in pyproject.toml's `test` extra (a new
# release of one can fail a clean clone): bump them there, on purpose, before running this.
# torch is installed first at the version this kind of machine holds as a CPU wheel; any other
# version pulls a CUDA build of several GB.
set -euo pipefail
cd "$(dirname "$0")/.."
venv="$(mktemp -d)/venv"
python3 -m venv "$venv"
"$venv/bin/pip" install -q 'torch==2.13.0'
"$venv/bin/pip" install -q uv -e '.[test,learn,gamepad,mujoco,docs]'  # uv: the installer
{
    echo "# Every package's version as the test suite last passed with it (pip constraints)."
    echo "# Written by scripts/update_pins.sh on $(date -u +%Y-%m-%d) with $("$venv/bin/python" --version)."
    echo "# Used by the README's commands and .ci/run: (uv) pip install -c constraints.txt ..."
    "$venv/bin/pip" freeze --all --exclude-editable | grep -v '^-e ' | sed 's/+cpu$//'
} > constraints.txt
rm -rf "$(dirname "$venv")"
echo "constraints.txt: $(grep -vc '^#' constraints.txt) packages pinned"
