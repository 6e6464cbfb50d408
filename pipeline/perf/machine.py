"""This machine's speed, stored by ``hotspots bench --save`` and read by the cost model (pipeline/perf/cost.py).

A machine is named by its CPU: the ``model name`` and the ``flags`` of ``/proc/cpuinfo`` (the instruction
sets decide which vector code Numba generates) and the number of cores this process may use.  Its figures
live in one small JSON file per machine, ``$XDG_CACHE_HOME/hotspots/machine-<key>.json`` (``~/.cache`` when
``XDG_CACHE_HOME`` is unset), so that a shared home directory serves several machines, each with its own
figures.  Standard library only: ``hotspots check-config`` and the Snakefile read it without Numba.
"""
from __future__ import annotations

import hashlib
import json
import os
import platform
import time
from pathlib import Path

#: the keys of a stored calibration, and what they mean (written by :func:`save`)
FIGURES = {
    "grind_ns": "CPU ns per cell, step and realization of the solve, per model.flow",
    "job_fixed_cpu_s": "CPU s of a chunk job that do not grow with it (start-up, imports, Numba cache loading)",
    "output_ns_per_value": "CPU ns per saved frame value (labelling and the NetCDF write)",
}


def _cpuinfo() -> dict:
    info = {}
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if ":" in line:
                    k, v = line.split(":", 1)
                    info.setdefault(k.strip(), v.strip())
    except OSError:
        pass
    return info


def cpu_model() -> str:
    return _cpuinfo().get("model name") or platform.processor() or platform.machine()


def cores() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        return os.cpu_count() or 1


def machine_key() -> str:
    """16 hex digits of sha256(CPU model, CPU flags, cores)."""
    info = _cpuinfo()
    text = "\0".join((cpu_model(), " ".join(sorted(info.get("flags", "").split())), str(cores())))
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def calibration_file(key: str | None = None) -> Path:
    base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "hotspots"
    return base / f"machine-{key or machine_key()}.json"


def load() -> tuple[dict | None, str]:
    """(this machine's stored figures or None, a note saying where they come from or why there are none)."""
    path = calibration_file()
    if not path.exists():
        return None, f"no `hotspots bench --save` on this machine ({cpu_model()}, {cores()} cores) in {path.parent}"
    try:
        data = json.loads(path.read_text())
        grind = data["grind_ns"]
        if not all(isinstance(v, (int, float)) and v > 0 for v in grind.values()):
            raise ValueError("grind_ns")
        for key in ("job_fixed_cpu_s", "output_ns_per_value"):
            if not isinstance(data[key], (int, float)) or data[key] < 0:
                raise ValueError(key)
    except (OSError, ValueError, KeyError, TypeError, AttributeError) as e:
        return None, f"{path}: unreadable calibration ({type(e).__name__}: {e}); run `hotspots bench --save` again"
    return data, f"`hotspots bench --save` of {data.get('saved', '?')} on this machine ({path})"


def save(figures: dict, bench: dict | None = None) -> Path:
    """Write this machine's figures (the keys of :data:`FIGURES`) atomically; return the file."""
    missing = set(FIGURES) - set(figures)
    if missing:
        raise ValueError(f"calibration without {', '.join(sorted(missing))}")
    path = calibration_file()
    data = {"machine": machine_key(), "cpu": cpu_model(), "cores": cores(),
            "saved": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()), **figures,
            "meaning": FIGURES, "bench": bench}
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_text(json.dumps(data, indent=1) + "\n")
    tmp.replace(path)
    return path
