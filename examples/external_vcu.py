#!/usr/bin/env python3
"""An external VCU for the hilbench bench, written with python-can and cantools only.

It implements the contract of docs/can.md ("External VCU"): announce with HB_VCU, follow the
plant's CLK_Tick (lockstep) or the wall clock (realtime), read the six VEH_* frames of each
sample, send one VCU_TargetAngle per sample (Seq, SendTime, AliveCounter, CRC-8/SAE-J1850
over the E2E data id), answer each SAMPLE tick with CLK_Ack_VCU (lockstep), end at STOP.

The controller is the Stanley law (Thrun et al. 2006, Hoffmann et al. 2007) with yaw-rate
damping and a kinematic curvature feed-forward, on a natural cubic spline through the track's
waypoints (a CSV of x,y; e.g. scenarios/paths/motorway-exit.csv), clipped to the scenario's
steering limits -- the math of hilbench's built-in ``stanley`` without its lateral-
acceleration cap, written again here from the formulas.  The same class also runs *inside*
the bench as a plugin (``controller.kind: plugin``, ``controller.plugin:
external_vcu:plugin`` with examples/ on PYTHONPATH), so a lockstep run with this process as
the VCU gives the same numbers as the in-process run (tests/nodes/test_external_vcu.py).

    # terminal 1: the bench without its VCU (vcan0 or any shared bus)
    hilbench run scenarios/motorway-exit.yaml --external vcu -i socketcan -c vcan0 \\
        --set controller.kind=stanley
    # terminal 2: this VCU
    python examples/external_vcu.py -i socketcan -c vcan0 --path scenarios/paths/motorway-exit.csv

Exit status: 0 after the plant's STOP, 1 when the bench is silent for --timeout seconds or
the bus fails, 2 for bad arguments, 3 after --crash-after (a test of the bench's timeouts).
On exit one JSON line with its counts goes to stdout.
"""

from __future__ import annotations

import argparse
import bisect
import csv
import itertools
import json
import math
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import can
import cantools

# -- the DBC and its E2E profile --------------------------------------------------------------
SAMPLE, RELEASE, START, STOP = 0, 1, 2, 3  # CLK_* Phase
READY, RUNNING = 1, 2  # HB_* State
VCU_NODE_ID = 1
STATE_FRAMES = (
    "VEH_Stamp",
    "VEH_Position",
    "VEH_Heading",
    "VEH_Velocity",
    "VEH_Lateral",
    "VEH_Steering",
)
HEARTBEAT_EVERY = 25  # lockstep: one HB_VCU every 25 ticks, as hilbench's own VCU


def crc8_sae_j1850(data: bytes) -> int:
    """CRC-8/SAE-J1850: poly 0x1D, init 0xFF, no reflection, xorout 0xFF (check 0x4B)."""
    crc = 0xFF
    for byte in data:
        crc ^= byte
        for _ in range(8):
            crc = ((crc << 1) ^ 0x1D) & 0xFF if crc & 0x80 else (crc << 1) & 0xFF
    return crc ^ 0xFF


class Wire:
    """Encode and decode the bench's frames with cantools, with the E2E CRC and counters.

    The CRC is the last byte of every E2E frame, over the message's data id (DBC attribute
    ``E2EDataId``, low byte then high byte) and every other payload byte.  Each message sent
    has its own 4-bit alive counter, +1 per frame, from 0.
    """

    def __init__(self, dbc: Path) -> None:
        self.db = cantools.database.load_file(str(dbc))
        self.alive: dict[str, int] = {}

    def _data_id(self, msg: Any) -> int:
        attr = msg.dbc.attributes.get("E2EDataId") if msg.dbc is not None else None
        return int(attr.value) if attr is not None else int(msg.frame_id)

    def _crc(self, msg: Any, data: bytes) -> int:
        did = self._data_id(msg)
        return crc8_sae_j1850(bytes((did & 0xFF, did >> 8)) + data[:-1])

    def encode(self, name: str, signals: dict[str, Any]) -> can.Message:
        msg = self.db.get_message_by_name(name)
        alive = self.alive.get(name, 0)
        self.alive[name] = (alive + 1) % 16
        values = {**signals, "AliveCounter": alive, "CRC": 0}
        data = bytearray(msg.encode(values, scaling=True, padding=False))
        data[-1] = self._crc(msg, bytes(data))
        brs = msg.dbc.attributes.get("CANFD_BRS") if msg.dbc is not None else None
        return can.Message(
            arbitration_id=msg.frame_id,
            is_extended_id=False,
            is_fd=msg.is_fd,
            bitrate_switch=bool(msg.is_fd and brs is not None and int(brs.value)),
            data=bytes(data),
        )

    def decode(self, frame: can.Message) -> tuple[str, dict[str, Any]] | None:
        """(name, signals) of a frame of ours with a good CRC; None otherwise."""
        if frame.is_error_frame or frame.is_remote_frame or frame.is_extended_id:
            return None
        try:
            msg = self.db.get_message_by_frame_id(frame.arbitration_id)
        except KeyError:
            return None
        data = bytes(frame.data)
        if len(data) != msg.length or data[-1] != self._crc(msg, data):
            return None
        return msg.name, dict(msg.decode(data, decode_choices=False, scaling=True))


