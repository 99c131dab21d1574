"""``python -m hilbench``."""

from hilbench.cli.app import main

main()
