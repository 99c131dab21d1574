"""``hilbench vcan up``: create and bring up a virtual CAN interface where the kernel allows."""

from __future__ import annotations

import typer

from hilbench.cli.common import FlagCommand, LightGroup, console, err_console
from hilbench.cli.node import ChannelOpt

__all__ = ["vcan_app"]

vcan_app = typer.Typer(
    cls=LightGroup,
    help="Virtual CAN interfaces (vcan0) for the socketcan bus.",
    no_args_is_help=True,
)


@vcan_app.command("up", cls=FlagCommand)
def up(*, channel: ChannelOpt = "vcan0") -> None:
    """Create CHANNEL (type vcan, CAN FD mtu 72) and bring it up; say why not when refused."""
    from hilbench.bus.netns import vcan_up

    res = vcan_up(channel)
    if res.ok:
        console.print(f"[green]{res.reason}[/]")
        return
    err_console.print(f"[bold red]error:[/] {res.reason}", highlight=False, soft_wrap=True)
    raise typer.Exit(1)
