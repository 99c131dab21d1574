#!/usr/bin/env bash
# Guest-side smoke check and timings of the vcan VM; run it through the runner:
#   python3 scripts/vm/run.py -- bash scripts/vm/probe.sh
# Prints one "probe: name value" line per check; exits non-zero if a check fails.
set -u
cd "$(dirname "${BASH_SOURCE[0]}")/../.."
PY=$PWD/.venv/bin/python
fail=0
now() { date +%s.%N; }
since() { awk -v a="$1" -v b="$(now)" 'BEGIN { printf "%.2f", b - a }'; }
check() {  # check NAME COMMAND...: print "probe: NAME ok|FAILED"
    local name=$1
    shift
    if "$@" >/dev/null 2>&1; then echo "probe: $name ok"; else echo "probe: $name FAILED"; fail=1; fi
}

echo "probe: kernel $(uname -r), cpus $(nproc), uptime $(cut -d' ' -f1 /proc/uptime) s"
check vcan0-up ip link show up dev vcan0

log=$(mktemp)
timeout 10 candump -L vcan0 >"$log" &
dump=$!
sleep 1
cansend vcan0 123#DEADBEEF
sleep 1
kill "$dump" 2>/dev/null
wait "$dump" 2>/dev/null
check candump+cansend grep -q 'vcan0 123#DEADBEEF' "$log"
echo "probe: candump-log $(cat "$log")"

t=$(now)
"$PY" -c pass
echo "probe: python-startup $(since "$t") s"
for i in 1 2; do
    t=$(now)
    "$PY" -c "import numpy, can, cantools, osqp" || fail=1
    echo "probe: import-numpy-can-cantools-osqp#$i $(since "$t") s"
done
# python-can imports asammdf (MF4 logs) eagerly when it is installed: time it without.
t=$(now)
"$PY" -c "import sys; sys.modules['asammdf'] = None; import numpy, can, cantools, osqp" || fail=1
echo "probe: import-without-asammdf $(since "$t") s"

t=$(now)
"$PY" - <<'PY' || fail=1
import time

import can

with can.Bus(interface="socketcan", channel="vcan0") as tx, can.Bus(
    interface="socketcan", channel="vcan0"
) as rx:
    t0 = time.perf_counter()
    tx.send(can.Message(arbitration_id=0x123, data=b"\xde\xad\xbe\xef", is_extended_id=False))
    msg = rx.recv(timeout=5.0)
    dt = (time.perf_counter() - t0) * 1e3
    ok = msg is not None and msg.arbitration_id == 0x123 and bytes(msg.data) == b"\xde\xad\xbe\xef"
    print(f"probe: python-can-send-recv {'ok' if ok else 'FAILED'} ({dt:.1f} ms)")
    raise SystemExit(0 if ok else 1)
PY
echo "probe: python-can-script $(since "$t") s"

t=$(now)
"$PY" -c "
import time
t = time.perf_counter(); x = 0
for i in range(10**6): x += i
print(f'probe: loop-1e6 {time.perf_counter() - t:.2f} s')
import numpy as np
a = np.random.default_rng(0).random((200, 200)); t = time.perf_counter()
for _ in range(20): a @ a
print(f'probe: matmul-200x200x20 {time.perf_counter() - t:.3f} s')
over = []
for _ in range(50):
    t = time.perf_counter(); time.sleep(0.01); over.append(time.perf_counter() - t - 0.01)
over.sort()
print(f'probe: sleep-10ms-overshoot median {over[25]*1e3:.1f} ms max {over[-1]*1e3:.1f} ms')
"
exit "$fail"
