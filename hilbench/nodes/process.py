"""One bench node as its own process: ``python -m hilbench.nodes.process ROLE SCENARIO``.

The launcher protocol on stdout/stdin (``READY``, ``GO``, ``PROGRESS``; nodes/runtime.py).
When the node ends -- normally, by an error, or by SIGTERM -- it writes ``node-<role>.json``
(:meth:`~hilbench.nodes.base.Node.report_stats`) into the run directory; an error is one line
on stderr and exit 1.  This entry point imports only what a node needs (not the CLI), so the
four processes of a bench start quickly; ``hilbench node`` is the same for interactive use.
With ``HILBENCH_PROFILE=DIR`` in its environment the node runs under cProfile and writes
``DIR/node-<role>.prof`` (docs/bench.md, "Profiling"; docs/settings.md).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from hilbench.errors import HilbenchError
from hilbench.nodes.context import ROLES
from hilbench.nodes.runtime import open_node, run_node
from hilbench.scenario import load_scenario

__all__ = ["main"]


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
        scn = load_scenario(args.scenario, files_dir=args.base_dir)
        node, cpu = open_node(
            role,
            scn,
            interface=args.interface,
            channel=args.channel,
            out_dir=args.out,
            base_dir=args.base_dir or args.scenario.parent,
        )
    except HilbenchError as exc:
        sys.stderr.write(f"{role}: {exc}\n")
        return 1
    try:
        run_node(node, role, args.out, cpu=cpu)
    except HilbenchError as exc:
        sys.stderr.write(f"{role}: {exc}\n")
        return 1
    finally:
        node.close()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
