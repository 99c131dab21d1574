#!/usr/bin/env bash
# Create .venv and install hilbench (idempotent; fast when nothing changed).
#   bash scripts/setup.sh             # what `hilbench run` / `hilbench sim` need
#   bash scripts/setup.sh dev,bench   # plus the test, lint and benchmark tools (scripts/test.sh)
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PYTHON:-python3}
extras=${1:-}
if [ ! -x .venv/bin/python ]; then
    "$PY" -m venv .venv
fi
stamp=".venv/.hilbench-installed-${extras:-base}"
if [ ! -f "$stamp" ] || [ pyproject.toml -nt "$stamp" ]; then
    .venv/bin/python -m pip install -q --upgrade pip
    if [ -n "$extras" ]; then
        .venv/bin/python -m pip install -q -e ".[$extras]"
    else
        .venv/bin/python -m pip install -q -e .
    fi
    touch "$stamp"
fi
