"""psph benchmarks: throughput, run time against error, specialisation savings (python -m benchmarks).

Installed with psph (a top-level package beside it) and run from a checkout as they are; `psph bench`
runs `python -m benchmarks`."""

# `psph bench` checks for this, so that it never runs another distribution's top-level `benchmarks`
PSPH_BENCHMARKS = True