# -- the controller -----------------------------------------------------------------------------
class Path2D:
    """A natural cubic spline y(x) through waypoints (x increasing); linear beyond the ends."""

    def __init__(self, points: Sequence[Sequence[float]]) -> None:
        xs = [float(p[0]) for p in points]
        ys = [float(p[1]) for p in points]
        n = len(xs)
        if n < 3 or any(b <= a for a, b in itertools.pairwise(xs)):
            raise ValueError("expected at least 3 waypoints with increasing x")
        h = [xs[i + 1] - xs[i] for i in range(n - 1)]
        m = [0.0] * n  # second derivatives; natural: 0 at both ends (Thomas algorithm)
        diag, rhs = [0.0] * n, [0.0] * n
        for i in range(1, n - 1):
            diag[i] = 2.0 * (h[i - 1] + h[i])
            rhs[i] = 6.0 * ((ys[i + 1] - ys[i]) / h[i] - (ys[i] - ys[i - 1]) / h[i - 1])
        for i in range(2, n - 1):
            w = h[i - 1] / diag[i - 1]
            diag[i] -= w * h[i - 1]
            rhs[i] -= w * rhs[i - 1]
        for i in range(n - 2, 0, -1):
            m[i] = (rhs[i] - h[i] * m[i + 1]) / diag[i]
        self.xs, self.ys, self.h, self.m = xs, ys, h, m

    def _seg(self, x: float) -> tuple[int, float]:
        i = min(max(bisect.bisect_right(self.xs, x) - 1, 0), len(self.xs) - 2)
        return i, x - self.xs[i]

    def _slope(self, i: int, t: float) -> float:
        h, m, ys = self.h[i], self.m, self.ys
        b = (ys[i + 1] - ys[i]) / h - h * (2.0 * m[i] + m[i + 1]) / 6.0
        return b + m[i] * t + (m[i + 1] - m[i]) / (2.0 * h) * t * t

    def eval(self, x: float) -> tuple[float, float, float]:
        """(y, heading, curvature) at x (m, rad, 1/m)."""
        if x < self.xs[0] or x > self.xs[-1]:
            end = 0 if x < self.xs[0] else len(self.xs) - 1
            i, t = (0, 0.0) if end == 0 else (len(self.xs) - 2, self.h[-1])
            s = self._slope(i, t)
            return self.ys[end] + s * (x - self.xs[end]), math.atan(s), 0.0
        i, t = self._seg(x)
        h, m, ys = self.h[i], self.m, self.ys
        b = (ys[i + 1] - ys[i]) / h - h * (2.0 * m[i] + m[i + 1]) / 6.0
        y = ys[i] + b * t + m[i] / 2.0 * t * t + (m[i + 1] - m[i]) / (6.0 * h) * t**3
        s = self._slope(i, t)
        curv = m[i] + (m[i + 1] - m[i]) * t / h
        return y, math.atan(s), curv / (1.0 + s * s) ** 1.5


