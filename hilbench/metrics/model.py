"""The typed model of metrics.json (docs/metrics.md), and the one function that builds it.

``hilbench sim``, ``hilbench run`` and ``hilbench replay`` all write a :class:`RunMetrics`.
The sections only one of them has are optional: None means the key is absent from the JSON
(a value field that may be null, e.g. ``solver_ms.mean``, is written as null).  ``hilbench
schema --metrics`` prints the JSON schema.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, ClassVar

from pydantic import (
    BaseModel,
    ConfigDict,
    SerializationInfo,
    SerializerFunctionWrapHandler,
    model_serializer,
)

__all__ = [
    "BusMetrics",
    "DelaySummary",
    "ErrorStats",
    "FaultCounts",
    "LatencySummary",
    "LoadSummary",
    "NetworkMetrics",
    "RunMetrics",
    "SectionMetrics",
    "SolverTimes",
    "SteeringStats",
    "TauRecovery",
    "build_run_metrics",
]


class _Block(BaseModel):
    """A block of metrics.json: no unknown keys; the fields in ``_omit_if_none`` are
    optional sections, left out of the JSON when None."""

    model_config = ConfigDict(extra="forbid", frozen=True)
    _omit_if_none: ClassVar[frozenset[str]] = frozenset()

    @model_serializer(mode="wrap")
    def _drop_absent(
        self, handler: SerializerFunctionWrapHandler, info: SerializationInfo
    ) -> dict[str, Any]:
        out: dict[str, Any] = handler(self)
        for key in self._omit_if_none:
            if out.get(key, 0) is None:
                del out[key]
        return out


class ErrorStats(_Block):
    """Mean absolute value, peak |e|, RMS and signed mean of one error (None when empty)."""

    mean: float | None
    peak: float | None
    rms: float | None
    signed_mean: float | None


class SteeringStats(_Block):
    """Steering increments per step (rad): RMS and peak of du, RMS of d2u."""

    du_rms: float | None
    du_peak: float | None
    d2u_rms: float | None


class SectionMetrics(_Block):
    """The tracking error (mean/peak/rms/signed_mean, m) and the rest of one track section."""

    mean: float | None
    peak: float | None
    rms: float | None
    signed_mean: float | None
    samples: int
    s0_m: float
    s1_m: float
    yaw_rate_mean: float | None
    yaw_rate_peak: float | None
    yaw_rate_rms: float | None
    sideslip_mean: float | None
    sideslip_peak: float | None
    sideslip_rms: float | None
    du_rms: float | None
    du_peak: float | None
    d2u_rms: float | None


class DelaySummary(_Block):
    """Count, mean, min, p50, p99 and max of a delay (s)."""

    count: int
    mean: float | None
    min: float | None
    p50: float | None
    p99: float | None
    max: float | None


class SolverTimes(_Block):
    """Wall-clock solve time per controller step (ms); null with ``--reproducible``."""

    mean: float | None
    p50: float | None
    p99: float | None
    max: float | None


class FaultCounts(_Block):
    """The ``faults`` block (docs/faults.md); None: not known (e.g. a node died)."""

    injected: dict[str, int]
    rejected_crc: int
    rejected_counter: int
    safe_reactions: int
    command_fallbacks: int | None
    state_holds: int | None


class BusMetrics(_Block):
    """What bus.log held (a bench run or a replay); the bench adds interface, clock, nodes."""

    _omit_if_none = frozenset({"interface", "clock", "bridge", "nodes"})

    frames: int
    foreign_frames: int
    crc_errors: int
    counter_errors: int
    truncated_lines: int
    frames_by_name: dict[str, int]
    interface: str | None = None
    clock: str | None = None
    bridge: dict[str, Any] | None = None
    nodes: dict[str, dict[str, Any]] | None = None


class LoadSummary(_Block):
    """Bus load (0-1) over the fixed windows: mean, p99 and max (None without a window)."""

    mean: float | None
    p99: float | None
    max: float | None


class LatencySummary(_Block):
    """Queueing + arbitration + wire time of one message (ms): p50, p99 and max."""

    p50: float | None
    p99: float | None
    max: float | None


class RelayMetrics(_Block):
    """A realtime run's relay (docs/network.md, "The realtime bench on the timed bus"): the
    frames the nodes handed it and it put on the host bus, host-bus sends it retried on a full
    transmit queue, its thread's scheduling, how late each frame went out against its
    delivery time (ms; what the host's scheduling adds), how long after each send it read the
    frame (``intake_ms``), whether that lateness stayed within a quarter of a sample period
    at p99 (``kept``, against ``kept_bound_ms`` of wall time) and what stopped it, if
    anything."""

    frames_in: int
    frames_out: int
    send_retries: int
    sched: str
    late_ms: LatencySummary
    intake_ms: LatencySummary | None = None
    kept: bool | None = None
    kept_bound_ms: float | None = None
    send_ms: LatencySummary | None = None
    wake_ms: LatencySummary | None = None
    cpu_s: float | None = None
    error: str | None


class NetworkMetrics(_Block):
    """The bus with timing of its own (docs/network.md): its rates, the load over fixed
    windows of ``window_ms``, what crossed it and each message's latency (the restbus's
    together under ``restbus``)."""

    bitrate: float
    data_bitrate: float
    bit_error_rate: float
    window_ms: float
    windows: int
    load: LoadSummary
    frames: int
    restbus_frames: int
    error_frames: int
    arbitration_waits: int
    queue_drops: int
    bus_off: int
    latency_ms: dict[str, LatencySummary]
    relay: RelayMetrics | None = None


class TauRecovery(_Block):
    """Commands whose delay was recovered from the log, and the worst error against the drawn."""

    commands: int
    max_abs_error_s: float | None


class RunMetrics(_Block):
    """metrics.json of one run (docs/metrics.md)."""

    _omit_if_none = frozenset(
        {
            "complete",
            "failure",
            "relaxations",
            "controller_guard",
            "bus",
            "tau_recovery",
            "external_vcu",
            "realtime",
            "network",
        }
    )

    controller: str
    seed: int
    track: str
    ts_s: float
    kernels: str
    samples: int
    nonfinite_samples: int
    tracking_error_m: ErrorStats
    yaw_rate_error_rad_s: ErrorStats
    sideslip_error_rad: ErrorStats
    steering: SteeringStats
    delay_s: DelaySummary
    effective_delay_s: DelaySummary
    solver_ms: SolverTimes
    solver_calls: int
    solver_failures: int
    overwritten_commands: int
    deadline_misses: int
    sections: dict[str, SectionMetrics]
    faults: FaultCounts
    complete: bool | None = None
    """False for a run that ended early (then ``failure`` says why); absent in a replay."""
    failure: str | None = None
    relaxations: int | None = None
    """hilbench sim only: times the controller relaxed its constraints."""
    controller_guard: dict[str, Any] | None = None
    bus: BusMetrics | None = None
    tau_recovery: TauRecovery | None = None
    external_vcu: dict[str, Any] | None = None
    realtime: dict[str, Any] | None = None
    """A realtime bench run: every deadline miss attributed (docs/bench.md)."""
    network: NetworkMetrics | None = None
    """The bus's own timing (``bus.timing`` set); absent when it is off."""

    def as_dict(self) -> dict[str, object]:
        """The JSON-ready dict (absent sections left out), as :func:`write_metrics_json` takes."""
        return self.model_dump(mode="python")


