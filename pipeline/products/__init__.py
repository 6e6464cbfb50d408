"""Reductions of saved runs: per-sigma products, the across-sigma summary, the front, ensemble statistics (the `reduce` and `summarize` stages)."""
