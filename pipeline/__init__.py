"""hotspots pipeline: configuration, orchestration and I/O."""
import hashlib
import os
from pathlib import Path

__version__ = "0.1.0"


def _numba_cache_dir() -> str:
    """A Numba cache folder keyed by a hash of every solver source file.

    Numba's own cache invalidates a function only when *its* file changes, not when a kernel it inlines
    from another file does; keying the folder by all of solver/ makes a stale kernel impossible.
    Numba writes cache files atomically, so concurrent workflow jobs can share the folder.
    """
    src = Path(__file__).resolve().parents[1] / "solver"
    h = hashlib.sha256()
    for f in sorted(src.glob("*.py")):
        h.update(f.name.encode())
        h.update(f.read_bytes())
    base = Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "hotspots"
    return str(base / f"numba-{h.hexdigest()[:16]}")


if "NUMBA_CACHE_DIR" not in os.environ:
    os.environ["NUMBA_CACHE_DIR"] = _numba_cache_dir()
