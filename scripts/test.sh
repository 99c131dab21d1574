#!/usr/bin/env bash
# The whole test suite: set up, lint, type-check, run the tests.  CI runs exactly this.
set -uo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh || { echo "setup failed"; exit 1; }
fail=0
step() {
    local name=$1; shift
    local t0=$SECONDS
    echo "== $name"
    "$@"
    local rc=$?
    if [ "$name" = "pytest" ] && [ $rc -eq 5 ]; then
        echo "pytest collected no tests: that is a failure"; rc=1
    fi
    echo "== $name: exit $rc in $((SECONDS - t0)) s"
    [ $rc -eq 0 ] || fail=1
}
step "ruff check" .venv/bin/ruff check .
step "ruff format" .venv/bin/ruff format --check .
step "mypy" .venv/bin/mypy
step "pytest" .venv/bin/pytest -q "$@"
exit $fail
