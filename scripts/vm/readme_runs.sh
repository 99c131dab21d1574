#!/bin/sh
# The README's vcan0 command, unmodified, N times in a row; meant for the VM:
#
#   scripts/under_load.sh 2 python3 scripts/vm/run.py --vcan vcan0 --timeout 7200 -- \
#       sh scripts/vm/readme_runs.sh 5 auto python
#
# runs it N times with the kernels the install has (`auto`: compiled when numba imports) and
# then N times with HILBENCH_KERNELS=python, each from the repository root, and prints one
# line per run: exit code, wall seconds, the run directory and its verdict (metrics.json
# `complete`, the deadline misses, safe reactions, counter/CRC rejects and state holds).
# A run's console output goes to RUN_DIR.console (or /tmp when no run directory was made).
# Exits 1 when any run failed. docs/vcan-vm.md, "The README's command under load".
set -u
n=${1:-5}
shift || true
[ $# -gt 0 ] || set -- auto python
fail=0
for kernels in "$@"; do
    for i in $(seq "$n"); do
        log=$(mktemp /tmp/readme-run.XXXXXX)
        t0=$(date +%s)
        if [ "$kernels" = auto ]; then
            env -u HILBENCH_KERNELS .venv/bin/hilbench run scenarios/paper-dlc-120.yaml \
                -i socketcan -c vcan0 >"$log" 2>&1
        else
            HILBENCH_KERNELS="$kernels" .venv/bin/hilbench run scenarios/paper-dlc-120.yaml \
                -i socketcan -c vcan0 >"$log" 2>&1
        fi
        rc=$?
        dt=$(($(date +%s) - t0))
        dir=$(sed -n 's/^run directory: \([^ ]*\).*/\1/p' "$log" | tail -n 1)
        verdict=$(python3 - "$dir" <<'EOF'
import json, sys
from pathlib import Path
d = Path(sys.argv[1]) if sys.argv[1] else None
try:
    m = json.loads((d / "metrics.json").read_text())
except Exception as exc:  # no run directory or no metrics: say so
    print(f"no metrics.json ({type(exc).__name__})")
    raise SystemExit(0)
f = m.get("faults") or {}
print(
    f"complete {m.get('complete')}, tracking mean {m.get('tracking_error_m', {}).get('mean')} m, "
    f"deadline misses {m.get('deadline_misses')}, safe reactions {f.get('safe_reactions')}, "
    f"rejects counter {f.get('rejected_counter')} crc {f.get('rejected_crc')}, "
    f"state holds {f.get('state_holds')}"
)
EOF
)
        if [ -n "$dir" ] && [ -d "$dir" ]; then
            mv "$log" "$dir.console"
            where="$dir"
        else
            where="(no run directory; console $log)"
        fi
        echo "readme_runs: kernels $kernels run $i/$n: exit $rc, $dt s, $where: $verdict"
        if [ $rc -ne 0 ]; then
            fail=1
            tail -n 3 "${dir:+$dir.console}${dir:-$log}" | sed 's/^/    /'
        fi
    done
done
exit $fail
