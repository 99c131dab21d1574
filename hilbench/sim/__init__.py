"""hilbench.sim."""
