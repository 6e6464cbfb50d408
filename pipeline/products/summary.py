"""The across-sigma summary (``hotspots summarize``): the scalar and per-threshold products of every sigma
stacked along ``sigma`` (design.md 5); the per-sigma products come from pipeline.products.reduce."""
from __future__ import annotations

import xarray as xr

from ..errors import BadInput
from ..run.netcdf import global_attrs

SUMMARY_EXCLUDE_DIMS = {"x", "t", "probe_T_grid", "front_T_grid", "tau_point", "realization_ok", "offset", "failed",
                        "runaway_time_point", "runaway_depth_point"}


def summarize(cfg, files) -> xr.Dataset:
    """``hotspots summarize``: the scalar and per-threshold products of ``files`` stacked along sigma;
    BadInput unless they are one readable product per sigma of ``cfg`` (the CLI writes the result)."""
    parts = []
    for f in files:
        try:
            with xr.open_dataset(f) as p:
                if "sigma_index" not in p.variables:
                    raise ValueError("not a hotspots product (no sigma_index)")
                keep = [v for v in p.data_vars if not (set(p[v].dims) & SUMMARY_EXCLUDE_DIMS)]
                part = p[keep].load()
                parts.append(part.drop_vars([c for c in part.coords if set(part[c].dims) & SUMMARY_EXCLUDE_DIMS]))
        except (OSError, ValueError) as e:
            raise BadInput(f"{f}: cannot read a product: {e}") from None
    parts.sort(key=lambda p: int(p.sigma_index))
    idx = [int(p.sigma_index) for p in parts]
    if idx != list(range(len(cfg.porosity.sigma))):
        raise BadInput(f"summarize needs one product per sigma index 0..{len(cfg.porosity.sigma) - 1}, got {idx}")
    s = xr.concat(parts, dim="sigma", coords="minimal", compat="override", join="override")
    s = s.drop_vars("sigma_index", errors="ignore")
    s.encoding = {}  # the per-sigma files declare their empty "failed" dimension unlimited
    for v in s.variables.values():  # the per-sigma "coordinates" attributes name sigma_index, dropped here
        v.encoding.pop("coordinates", None)
    s["sigma"].attrs = {"units": "1", "long_name": "standard deviation of the initial alpha_s"}
    s.attrs = global_attrs(cfg, "hotspots summary across sigma")
    for a in ("pooled_statistics", "bed_material", "frames", "interval_method"):
        s.attrs[a] = parts[0].attrs.get(a, "")
    s.attrs["kde_bandwidth_rule"] = parts[0].attrs.get("kde_bandwidth_rule", "")
    s.attrs["probe_rule"] = parts[0].attrs.get("probe_rule", "")
    if cfg.hotspot.source == "dissipation":
        s.attrs["energy_budget_note"] = ("energy-consistent source (docs/energy.md): energy_budget_exceeded = 1 would mean "
                                         "that the hot-spot reservoir exceeded the energy the flow dissipated")
    else:
        s.attrs["energy_budget_note"] = ("energy_budget_exceeded = 1 means the hot-spot model deposited more heat than the "
                                         "shock delivers (u_p^2/2): the preset is not energy-consistent")
    return s
