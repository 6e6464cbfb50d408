"""What work costs: the grind-time benchmark, this machine's stored speed and the cost model."""
