"""Helpers shared by the flow verification tests: run a verification config, measure fronts and plateaus."""
from functools import lru_cache
from pathlib import Path

import numpy as np

from pipeline.config import load_config
from pipeline.run.simulate import deterministic_dataset

VERIFICATION = Path(__file__).resolve().parents[1] / "configs" / "verification"


def config(name, **overrides):
    sets = [f"{k.replace('__', '.')}={v}" for k, v in overrides.items()]
    return load_config(VERIFICATION / f"{name}.yaml", sets)


@lru_cache(maxsize=None)
def run(name, **overrides):
    """Deterministic run of configs/verification/<name>.yaml with ``a__b=value`` overrides (cached)."""
    return deterministic_dataset(config(name, **overrides))


def crossing(x, profile, level):
    """Right-most position where ``profile`` crosses ``level``, linearly interpolated between cells."""
    above = (profile - level) > 0
    idx = np.where(above[:-1] != above[1:])[0]
    if idx.size == 0:
        return np.nan
    i = idx.max()
    f = (level - profile[i]) / (profile[i + 1] - profile[i])
    return x[i] + f * (x[i + 1] - x[i])


def front_speed(ds, var, level, t_min):
    """Least-squares speed of the ``level`` crossing of ``var`` over output times t >= t_min."""
    t = ds.t.values
    sel = t >= t_min
    pos = np.array([crossing(ds.x.values, ds[var].values[:, k], level) for k in np.where(sel)[0]])
    return np.polyfit(t[sel], pos, 1)[0]
