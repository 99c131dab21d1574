"""``hilbench node ROLE SCENARIO``: run one bench node as its own process."""

from __future__ import annotations

import json
import threading
from pathlib import Path
from typing import Annotated, Any

import typer

from hilbench.cli.common import NODE_ROLES, ScenarioArg, err_console, guarded
from hilbench.errors import ConfigError, HilbenchError

__all__ = ["ChannelOpt", "InterfaceOpt", "check_channel", "node"]

_IFNAMSIZ = 16


def check_channel(channel: str) -> None:
    """A channel name that can be a Linux network interface (the kernel's ``dev_valid_name``:
    1..15 characters, not ``.`` or ``..``, no ``/``, ``:`` or white space); else ConfigError."""
    bad = (
        not channel
        or len(channel.encode("utf-8", "surrogateescape")) >= _IFNAMSIZ
        or channel in (".", "..")
        or any(c in "/:" or c.isspace() or not c.isprintable() for c in channel)
    )
    if bad:
        raise ConfigError(
            f"--channel: expected an interface name (1-15 characters, no '/', ':' or spaces), "
            f"got {channel!r}"
        )


InterfaceOpt = Annotated[
    str,
    typer.Option(
        "--interface", "-i", help="python-can interface: auto, virtual, socketcan or udp-netns."
    ),
]
ChannelOpt = Annotated[str, typer.Option("--channel", "-c", help="CAN channel (vcan0).")]


@guarded
def node(
    role: Annotated[
        str,
        typer.Argument(
            help=f"One of: {', '.join(NODE_ROLES)}.", metavar="ROLE", show_default=False
        ),
    ],
    scenario: ScenarioArg,
    *,
    interface: InterfaceOpt = "auto",
    channel: ChannelOpt = "vcan0",
    out: Annotated[Path, typer.Option("--out", "-o", help="Run directory.")] = Path("."),
    base_dir: Annotated[
        Path | None,
        typer.Option(
            "--base-dir", help="Directory that relative scenario file references start from."
        ),
    ] = None,
    launched: Annotated[
        bool,
        typer.Option(
            "--launched", hidden=True, help="Started by hilbench run: wait for GO on stdin."
        ),
    ] = False,
) -> None:
    """Run one node (vcu, gateway, plant or recorder) on a CAN bus until the plant's STOP.

    Start the vcu, gateway and recorder first; the plant starts the run. Prints READY when its
    bus is open.
    """
    from hilbench.bus.factory import open_bus
    from hilbench.nodes.launcher import ROLES, make_node, node_stats, resolve_interface
    from hilbench.scenario import load_scenario

    if role not in ROLES:
        raise ConfigError(f"role: expected one of {', '.join(ROLES)}, got {role!r}")
    check_channel(channel)
    scn = load_scenario(scenario)
    iface = resolve_interface(interface, channel, err_console.print)
    if iface == "virtual":
        raise ConfigError(
            "--interface: the virtual bus is in-process; use `hilbench run` for it, or "
            "socketcan / udp-netns for a node of its own"
        )
    out.mkdir(parents=True, exist_ok=True)
    # the launcher protocol (READY, PROGRESS, GO) and the process set-up (lockstep CPU,
    # realtime tuning) exactly as the launched node processes do them
    from hilbench.nodes.affinity import pin_lockstep
    from hilbench.nodes.process import _progress, _say, _wait_go, tune_realtime

    cpu = pin_lockstep(role) if scn.clock.mode == "lockstep" else None
    bus = open_bus(iface, channel)

    go = threading.Event()
    extra: dict[str, Any] = {}
    if role == "plant":
        extra["go"] = go
        extra["progress"] = _progress
    n = make_node(
        role,
        scn,
        bus,
        out_dir=out,
        base_dir=base_dir or scenario.parent,
        channel_name=channel,
        on_ready=lambda: _say("READY", role),
        **extra,
    )
    if role == "plant":
        if launched:
            threading.Thread(target=_wait_go, args=(go,), daemon=True).start()
        else:
            go.set()
    rt = tune_realtime(n, role) if scn.clock.mode == "realtime" else None
    try:
        n.run()
    except HilbenchError as exc:
        err_console.print(f"[bold red]{role}:[/] {exc}", highlight=False)
        raise typer.Exit(1) from None
    finally:
        stats = node_stats(n)
        if cpu is not None:
            stats["lockstep_cpu"] = cpu
        if rt is not None:
            stats["realtime"] = rt
        (out / f"node-{role}.json").write_text(json.dumps(stats, sort_keys=True), encoding="utf-8")
        n.close()
