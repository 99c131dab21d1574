"""``python -m hilbench``: the same program as the ``hilbench`` console script."""

from hilbench.cli.app import main

if __name__ == "__main__":
    main()