def build_run_metrics(
    accumulated: Mapping[str, object],
    *,
    faults: Mapping[str, object],
    complete: bool | None = None,
    failure: str | None = None,
    controller: str | None = None,
    deadline_misses: int | None = None,
    relaxations: int | None = None,
    controller_guard: Mapping[str, object] | None = None,
    bus: Mapping[str, object] | None = None,
    tau_recovery: Mapping[str, object] | None = None,
    external_vcu: Mapping[str, object] | None = None,
    realtime: Mapping[str, object] | None = None,
    network: Mapping[str, object] | None = None,
) -> RunMetrics:
    """The run's :class:`RunMetrics`: ``accumulated`` (:meth:`MetricsAccumulator.result`) with
    the sections the caller has; ``controller`` and ``deadline_misses`` replace the
    accumulator's when given."""
    given = {
        "faults": faults,
        "complete": complete,
        "failure": failure,
        "controller": controller,
        "deadline_misses": deadline_misses,
        "relaxations": relaxations,
        "controller_guard": controller_guard,
        "bus": bus,
        "tau_recovery": tau_recovery,
        "external_vcu": external_vcu,
        "realtime": realtime,
        "network": network,
    }
    data = {**accumulated, **{k: v for k, v in given.items() if v is not None}}
    return RunMetrics.model_validate(data)
