"""Files in and out: a run's outputs, OpenSim storage, MJCF and .osim export."""
