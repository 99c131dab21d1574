"""The live panel's bus rows: the load of bus.log and the target angle's latency, with its
histogram drawn in block characters (the figures are hilbench.live.network's)."""

from __future__ import annotations

from hilbench.live.network import NetworkView

__all__ = ["network_rows", "sparkline"]

_BLOCKS = " ▁▂▃▄▅▆▇█"
_DASH = "-"


def _pct(v: float | None) -> str:
    return _DASH if v is None else f"{100 * v:.1f} %"


def _ms(v: float | None) -> str:
    return _DASH if v is None else f"{v:.2f} ms"


def _rate(bps: int) -> str:
    return f"{bps / 1e6:g} Mbit/s" if bps >= 1_000_000 else f"{bps / 1e3:g} kbit/s"


def sparkline(counts: tuple[int, ...]) -> str:
    """One block character per bin, height by count (linear; an empty bin is a space, a bin
    of one count at least the lowest block)."""
    top = max(counts, default=0)
    if top <= 0:
        return ""
    steps = len(_BLOCKS) - 1
    return "".join(_BLOCKS[0 if c == 0 else max(1, round(steps * c / top))] for c in counts)


def network_rows(view: NetworkView | None) -> list[tuple[str, str]]:
    """(label, value) rows of the values block: the bus load and the target angle latency."""
    if view is None:
        return []
    if view.bitrate is None:
        load = "- (no bit rate: bus.timing or the DBC's Baudrate)"
    else:
        rates = _rate(view.bitrate)
        if view.data_bitrate is not None and view.data_bitrate != view.bitrate:
            rates += f" / {_rate(view.data_bitrate)}"
        load = (
            f"{_pct(view.load_last)} now  (mean {_pct(view.load_mean)}, max "
            f"{_pct(view.load_max)}; {view.interval_ms:g} ms windows at {rates})"
        )
    rows = [("bus load", load)]
    if view.latencies:
        rows.append(
            (
                "target angle latency",
                f"p50 {_ms(view.latency_p50_ms)}  p99 {_ms(view.latency_p99_ms)}  max "
                f"{_ms(view.latency_max_ms)}  ({view.latencies} applied)",
            )
        )
        rows.append(
            (
                "  distribution",
                f"{_ms(view.hist_lo_ms)} |{sparkline(view.hist)}| {_ms(view.hist_hi_ms)}",
            )
        )
    else:
        rows.append(("target angle latency", f"{_DASH}  (no command applied yet)"))
    return rows
