"""The simulation of a run: the MuJoCo plant, the step engine, the runner, the per-step recorder and the run metrics."""