class Stanley:
    """Stanley at the front axle, + k_yaw (v kappa - r) + wheelbase x kappa, then the rate
    limit ``du_max`` (rad per period) and the angle limit ``u_max`` (rad)."""

    def __init__(
        self,
        path: Path2D,
        *,
        lf: float,
        lr: float,
        u_max: float,
        du_max: float,
        k: float = 1.0,
        k_soft: float = 1.0,
        k_yaw: float = 0.1,
    ) -> None:
        self.path, self.lf, self.wheelbase = path, lf, lf + lr
        self.u_max, self.du_max = u_max, du_max
        self.k, self.k_soft, self.k_yaw = k, k_soft, k_yaw
        self.last = 0.0

    def reset(self) -> None:
        self.last = 0.0

    def step(self, state: Any, feedback: Any = None) -> float:
        """The angle for ``state`` (attributes x, y, psi, vx, vy, r; SI, ground frame)."""
        xf = state.x + self.lf * math.cos(state.psi)
        yf = state.y + self.lf * math.sin(state.psi)
        y_ref, theta, kappa = self.path.eval(xf)
        e = (y_ref - yf) * math.cos(theta)
        v = math.hypot(state.vx, state.vy)
        heading_error = (theta - state.psi + math.pi) % (2.0 * math.pi) - math.pi
        raw = heading_error + math.atan2(self.k * e, self.k_soft + v)
        raw += self.k_yaw * (v * kappa - state.r) + self.wheelbase * kappa
        step = min(max(raw - self.last, -self.du_max), self.du_max)
        self.last = min(max(self.last + step, -self.u_max), self.u_max)
        return self.last


def plugin(ctx: Any) -> Stanley:
    """The same controller in-process: a hilbench plugin factory (docs/plugins.md).

    The path is the scenario's waypoints (``track.kind: waypoints``); the limits and the
    wheelbase come from the scenario, as the command line gives them to the external VCU.
    """
    points = ctx.scenario.track.waypoints if ctx.scenario is not None else None
    if not points:
        raise ValueError("external_vcu:plugin needs track.kind waypoints")
    return Stanley(
        Path2D(points),
        lf=ctx.model.lf,
        lr=ctx.model.lr,
        u_max=ctx.u_max_rad,
        du_max=ctx.du_max_rad_per_s * ctx.ts,
    )


def read_path(path: Path) -> Path2D:
    """Waypoints x,y from a CSV ('#' comments and a header line allowed)."""
    points = []
    with path.open(encoding="utf-8", newline="") as fh:
        for row in csv.reader(line for line in fh if not line.lstrip().startswith("#")):
            try:
                points.append((float(row[0]), float(row[1])))
            except (ValueError, IndexError):
                if points:
                    raise ValueError(f"{path}: expected x,y numbers, got {row}") from None
    return Path2D(points)


# -- the VCU on the bus -------------------------------------------------------------------------
class State:
    """One sample: the six VEH_* frames with the same alive counter."""

    def __init__(self, s: dict[str, dict[str, Any]]) -> None:
        self.stamp_us = int(s["VEH_Stamp"]["SampleTime"])
        self.t = self.stamp_us * 1e-6
        self.x, self.y = float(s["VEH_Position"]["X"]), float(s["VEH_Position"]["Y"])
        self.psi = float(s["VEH_Heading"]["Psi"])
        self.vx = float(s["VEH_Velocity"]["Vx"])
        self.vy, self.r = float(s["VEH_Lateral"]["Vy"]), float(s["VEH_Lateral"]["YawRate"])
        self.delta = float(s["VEH_Steering"]["Delta"])


class CrashedError(Exception):
    """--crash-after: the VCU stops here, as a crashed one would (exit 3)."""


