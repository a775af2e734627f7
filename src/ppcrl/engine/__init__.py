"""From validated scenarios to batched arrays, through the compiled kernel, to metrics."""
