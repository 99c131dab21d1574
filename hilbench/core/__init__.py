"""hilbench.core: the three roles as pure cores, the recorder, the seeded streams and the
builders that make them from a scenario; every mode (sim, bench nodes, replay) runs these."""
