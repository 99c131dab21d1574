"""``hilbench run``: the three-node bench on a CAN bus."""

from __future__ import annotations

import json
from functools import partial
from pathlib import Path
from typing import Annotated, Any

import typer

from hilbench.cli.common import (
    ForceOpt,
    JsonOpt,
    OutOpt,
    QuietOpt,
    ScenarioArg,
    SeedOpt,
    SetOpt,
    console,
    guarded,
    parse_sets,
    seed_and_sets,
)
from hilbench.cli.live import live_view
from hilbench.cli.node import ChannelOpt, check_channel
from hilbench.cli.outdir import default_out, run_name, staged
from hilbench.cli.sim import metrics_table
from hilbench.errors import ConfigError

__all__ = ["parse_bus_kwargs", "run"]

RunInterfaceOpt = Annotated[
    str,
    typer.Option(
        "--interface",
        "-i",
        help="auto, virtual, socketcan, udp-netns, or any python-can interface where the "
        "hardware is real (pcan, kvaser, vector, slcan, gs_usb, ...: realtime only, "
        "--bus-kwargs go to can.Bus).",
    ),
]


def parse_bus_kwargs(items: list[str] | None) -> dict[str, object]:
    """``--bus-kwargs KEY=VALUE`` (repeatable; VALUE read as JSON if it parses, else a
    string) or one JSON object; a bad item is a ConfigError naming it."""
    out: dict[str, object] = {}
    for item in items or []:
        text = item.strip()
        if text.startswith("{"):
            try:
                obj = json.loads(text)
            except ValueError as exc:
                raise ConfigError(
                    f"--bus-kwargs: expected a JSON object, got {item!r} ({exc})"
                ) from None
            if not isinstance(obj, dict):
                raise ConfigError(f"--bus-kwargs: expected a JSON object, got {item!r}")
            out.update(obj)
            continue
        key, sep, raw = text.partition("=")
        if not sep or not key.strip().isidentifier():
            raise ConfigError(
                f"--bus-kwargs: expected KEY=VALUE (e.g. bitrate=500000), got {item!r}"
            )
        try:
            out[key.strip()] = json.loads(raw)
        except ValueError:
            out[key.strip()] = raw
    return out


@guarded
def run(
    scenario: ScenarioArg,
    *,
    out: OutOpt = None,
    seed: SeedOpt = None,
    set_: SetOpt = None,
    interface: RunInterfaceOpt = "auto",
    channel: ChannelOpt = "vcan0",
    external: Annotated[
        list[str] | None,
        typer.Option(
            "--external",
            metavar="NODE",
            help="Leave NODE (vcu) to another process or device on the bus: the bench runs "
            "gateway, SBW/plant and recorder and waits for the VCU's HB_VCU. Realtime: any "
            "VCU, a real ECU too; lockstep: only a software VCU that follows CLK_Tick and "
            "answers CLK_Ack_VCU (a real ECU cannot follow lockstep ticks). Contract: "
            "docs/can.md, 'External VCU'; example: examples/external_vcu.py.",
        ),
    ] = None,
    bus_kwargs: Annotated[
        list[str] | None,
        typer.Option(
            "--bus-kwargs",
            metavar="KEY=VALUE",
            help="Keyword arguments for can.Bus of a python-can hardware interface "
            "(repeatable, or one JSON object), e.g. bitrate=500000 data_bitrate=2000000.",
        ),
    ] = None,
    json_out: JsonOpt = False,
    quiet: QuietOpt = False,
    force: ForceOpt = False,
    ready_timeout: Annotated[
        float,
        typer.Option(
            "--ready-timeout",
            metavar="SECONDS",
            min=1.0,
            help="Longest the nodes may take to start while they make progress (a node "
            "whose CPU time stands still for 30 s fails at once).",
        ),
    ] = 600.0,
) -> None:
    """Run SCENARIO on the bench: VCU, gateway and SBW/plant nodes over CAN.

    With --external vcu the VCU is yours (another process or an ECU on the bus); metrics.json
    then has an external_vcu block (answered and missed periods).

    Writes bus.log (candump -L), trace.csv, metrics.json, scenario.yaml and settings.json
    (the HILBENCH_* environment in effect). Without vcan0 the bench falls back to python-can's
    in-process virtual bus and says so.  On a terminal a live
    view (simulated time, speed, lateral error, delays, latch overwrites, frame rates, deadline
    misses, solver time) is redrawn 4 times a second; --quiet and --json show none.
    """
    from hilbench.bus.bridge import is_python_can_interface
    from hilbench.core.build import build_codec
    from hilbench.live import LiveMonitor
    from hilbench.network.plan import check_network
    from hilbench.nodes import resolve_interface, run_bench
    from hilbench.nodes.launcher import preflight, refuse_bus_timing
    from hilbench.scenario import load_scenario

    kwargs = parse_bus_kwargs(bus_kwargs)
    if not is_python_can_interface(interface):
        check_channel(channel)  # a hardware channel (PCAN_USBBUS1, /dev/ttyACM0) is its own
    sets = parse_sets(set_)
    if external:
        sets = {**sets, "bus.external": list(external)}
    scn = load_scenario(scenario, overrides=seed_and_sets(seed, sets))
    check_network(scn, scenario.parent, scenario_file=str(scenario))  # before any directory
    refuse_bus_timing(scn, str(scenario))  # never drop a user's bus.timing silently
    iface = scn.bus.interface if interface == "auto" else interface
    out_dir = (
        out
        if out is not None
        else default_out(Path("runs") / f"{run_name(scn.name)}-run-{scn.seed}", force=force)
    )
    show = not (quiet or json_out)

    def announce(why: str) -> None:
        if not show:
            return
        if why.startswith("clock."):
            console.print(f"[green]clock:[/] {why}", highlight=False)
        elif why.startswith("socketcan unavailable"):
            console.print(
                f"[yellow]bus:[/] no usable {channel} here, so the bench runs on "
                f"python-can's in-process virtual bus ({why})",
                highlight=False,
            )
        else:
            console.print(f"[green]bus:[/] {why}", highlight=False)

    iface = resolve_interface(iface, channel, announce)
    if scn.bus.external and iface == "virtual":
        raise ConfigError(
            f"--external {','.join(scn.bus.external)}: the virtual bus is in-process and no "
            "other process can join it; use -i socketcan (vcan0), udp-netns or a python-can "
            "hardware interface"
        )
    base_dir = scenario.parent
    preflight(scn, iface, channel, base_dir, kwargs)
    with staged(out_dir, force=force, in_place=True) as stage:  # watch follows its bus.log
        bench = partial(
            run_bench,
            scn,
            out_dir=stage,
            base_dir=base_dir,
            interface=iface,
            channel=channel,
            set_by=sets,
            ready_timeout_s=ready_timeout,
            bus_kwargs=kwargs,
        )
        if not show:
            res = bench(announce=announce)
        else:
            monitor = LiveMonitor(stage, scn, build_codec(scn, base_dir=base_dir))
            with live_view(
                console, monitor, monitor.expected_periods, interface=iface, deferred=True
            ) as view:
                res = bench(announce=announce, progress=view.progress, sidecar=view.sidecar)
    if json_out:
        typer.echo(json.dumps(res.metrics, sort_keys=True, indent=2))
        return
    if show:
        console.print(
            metrics_table(res.metrics, f"{scn.name} ({_bus_label(res)}, {scn.clock.mode})")
        )
        rt = res.metrics.get("realtime")
        if isinstance(rt, dict):
            console.print(realtime_line(rt), highlight=False)
        net = res.metrics.get("network")
        if isinstance(net, dict) and isinstance(net.get("relay"), dict):
            console.print(relay_line(net), highlight=False)
        files = "bus.log, network.log" if (out_dir / "network.log").exists() else "bus.log"
        console.print(f"run directory: [bold]{out_dir}[/] ({files}, trace.csv, metrics.json)")


