"""Rules over the whole project: the layers, one default everywhere, the benchmark script."""
