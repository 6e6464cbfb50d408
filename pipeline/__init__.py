"""hotspots pipeline: configuration, orchestration and I/O."""

__version__ = "0.1.0"
