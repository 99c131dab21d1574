"""The live view's bus rows (hilbench.live.network, hilbench.cli.live_network): a missing bit
rate, no command yet, the histogram's blocks, and the rates' wording."""

from __future__ import annotations

import can
import pytest

from hilbench.bus.domain import LatchParts
from hilbench.bus.messages import SbwStatus, SbwStatusEcho, SbwStatusMailbox
from hilbench.cli.live_network import network_rows, sparkline
from hilbench.live.network import HIST_BINS, LiveNetwork


def _parts(sent: float, arrived: float, *, fresh: bool = True) -> LatchParts:
    return LatchParts(
        status=SbwStatus(latched_s=arrived, seq=1, fresh=fresh),
        echo=SbwStatusEcho(seq=1, sent_s=sent),
        mailbox=SbwStatusMailbox(seq=1, arrived_s=arrived),
    )


def test_no_bit_rate_no_load_and_no_command_yet() -> None:
    net = LiveNetwork(None)
    net.frame(can.Message(timestamp=1.0, arbitration_id=0x10, data=b"\x01"))
    rows = dict(network_rows(net.view()))
    assert rows["bus load"].startswith("- (no bit rate")
    assert rows["target angle latency"] == "-  (no command applied yet)"
    assert network_rows(None) == []


def test_only_fresh_commands_count_and_the_histogram_spans_them() -> None:
    net = LiveNetwork((500_000, 500_000))
    for i in range(100):
        net.latch(_parts(0.0, 0.001 * (i % 10)))
    net.latch(_parts(0.0, 5.0, fresh=False))  # a held command: not counted again
    net.latch(_parts(1.0, 0.5))  # a negative difference (a wrapped stamp): not counted
    v = net.view()
    assert v.latencies == 100 and sum(v.hist) == 100 and len(v.hist) == HIST_BINS
    assert v.hist_lo_ms == 0.0 and v.hist_hi_ms == v.latency_max_ms == pytest.approx(9.0)
    rows = dict(network_rows(v))
    assert "500 kbit/s windows" not in rows["bus load"]
    assert rows["bus load"].startswith("- now")  # no frame yet
    assert rows["  distribution"].startswith("0.00 ms |") and rows["  distribution"].endswith(
        "| 9.00 ms"
    )


def test_sparkline_heights() -> None:
    assert sparkline(()) == "" and sparkline((0, 0)) == ""
    line = sparkline((0, 1, 50, 100))
    assert line[0] == " " and line[1] == "▁" and line[3] == "█" and len(line) == 4


def test_frames_the_load_cannot_count_are_counted_apart() -> None:
    net = LiveNetwork((500_000, 500_000))
    for t in (1.0, float("nan"), float("inf"), 1e300, 1.05):
        net.frame(can.Message(timestamp=t, arbitration_id=0x10, data=b"\x01"))
    net.frame(can.Message(timestamp=2.0, is_error_frame=True))
    v = net.view()
    assert net.uncounted == 3  # NaN, inf, the error frame
    assert net.meter is not None and net.meter.frames == 3
    assert v.load_mean is not None and v.load_mean < 1e-200  # 1e300: a huge span, still a number
