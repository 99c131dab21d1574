"""hilbench.nodes."""
