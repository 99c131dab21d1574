"""hilbench.cli."""