def _bus_label(res: object) -> str:
    """``virtual bus`` / ``udp-netns bus`` (their channel is hilbench's internal name, e.g.
    ``hilbench-3900-0``, meaningless to a user), else ``socketcan vcan0``, ``pcan PCAN_USBBUS1``."""
    iface = str(getattr(res, "interface", ""))
    if iface in ("virtual", "udp-netns"):
        return f"{iface} bus"
    return f"{iface} {getattr(res, 'channel', '')}".strip()


def relay_line(net: dict[str, Any]) -> str:
    """One line on a realtime run's timed bus: its load and how late the relay put the
    frames on the host bus (docs/network.md, "The realtime bench on the timed bus")."""
    relay, load = net["relay"], net.get("load") or {}
    late = relay.get("late_ms") or {}
    mean = load.get("mean")
    line = (
        f"timed bus: load {'-' if mean is None else f'{mean:.1%}'} mean, "
        f"{net.get('frames')} frames ({net.get('restbus_frames')} restbus); the relay put "
        f"them on the host bus p99 {late.get('p99', 0.0):.2f} ms, max {late.get('max', 0.0):.1f} "
        "ms after their delivery times (network.relay)"
    )
    if relay.get("kept") is False:
        line += (
            f"; NOT KEPT: p99 above {relay.get('kept_bound_ms', 0.0):.1f} ms (a quarter of "
            "Ts x dilation), the delays are the host's as much as the bus's: raise "
            "clock.dilation"
        )
    return line


def realtime_line(rt: dict[str, object]) -> str:
    """One line on a realtime run's deadline misses and who caused them (metrics.json)."""
    verdict = str(rt.get("verdict"))
    style = "green" if verdict == "clean" else "red" if verdict.startswith("bench") else "yellow"
    probe = rt.get("probe")
    worst = 0.0
    if isinstance(probe, dict) and isinstance(probe.get("cpus"), dict):
        for cpu in probe["cpus"].values():
            if isinstance(cpu, dict):
                worst = max(worst, float(cpu.get("max_gap_ms") or 0.0))
    return (
        f"[{style}]realtime: {verdict}[/] (dilation {rt.get('dilation')}; longest host "
        f"stall the probe saw {worst:.1f} ms; metrics.json 'realtime' attributes every miss)"
    )