class ExternalVcu:
    def __init__(self, bus: can.BusABC, wire: Wire, ctl: Stanley, args: argparse.Namespace):
        self.bus, self.wire, self.ctl, self.args = bus, wire, ctl, args
        self.parts: dict[int, dict[str, dict[str, Any]]] = {}  # alive counter -> frames
        self.fresh: State | None = None
        self.last_stamp = -1
        self.seq = 0
        self.last_angle = 0.0
        self.counts = {"samples": 0, "commands": 0, "holds": 0, "dropped": 0, "ticks": 0}
        ids = [wire.db.get_message_by_name(n).frame_id for n in ("CLK_Tick", *STATE_FRAMES)]
        bus.set_filters([{"can_id": i, "can_mask": 0x7FF, "extended": False} for i in ids])

    def send(self, name: str, signals: dict[str, Any]) -> None:
        self.bus.send(self.wire.encode(name, signals))

    def heartbeat(self, state: int) -> None:
        self.send("HB_VCU", {"State": state, "DeadlineMisses": 0})

    def command(self, angle: float, stamp_us: int) -> None:
        self.send(
            "VCU_TargetAngle",
            {"TargetAngle": angle, "Seq": self.seq % 65536, "SendTime": stamp_us % 2**32},
        )
        self.seq += 1
        self.last_angle = angle
        self.counts["commands"] += 1

    def take(self, name: str, sig: dict[str, Any]) -> None:
        """Collect a state frame; a complete, newer sample becomes ``fresh``."""
        parts = self.parts.setdefault(int(sig["AliveCounter"]), {})
        parts[name] = sig
        if len(parts) == len(STATE_FRAMES):
            st = State(self.parts.pop(int(sig["AliveCounter"])))
            if st.stamp_us > self.last_stamp:
                self.last_stamp = st.stamp_us
                self.fresh = st
                self.counts["samples"] += 1

    def recv(self, timeout: float) -> tuple[str, dict[str, Any]] | None:
        frame = self.bus.recv(timeout)
        return None if frame is None else self.wire.decode(frame)

    def announce(self) -> None:
        """HB_VCU (READY) every 100 ms until the plant's START tick."""
        end, beat = time.monotonic() + self.args.timeout, 0.0
        while time.monotonic() < end:
            if time.monotonic() >= beat:
                self.heartbeat(READY)
                beat = time.monotonic() + 0.1
            got = self.recv(0.02)
            if got is None:
                continue
            name, sig = got
            if name == "CLK_Tick" and sig["Phase"] == START and sig["TickIndex"] == 0:
                return
            if name in STATE_FRAMES:
                self.take(name, sig)
        raise TimeoutError(f"no START from the bench within {self.args.timeout:g} s")

    def compute(self, state: State) -> float:
        return self.ctl.step(state)

    def drop(self) -> bool:
        n = self.args.drop_every
        return bool(n) and self.counts["samples"] % n == 0

    def run_lockstep(self) -> None:
        self.send("CLK_Ack_VCU", {"TickIndex": 0, "NodeId": VCU_NODE_ID, "Phase": START})
        k, end = 0, time.monotonic() + self.args.timeout
        while True:
            got = self.recv(0.2)
            if got is None:
                if time.monotonic() > end:
                    raise TimeoutError(f"no CLK_Tick {k} within {self.args.timeout:g} s")
                continue
            name, sig = got
            if name in STATE_FRAMES:
                self.take(name, sig)
                continue
            if name != "CLK_Tick" or sig["TickIndex"] != k % 2**32:
                continue
            if sig["Phase"] == STOP:
                return
            if sig["Phase"] != SAMPLE:
                continue  # RELEASE ticks are the gateway's; a VCU does not answer them
            end = time.monotonic() + self.args.timeout
            self.counts["ticks"] += 1
            if self.args.crash_after and self.counts["ticks"] > self.args.crash_after:
                raise CrashedError  # a VCU that dies mid-run (tests the bench's timeout)
            if self.fresh is not None:
                st, self.fresh = self.fresh, None
                angle = self.compute(st)
                if not self.drop():
                    self.command(angle, st.stamp_us)
                else:
                    self.counts["dropped"] += 1
            else:  # no new sample: repeat the last command under a new Seq
                self.command(self.last_angle, round(k * self.args.ts * 1e6))
                self.counts["holds"] += 1
            if k % HEARTBEAT_EVERY == 0:
                self.heartbeat(RUNNING)
            self.send("CLK_Ack_VCU", {"TickIndex": k % 2**32, "NodeId": VCU_NODE_ID, "Phase": 0})
            k += 1

    def run_realtime(self) -> None:
        t0, dil = time.time(), self.args.dilation
        beat, end = 0.0, time.monotonic() + self.args.timeout
        while True:
            if time.monotonic() >= beat:
                self.heartbeat(RUNNING)
                beat = time.monotonic() + 0.1
            got = self.recv(0.005)
            if got is not None:
                name, sig = got
                end = time.monotonic() + self.args.timeout
                if name == "CLK_Tick" and sig["Phase"] == STOP:
                    return
                if name in STATE_FRAMES:
                    self.take(name, sig)
            elif time.monotonic() > end:
                raise TimeoutError(f"no frame from the bench within {self.args.timeout:g} s")
            if self.fresh is not None:
                st, self.fresh = self.fresh, None
                if self.args.crash_after and self.counts["samples"] > self.args.crash_after:
                    raise CrashedError
                angle = self.compute(st)
                if self.drop():
                    self.counts["dropped"] += 1
                    continue
                now_s = (time.time() - t0) / dil  # bench time: since START, / dilation
                self.command(angle, round(now_s * 1e6))


