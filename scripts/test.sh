#!/usr/bin/env bash
# The whole test suite: set up, lint, type-check, the host tier, the vcan tier (in a VM).
# CI runs exactly this (.ci/run).  Extra arguments go to the host tier's pytest.
#
# Tiers:
#   host  pytest -m "not vcan": everything that runs on this kernel (virtual bus, udp-netns)
#   vcan  pytest -m vcan inside a VM whose kernel has vcan (scripts/vm/run.py), or directly
#         when this machine has vcan0.  In CI (CI=true) a VM that cannot start is a failure;
#         elsewhere the tier is skipped with the reason printed.
# The VM tier is the long pole (a software-emulated guest on one host CPU), so it starts first
# and runs in the background while lint, mypy and the host tier use the other CPU; its output
# is printed when it ends (README, "Test tiers": the timings of both ways).
set -uo pipefail
cd "$(dirname "$0")/.."
fail=0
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
tmp=$(mktemp -d)
tier() {  # tier NAME CMD...: run a pytest tier; its closing line goes to $tmp/NAME.summary
    local name=$1; shift
    local log="$tmp/$name.log" t0=$SECONDS
    echo "== $name tier"
    "$@" 2>&1 | tee "$log"
    local rc=${PIPESTATUS[0]}
    if [ $rc -eq 5 ]; then echo "pytest collected no tests in the $name tier: a failure"; rc=1; fi
    local closing
    closing=$(grep -E "[0-9]+ (passed|failed|skipped|error)" "$log" | tail -n 1 | sed 's/=//g')
    echo "$name tier: ${closing:-no result line} (exit $rc, $((SECONDS - t0)) s)" \
        >"$tmp/$name.summary"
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
# the vcan tier first, in the background (see the top); its exit code goes to vcan.rc
vcan_pid=""
trap 'if [ -n "$vcan_pid" ]; then pkill -TERM -P "$vcan_pid"; fi; exit 130' INT TERM
vcan_tier() {
    if [ -e /sys/class/net/vcan0 ]; then
        tier vcan .venv/bin/pytest -q -m vcan tests/vcan tests/nodes tests/bus/test_backends.py
        return $?
    fi
    # the kernels the install has (compiled: the dev install has numba), loaded in the guest
    # from the cache the host filled just before (the "kernels cache" step: a generic-CPU
    # cache, hilbench/kernels.py; docs/vcan-vm.md, "Compiled kernels"); no plugin autoload in
    # the guest: the tier needs pytest-timeout only, and each plugin costs seconds to import
    # there; vcan1 for the backend check of separate channels
    tier vcan python3 scripts/vm/run.py --vcan vcan0,vcan1 --timeout 4800 -- \
        env PYTEST_DISABLE_PLUGIN_AUTOLOAD=1 .venv/bin/python -m pytest \
        -p timeout -q -p no:cacheprovider --timeout 900 --durations=30 \
        -m vcan tests/vcan tests/nodes tests/bus/test_backends.py
}
# the guest reads this tree over 9p (slowly): without .pyc files every Python process in it
# would compile hilbench and the tests from source, ~12x slower than here
step "bytecode" .venv/bin/python -m compileall -q -j 0 hilbench tests scripts examples
# numba's cache of every kernel the nodes run, filled here once for this CPU (the host tier)
# and for a generic one (the guest, whose emulated CPU is not this one: scripts/vm/run.py
# sets NUMBA_CPU_NAME=generic there), so no test compiles under its timeout and the guest
# loads instead of compiling in each node process under emulation (scripts/warm_kernels.py)
step "kernels cache" .venv/bin/python scripts/warm_kernels.py
step "kernels cache (generic CPU)" env NUMBA_CPU_NAME=generic .venv/bin/python scripts/warm_kernels.py
if [ -e /sys/class/net/vcan0 ] || [ $vm_ready -eq 1 ] || [ "${CI:-}" = "true" ]; then
    echo "== vcan tier: started in the background (printed when it ends)"
    t_vcan=$SECONDS
    (
        vcan_tier
        echo $? >"$tmp/vcan.rc"
    ) >"$tmp/vcan.out" 2>&1 &
    vcan_pid=$!
else
    echo "vcan tier skipped: no VM here (scripts/vm/setup.sh failed); in CI this fails"
fi

step "ruff check" .venv/bin/ruff check .
step "ruff format" .venv/bin/ruff format --check .
step "mypy" .venv/bin/mypy

tier host .venv/bin/pytest -q --durations=30 -m "not vcan" "$@" || fail=1

if [ -n "$vcan_pid" ]; then
    echo "== waiting for the vcan tier ($((SECONDS - t_vcan)) s so far)"
    wait "$vcan_pid"
    cat "$tmp/vcan.out"
    rc=$(cat "$tmp/vcan.rc" 2>/dev/null || echo 1)
    if [ "$rc" -eq 3 ] && [ ! -e /sys/class/net/vcan0 ] && [ "${CI:-}" != "true" ]; then
        echo "vcan tier skipped: the VM could not start here (see above); in CI this fails"
    elif [ "$rc" -ne 0 ]; then
        fail=1
    fi
fi

echo
echo "== summary ($((SECONDS - t_all)) s in all)"
for name in host vcan; do
    [ -f "$tmp/$name.summary" ] && cat "$tmp/$name.summary"
done
rm -rf "$tmp"
exit $fail
