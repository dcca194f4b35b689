"""Speed benchmarks (``make bench``); figures are recorded in BENCHMARKS.md."""