def _kwargs(items: Sequence[str]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for item in items:
        key, sep, raw = item.partition("=")
        if not sep or not key:
            raise SystemExit(f"external_vcu: --bus-kwarg: expected KEY=VALUE, got {item!r}")
        try:
            out[key] = json.loads(raw)
        except ValueError:
            out[key] = raw
    return out


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("-i", "--interface", required=True, help="python-can interface")
    ap.add_argument("-c", "--channel", required=True, help="python-can channel")
    ap.add_argument("--bus-kwarg", action="append", default=[], metavar="KEY=VALUE")
    ap.add_argument("--dbc", type=Path, default=Path(__file__).parents[1] / "dbc/hilbench.dbc")
    ap.add_argument("--path", type=Path, required=True, help="waypoints CSV (x,y)")
    ap.add_argument("--mode", choices=("lockstep", "realtime"), default="lockstep")
    ap.add_argument("--ts", type=float, default=0.02, help="Ts, s (the scenario's ts_s)")
    ap.add_argument("--dilation", type=float, default=1.0, help="realtime: clock.dilation")
    ap.add_argument("--u-max-deg", type=float, default=10.0)
    ap.add_argument("--du-max", type=float, default=0.296, help="rad/s")
    ap.add_argument("--lf", type=float, default=1.016)
    ap.add_argument("--lr", type=float, default=1.562)
    ap.add_argument("--timeout", type=float, default=60.0, help="bench silent this long: exit 1")
    ap.add_argument("--drop-every", type=int, default=0, help="test: skip every Nth command")
    ap.add_argument("--crash-after", type=int, default=0, help="test: die after N samples")
    args = ap.parse_args(argv)
    try:
        wire = Wire(args.dbc)
        ctl = Stanley(
            read_path(args.path),
            lf=args.lf,
            lr=args.lr,
            u_max=math.radians(args.u_max_deg),
            du_max=args.du_max * args.ts,
        )
    except (OSError, ValueError, cantools.database.UnsupportedDatabaseFormatError) as exc:
        sys.stderr.write(f"external_vcu: {exc}\n")
        return 2
    opts = {"fd": True, **_kwargs(args.bus_kwarg)}
    if args.interface == "udp_multicast":
        opts["hop_limit"] = 1  # only ever inside a private network namespace (docs/can.md)
    try:
        bus = can.Bus(interface=args.interface, channel=args.channel, **opts)
    except Exception as exc:
        sys.stderr.write(f"external_vcu: cannot open {args.interface} {args.channel}: {exc}\n")
        return 1
    vcu = ExternalVcu(bus, wire, ctl, args)
    code = 0
    try:
        vcu.announce()
        vcu.run_lockstep() if args.mode == "lockstep" else vcu.run_realtime()
    except (TimeoutError, can.CanError) as exc:
        sys.stderr.write(f"external_vcu: {exc}\n")
        code = 1
    except CrashedError:
        sys.stderr.write(f"external_vcu: stopped after {args.crash_after} (--crash-after)\n")
        code = 3
    finally:
        bus.shutdown()
        sys.stdout.write(json.dumps(vcu.counts, sort_keys=True) + "\n")
        sys.stdout.flush()
    return code


if __name__ == "__main__":
    raise SystemExit(main())
