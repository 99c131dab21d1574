"""Entry point of a bench node process: ``python -m hilbench.node_main ROLE SCENARIO ...``.

The same as ``python -m hilbench.nodes.process`` (whose ``main`` it runs), minus one import a
node never uses: python-can's ``can.io`` imports its MF4 reader/writer, which imports asammdf
(and with it pandas) whenever asammdf is installed -- about a third of a node's start-up CPU
(measured: 1.8 -> 1.3 s user for ``import hilbench.nodes.process``), multiplied under
software emulation, in each of the four processes, before the node can say READY.  Marking
``asammdf`` absent in ``sys.modules`` before python-can is imported makes python-can skip its
MF4 support (it catches the ImportError), as on a base install.  The mark must come before
``hilbench.nodes`` is imported (that package imports python-can), which is why this module
lives outside it.  Only node processes run it; nothing else in them reads or writes MF4.
"""

from __future__ import annotations

import sys

sys.modules.setdefault("asammdf", None)  # type: ignore[arg-type]

from hilbench.nodes.process import main  # noqa: E402 (after the mark above, on purpose)

if __name__ == "__main__":
    raise SystemExit(main())
