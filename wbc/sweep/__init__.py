"""Many runs at once: sweeps over scenarios, overrides, seeds and controllers; the benchmark; the executors they run on."""
