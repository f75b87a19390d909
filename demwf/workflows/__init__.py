"""Many runs: run directories, sweeps, charts, the benchmark, the automatic choices, studies."""
