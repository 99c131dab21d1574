#!/usr/bin/env bash
# The whole test suite: set up, lint, type-check, the host tier, the vcan tier (in a VM).
# CI runs exactly this (.ci/run).  Extra arguments go to the host tier's pytest.
#
# Tiers:
#   host  pytest -m "not vcan": everything that runs on this kernel (virtual bus, udp-netns)
#   vcan  pytest -m vcan inside a VM whose kernel has vcan (scripts/vm/run.py), or directly
#         when this machine has vcan0.  In CI (CI=true) a VM that cannot start is a failure;
#         elsewhere the tier is skipped with the reason printed.
set -uo pipefail
cd "$(dirname "$0")/.."
fail=0
summary=()
t_all=$SECONDS
step() {
    local name=$1; shift
    local t0=$SECONDS
    echo "== $name"
    "$@"
    local rc=$?
    echo "== $name: exit $rc in $((SECONDS - t0)) s"
    [ $rc -eq 0 ] || fail=1
    return $rc
}
tier() {  # tier NAME LOGFILE CMD...: run a pytest tier, keep its closing line for the summary
    local name=$1 log=$2; shift 2
    local t0=$SECONDS
    echo "== $name tier"
    "$@" 2>&1 | tee "$log"
    local rc=${PIPESTATUS[0]}
    if [ $rc -eq 5 ]; then echo "pytest collected no tests in the $name tier: a failure"; rc=1; fi
    local closing
    closing=$(grep -E "[0-9]+ (passed|failed|skipped|error)" "$log" | tail -n 1 | sed 's/=//g')
    summary+=("$name tier: ${closing:-no result line} (exit $rc, $((SECONDS - t0)) s)")
    [ $rc -eq 0 ] || fail=1
    return $rc
}

step "setup" bash scripts/setup.sh dev,bench || exit 1
step "test dependencies (apt)" bash scripts/setup_test_deps.sh || fail=1
vm_ready=0
if [ ! -e /sys/class/net/vcan0 ]; then
    before=$fail
    if step "vm setup" bash scripts/vm/setup.sh; then
        vm_ready=1
    elif [ "${CI:-}" != "true" ]; then
        echo "VM setup failed (see above): the VM tests will report it; in CI this fails"
        fail=$before
    fi
fi
step "ruff check" .venv/bin/ruff check .
step "ruff format" .venv/bin/ruff format --check .
step "mypy" .venv/bin/mypy

tmp=$(mktemp -d)
tier host "$tmp/host.log" .venv/bin/pytest -q -m "not vcan" "$@"

if [ -e /sys/class/net/vcan0 ]; then
    tier vcan "$tmp/vcan.log" .venv/bin/pytest -q -m vcan tests/vcan tests/nodes tests/bus/test_backends.py
else
    before=$fail
    if [ $vm_ready -eq 1 ] || [ "${CI:-}" = "true" ]; then
        # pure-Python kernels in the VM: numba would compile them inside a software-emulated
        # guest (minutes per process; docs/benchmarks.md "Session 6"); the tier tests the bus
        tier vcan "$tmp/vcan.log" python3 scripts/vm/run.py --timeout 3000 -- \
            env HILBENCH_KERNELS=python .venv/bin/python -m pytest -q -p no:cacheprovider \
            --timeout 900 -m vcan tests/vcan tests/nodes tests/bus/test_backends.py
        rc=$?
        if [ $rc -eq 3 ] && [ "${CI:-}" != "true" ]; then
            echo "vcan tier skipped: the VM could not start here (see above); in CI this fails"
            fail=$before
        fi
    else
        echo "vcan tier skipped: no VM here (scripts/vm/setup.sh failed); in CI this fails"
    fi
fi

echo
echo "== summary ($((SECONDS - t_all)) s in all)"
for line in "${summary[@]}"; do echo "$line"; done
rm -rf "$tmp"
exit $fail
