"""``hilbench node ROLE SCENARIO``: run one bench node as its own process."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from hilbench.cli.common import ScenarioArg, err_console, guarded
from hilbench.constants import ROLES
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
        typer.Argument(help=f"One of: {', '.join(ROLES)}.", metavar="ROLE", show_default=False),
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
    from hilbench.nodes.launcher import resolve_interface
    from hilbench.nodes.runtime import open_node, run_node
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
    # the launcher protocol and the node's life exactly as the launched node processes do them
    n, cpu = open_node(
        role,
        scn,
        interface=iface,
        channel=channel,
        out_dir=out,
        base_dir=base_dir or scenario.parent,
        go_from_stdin=launched,
    )
    try:
        run_node(n, role, out, cpu=cpu)
    except HilbenchError as exc:
        err_console.print(f"[bold red]{role}:[/] {exc}", highlight=False)
        raise typer.Exit(1) from None
    finally:
        n.close()
