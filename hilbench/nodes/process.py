"""One bench node as its own process: ``python -m hilbench.nodes.process ROLE SCENARIO``.

The launcher protocol on stdout/stdin: the node prints ``READY <role>`` once its bus is open,
the plant waits for ``GO`` on stdin, then prints ``PROGRESS <k> <n>`` every 10 periods.  When
the node ends -- normally, by an error, or by SIGTERM -- it writes ``node-<role>.json`` (its
:func:`~hilbench.nodes.launcher.node_stats`) into the run directory; an error is one line on
stderr and exit 1.  This entry point imports only what a node needs (not the CLI), so the
four processes of a bench start quickly; ``hilbench node`` is the same for interactive use.
"""

from __future__ import annotations

import argparse
import json
import sys
import threading
from pathlib import Path
from typing import Any

from hilbench.bus.factory import open_bus
from hilbench.errors import HilbenchError
from hilbench.nodes.launcher import ROLES, make_node, node_stats
from hilbench.scenario import load_scenario

__all__ = ["main"]


def _say(*words: str) -> None:
    sys.stdout.write(" ".join(words) + "\n")
    sys.stdout.flush()


def _wait_go(go: threading.Event) -> None:
    for line in sys.stdin:
        if line.strip() == "GO":
            go.set()
            return


def _progress(k: int, n: int, _state: object) -> None:
    if k % 10 == 0 or k == n:
        _say("PROGRESS", str(k), str(n))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m hilbench.nodes.process")
    ap.add_argument("role", choices=ROLES)
    ap.add_argument("scenario", type=Path)
    ap.add_argument("--interface", required=True)
    ap.add_argument("--channel", required=True)
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--base-dir", type=Path, default=None)
    args = ap.parse_args(argv)
    role: str = args.role
    try:
        scn = load_scenario(args.scenario)
        bus = open_bus(args.interface, args.channel)
    except HilbenchError as exc:
        sys.stderr.write(f"{role}: {exc}\n")
        return 1
    go = threading.Event()
    extra: dict[str, Any] = {}
    if role == "plant":
        extra["go"] = go
        extra["progress"] = _progress
        threading.Thread(target=_wait_go, args=(go,), daemon=True).start()
    node = None
    try:
        node = make_node(
            role,
            scn,
            bus,
            out_dir=args.out,
            base_dir=args.base_dir or args.scenario.parent,
            channel_name=args.channel,
            on_ready=lambda: _say("READY", role),
            **extra,
        )
        node.run()
    except HilbenchError as exc:
        sys.stderr.write(f"{role}: {exc}\n")
        return 1
    finally:
        if node is not None:
            (args.out / f"node-{role}.json").write_text(
                json.dumps(node_stats(node), sort_keys=True), encoding="utf-8"
            )
            node.close()
        else:
            bus.shutdown()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
