"""The NetCDF contract of runs (design.md 5): variable names, units and long names, the global attributes
every hotspots file carries, the labelling of a solver result as xarray variables, and the atomic writer
that every verb uses.  Reason to change: the output contract.
"""
from __future__ import annotations

import os
import re
import tempfile
import time as _time
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from solver import state as S
from solver.integrate import TRACKED

from .. import __version__
from ..provenance import provenance
from .checkpoints import reach
from ..config import AUDIT_FIELDS, OUTPUT_FIELDS
from .fields import describe_bed
from .parameters import cell_centres, energy_budget, initial_relaxation_time

if TYPE_CHECKING:
    import xarray as xr

FIELD_META = {
    "alpha_s": ("1", "solid volume fraction"),
    "rho": ("kg m-3", "mixture density"),
    "u": ("m s-1", "mixture velocity"),
    "p": ("Pa", "pressure"),
    "T_s": ("K", "continuum solid temperature (stiffened-gas closure)"),
    "T_ps": ("K", "pore-surface (hot-spot) temperature"),
    "rate": ("s-1", "Arrhenius reaction rate"),
    "E_hs": ("J kg-1", "hot-spot heat per unit solid mass"),
    "inflow_fraction": ("1", "fraction of material that entered through the piston face (passive tracer; "
                             f"bed material where < {S.BED_FRACTION:g})"),
    "T_c": ("K", "core temperature on the solid Hugoniot at the solid pressure"),
    "p_s": ("Pa", "solid pressure"),
    "p_g": ("Pa", "gas pressure"),
    "rho_s": ("kg m-3", "solid material density"),
    "rho_g": ("kg m-3", "gas density"),
    "total_energy": ("J m-3", "total energy per unit volume of the flow (rho E, conserved variable)"),
    "solid_internal_energy": ("J m-3", "solid internal energy per unit volume (alpha_s rho_s e_s)"),
    "gas_internal_energy": ("J m-3", "gas internal energy per unit volume (alpha_g rho_g e_g)"),
    "hotspot_energy": ("J m-3", "hot-spot reservoir per unit volume (alpha_s rho_s E_hs)"),
}
# one name list: the config's output.fields choices are the solver's frame fields, each labelled here
assert tuple(FIELD_META) == OUTPUT_FIELDS == S.FIELD_NAMES
# the tracer of injected material is always saved: every statistic needs it (bed material only)
ALWAYS_SAVED = ("inflow_fraction",)
#: the bed rule (solver/state.py BED_FRACTION, physics.md 6.4) as every file's metadata states it
BED_RULE = f"inflow_fraction < {S.BED_FRACTION:g}"
# exact quantities (per-step accumulators, per-realization diagnostics) are stored as float64 whatever
# output.dtype says; output.dtype applies to the sampled frames only
EXACT_VARS = ("time_above", "longest_above", "T_ps_max", "T_ps_time_integral", "rate_time_integral", "bed_time",
              "alpha_s_initial", "material_time_above", "material_T_ps_max", "material_rate_time_integral")
# CF flag_meanings of ``status``: one blank-separated word per value of state.STATUS_REASONS
STATUS_WORDS = ("ok", "alpha_s_out_of_range", "inadmissible_pressure", "non_finite_state", "time_step_collapsed")
assert len(STATUS_WORDS) == len(S.STATUS_REASONS)

# how a frame is sampled (solver.integrate._advance_block): the time steps do not depend on the output times,
# so a frame at an output time inside a step interpolates linearly in time between the step's two states
FRAME_COMMENT = ("sampled at the output times (time.output_interval), not averaged: linear interpolation in time "
                 "between the two time steps around each output time",
                 "sampled at the output times (time.output_interval), not averaged: the Arrhenius rate of T_ps and "
                 "of the mass-fraction prefactor, each interpolated linearly in time between the two time steps "
                 "around each output time")


def saved_fields(cfg):
    """output.fields plus the fields every product needs (ALWAYS_SAVED) and, with output.energy_audit, the
    fields of the energy audit (AUDIT_FIELDS), in that order."""
    extra = ALWAYS_SAVED + (AUDIT_FIELDS if cfg.output.energy_audit else ())
    out = tuple(cfg.output.fields)
    for f in extra:
        out += (f,) if f not in out else ()
    return out



def global_attrs(cfg, title):
    """The global attributes of every hotspots NetCDF file: CF conventions, provenance (the code's commit, the
    libraries' versions and the host CPU: :func:`pipeline.provenance.provenance`, the same in every job of one
    run), the resolved config, F2's rate and the random bed (:func:`pipeline.run.fields.describe_bed`)."""
    return {
        "Conventions": "CF-1.10",
        "title": title,
        "history": f"{_time.strftime('%Y-%m-%dT%H:%M:%SZ', _time.gmtime())} hotspots {__version__}",
        "source": f"hotspots {__version__}",
        **provenance(),
        "preset": cfg.preset,
        "study": cfg.study,
        "config": cfg.to_yaml(),
        "seed": int(cfg.monte_carlo.seed),
        "flow": cfg.model.flow,
        # F2's rate (docs/finite_rate.md), recorded in every output whatever the flow
        "compaction_mu_acc": float(cfg.model.mu_acc),
        "compaction_tau": float(cfg.model.tau) if cfg.model.tau else "none (from mu_acc)",
        "compaction_tau_initial": initial_relaxation_time(cfg),
        # the random bed (physics.md 6.2): grain_size and correlation_length in m, and whether it depends on the grid
        **describe_bed(cfg.porosity, cfg.grid.cells, cfg.grid.length),
    }


def coordinates(x, t, T_ig):
    """The x, t and T_ig coordinates of a run's file."""
    return {
        "x": ("x", x, {"units": "m", "long_name": "cell centre"}),
        "t": ("t", t, {"units": "s", "long_name": "time"}),
        "T_ig": ("T_ig", T_ig, {"units": "K", "long_name": "ignition threshold temperature"}),
    }


def diagnostic_variables(cfg, out, dims):
    """Per-realization diagnostics: status, failure location, steps, conservation, energy budget."""
    tot0, tot1, bf = out["totals0"], out["totals1"], out["boundary_flux"]
    # relative error of the discrete balance  sum U dx (t_end) - sum U dx (0) = int (F_left - F_right) dt
    with np.errstate(divide="ignore", invalid="ignore"):  # the momentum total may start at 0
        err = (tot1 - tot0 - (bf[:, 0] - bf[:, 1])) / np.abs(tot0)
    k_e = TRACKED.index(S.ENE)
    energy_long = "relative error of the total-energy balance incl. boundary work"
    if cfg.hotspot.source == "dissipation":
        # the reservoir's heat left the flow's energy (docs/energy.md): the balance is that of flow plus reservoir
        k_h = TRACKED.index(S.EHS)
        with np.errstate(divide="ignore", invalid="ignore"):
            err[k_e] = ((tot1[k_e] + tot1[k_h] - tot0[k_e] - tot0[k_h] - (bf[k_e, 0] + bf[k_h, 0] - bf[k_e, 1]
                                                                           - bf[k_h, 1]))
                        / np.abs(tot0[k_e] + tot0[k_h]))
        energy_long = "relative error of the energy balance of flow plus hot-spot reservoir incl. boundary work"
    budget = energy_budget(cfg)
    reasons = "; ".join(f"{i}: {r}" for i, r in enumerate(S.STATUS_REASONS))
    v = {
        "status": (dims, out["status"], {"long_name": "realization status", "units": "1",
                                         "flag_values": np.arange(len(S.STATUS_REASONS), dtype=np.int32),
                                         "flag_meanings": " ".join(STATUS_WORDS), "comment": reasons}),
        "fail_cell": (dims, out["fail_cell"], {"long_name": "cell index of the failure (-1 if none)", "units": "1"}),
        "fail_time": (dims, out["fail_time"], {"long_name": "time of the failure (NaN if none)", "units": "s"}),
        "steps": (dims, out["steps"], {"long_name": "time steps taken", "units": "1"}),
        "energy_reset_skips": (dims, out["energy_reset_skips"],
                               {"long_name": "cell-stages where the energy reinitialisation was skipped "
                                             "(physics.md 4.3)", "units": "1"}),
        "energy_error": (dims, err[k_e], {"long_name": energy_long, "units": "1"}),
        "mass_error_solid": (dims, err[TRACKED.index(S.ARS)], {"long_name": "relative error of the solid mass "
                                                                            "balance", "units": "1"}),
        "mass_error_gas": (dims, err[TRACKED.index(S.ARG)], {"long_name": "relative error of the gas mass "
                                                                          "balance", "units": "1"}),
        "E_hs_max": (dims, out["E_hs_max"], {"long_name": "largest hot-spot heat per unit solid mass",
                                             "units": "J kg-1"}),
        # no budget (no piston): nothing to exceed, the diagnostic does not apply
        "energy_budget_exceeded": (dims, ((out["E_hs_max"] > budget) & (budget > 0)).astype(np.int8),
                                   {"long_name": "E_hs exceeded the shock's internal-energy budget u_p^2/2",
                                    "units": "1", "energy_budget": budget,
                                    "flag_values": np.array([0, 1], dtype=np.int8),
                                    "flag_meanings": "within_budget budget_exceeded",
                                    "comment": "always 0 when the budget is 0 (no piston)"}),
    }
    return v


def run_variables(cfg, out):
    """Labelled fields, exact accumulators and diagnostics of a batch, dims led by ``realization``."""
    data = {}
    for q, name in enumerate(saved_fields(cfg)):
        units, long = FIELD_META[name]
        data[name] = (("realization", "x", "t"), np.transpose(out["frames"][q], (2, 1, 0)),
                      {"units": units, "long_name": long, "comment": FRAME_COMMENT[name == "rate"]})
    bed = f"; bed material only ({BED_RULE} at the end of the step)"
    step_rule = "sum over every time step of dt times the step's end value" + bed
    data["time_above"] = (("realization", "x", "T_ig"), np.transpose(out["time_above"], (2, 1, 0)),
                          {"units": "s", "long_name": "total time with T_ps > T_ig (exact per step)" + bed,
                           "cell_methods": "time: sum"})
    data["longest_above"] = (("realization", "x", "T_ig"), np.transpose(out["longest_above"], (2, 1, 0)),
                             {"units": "s", "long_name": "longest contiguous time with T_ps > T_ig (exact per step)"
                              + bed, "cell_methods": "time: maximum"})
    data["T_ps_max"] = (("realization", "x"), out["T_ps_max"].T,
                        {"units": "K", "long_name": "maximum of T_ps over all steps" + bed, "cell_methods": "time: maximum"})
    data["T_ps_time_integral"] = (("realization", "x"), out["T_ps_int"].T,
                                  {"units": "K s", "long_name": "time integral of T_ps (exact per step)",
                                   "comment": step_rule, "cell_methods": "time: sum"})
    data["rate_time_integral"] = (("realization", "x"), out["rate_int"].T,
                                  {"units": "1", "long_name": "time integral of the reaction rate (exact per step)",
                                   "comment": "integral of Rdot dt in the cell: the reaction progress (expected "
                                              "number of Arrhenius events per reacting unit) without depletion; "
                                              + step_rule, "cell_methods": "time: sum"})
    data["bed_time"] = (("realization", "x"), out["bed_time"].T,
                        {"units": "s", "long_name": f"time the cell held bed material ({BED_RULE})",
                         "comment": "sum of dt over the steps that end with bed material in the cell",
                         "cell_methods": "time: sum"})
    if cfg.analysis.material_frame:
        data.update(material_variables(out))
    data.update(diagnostic_variables(cfg, out, ("realization",)))
    if cfg.hotspot.model == "shell":
        data.update(runaway_variables(cfg, out, ("realization",)))
        data.update(shell_audit_variables(out, ("realization",)))
    if cfg.output.energy_audit:
        from .audit import audit_variables

        names = saved_fields(cfg)
        fields = {name: np.transpose(out["frames"][names.index(name)], (2, 1, 0)) for name in AUDIT_FIELDS}
        audit = audit_variables(cfg, fields, out["boundary_flux_frames"], cfg.dx)
        data.update(audit)
        if cfg.hotspot.source == "dissipation":
            data["energy_budget_exceeded"] = dissipation_budget_flag(audit, data["energy_budget_exceeded"])
    return data


#: how the material-frame accumulators are carried (solver/integrate.py, material = 1; physics.md 6.8)
MATERIAL_RULE = ("carried with the solid mass like a conserved scalar (advected with the solid's mass flux), so "
                 "the value of a cell at t_end is the solid-mass average over the cell of what its pieces of solid "
                 "accumulated along their paths; sources counted only where the cell holds bed material "
                 f"({BED_RULE}), as in the Eulerian accumulators")


def material_variables(out):
    """The material-frame accumulators (analysis.material_frame): the residence statistics of the solid's own path
    (physics.md 6.8), beside the Eulerian ones of the cell."""
    return {
        "material_time_above": (("realization", "x", "T_ig"), np.transpose(out["material_time_above"], (2, 1, 0)),
                                {"units": "s", "long_name": "time with T_ps > T_ig accumulated along the solid's path "
                                                            "(material frame), at t_end", "comment": MATERIAL_RULE,
                                 "cell_methods": "time: sum"}),
        "material_T_ps_max": (("realization", "x"), out["material_T_ps_max"].T,
                              {"units": "K", "long_name": "peak T_ps the cell's solid has seen along its path (material "
                                                          "frame; solid-mass average of the pieces' peaks), at t_end",
                               "comment": MATERIAL_RULE, "cell_methods": "time: maximum"}),
        "material_rate_time_integral": (("realization", "x"), out["material_rate_int"].T,
                                        {"units": "1", "long_name": "time integral of the Arrhenius rate along the "
                                                                    "solid's path (material frame), at t_end",
                                         "comment": MATERIAL_RULE, "cell_methods": "time: sum"}),
    }


#: runaway flag (docs/hotspot_shell.md 4) as the files state it
RUNAWAY_WORDS = "no_runaway runaway"


def runaway_record(cfg, out):
    """(flag int8, time s, cell, x m, depth m) per realization from the solver's runaway record: the first step
    whose start state has run away (docs/hotspot_shell.md 4), in the interior cell ``runaway_cell``, with the bed
    starting at ``runaway_bed_start`` then.  x is the cell centre, depth the distance from the left face of the
    first bed cell to it, ``(cell - bed_start + 1/2) dx``; NaN (time, x, depth) and 0 (flag) where the realization
    never ran away, NaN depth where no cell held bed material then (bed_start -1)."""
    cell = np.asarray(out["runaway_cell"], dtype=np.int64)
    start = np.asarray(out["runaway_bed_start"], dtype=np.int64)
    ran = cell >= 0
    centres = cell_centres(cfg)
    x = np.where(ran, centres[np.clip(cell, 0, centres.size - 1)], np.nan)
    depth = np.where(ran & (start >= 0), x - start * cfg.dx, np.nan)  # no bed material anywhere: no depth
    time = np.where(ran, np.asarray(out["runaway_time"], dtype=np.float64), np.nan)
    return ran.astype(np.int8), time, cell, x, depth


def runaway_variables(cfg, out, dims):
    """The per-realization runaway record of the shell model (hotspot.model: shell)."""
    flag, time, cell, x, depth = runaway_record(cfg, out)
    rule = ("thermal runaway of the pore shell (docs/hotspot_shell.md 4): the conduction-reaction operator of the "
            "shell's present state has a growing mode and the surface layer heats with the source off; evaluated "
            "on the state at the start of every step, in every interior cell")
    return {
        "runaway": (dims, flag, {"long_name": "1 if some cell's pore shell ran away before t_end", "units": "1",
                                 "flag_values": np.array([0, 1], dtype=np.int8), "flag_meanings": RUNAWAY_WORDS,
                                 "comment": rule}),
        "runaway_time": (dims, time, {"long_name": "start time of the first step whose start state had run away "
                                                   "(NaN: never)", "units": "s", "comment": rule}),
        "runaway_cell": (dims, cell, {"long_name": "interior cell index where the shell first ran away (-1: never)",
                                      "units": "1"}),
        "runaway_x": (dims, x, {"long_name": "cell centre of the first runaway (NaN: never)", "units": "m"}),
        "runaway_depth": (dims, depth, {"long_name": "distance from the left face of the first cell holding bed "
                                                     "material at the runaway time to the centre of the runaway cell "
                                                     "(NaN: never)", "units": "m",
                                        "comment": f"(runaway_cell - first bed cell + 1/2) dx, bed material where "
                                                   f"{BED_RULE}: the depth into the bed, measured from the interface "
                                                   "with the material injected through the piston face (negative: "
                                                   "the runaway cell held injected material)"}),
    }


def shell_audit_variables(out, dims):
    """The heat balance of the pore shells (hotspot.model: shell): what went in, what the reaction released, what
    they hold at t_end and what the solid carried out through the boundary faces, and its relative residual."""
    inp, rea = np.asarray(out["shell_heat_input"], float), np.asarray(out["reaction_heat"], float)
    content, outflow = np.asarray(out["shell_heat_content"], float), np.asarray(out["shell_heat_outflow"], float)
    residual = (content - inp - rea + outflow) / np.maximum(inp, np.finfo(np.float64).tiny)
    per = "per unit cross-section: summed over the cells (times dx)"
    return {
        "shell_heat_input": (dims, inp, {"long_name": "hot-spot heat put into the pore shells, summed over the steps",
                                         "units": "J m-2", "comment": per}),
        "reaction_heat": (dims, rea, {"long_name": "reaction heat released in the pore shells, summed over the steps",
                                      "units": "J m-2", "comment": per}),
        "shell_heat_content": (dims, content, {"long_name": "heat held by the pore shells at t_end, sum over cells of "
                                                            "alpha_s rho_s cv sum_k w_k theta_k dx", "units": "J m-2",
                                               "comment": "theta_k: excess of shell node k over the core temperature, "
                                                          "w_k its mass weight (docs/hotspot_shell.md 3.2)"}),
        "shell_heat_outflow": (dims, outflow, {"long_name": "shell heat carried out of the domain by the solid through "
                                                            "the two boundary faces (positive out)", "units": "J m-2"}),
        "shell_audit_residual": (dims, residual, {"long_name": "relative residual of the shell heat balance, "
                                                              "(shell_heat_content - shell_heat_input - reaction_heat "
                                                              "+ shell_heat_outflow) / shell_heat_input",
                                                  "units": "1",
                                                  "comment": "divided by max(shell_heat_input, the smallest normal "
                                                             "float64); round-off for a conservative shell transport"}),
    }


def dissipation_budget_flag(audit, old):
    """``energy_budget_exceeded`` of the dissipation route: the budget of a paid-for source is what the flow
    dissipated, so the flag is set where the reservoir exceeds the audit's dissipated energy at some frame (the
    bulk irreversible energy of the two phases below zero), beyond the round-off of the isentropes
    (1e-12 of the phases' internal energy at t = 0).  The local E_hs_max may exceed u_p^2/2 near an impulsively
    started piston, where the piston works against the frozen stress (docs/energy.md)."""
    dims = old[0]
    H, D = audit["hotspot_reservoir"][1], audit["dissipated_energy"][1]
    scale = audit["solid_internal_energy_total"][1][..., :1] + audit["gas_internal_energy_total"][1][..., :1]
    flag = (H - D > 1e-12 * np.abs(scale)).any(axis=-1).astype(np.int8)
    attrs = dict(old[2])
    attrs["long_name"] = "the hot-spot reservoir exceeded the energy the flow dissipated (energy audit)"
    attrs["comment"] = ("dissipation route (docs/energy.md): set where hotspot_reservoir > dissipated_energy at some "
                        "frame beyond round-off; energy_budget (u_p^2/2) is recorded for comparison with E_hs_max")
    attrs["flag_meanings"] = "within_dissipation reservoir_exceeds_dissipation"
    return (dims, flag, attrs)



#: The axes a statistic may be taken over that are no dimension of its variable (``cell_methods: "time: sum"``,
#: ``"realization: mean"``).  CF 7.3 names such an axis by a scalar coordinate variable; the writers add it
#: (:func:`reduced_axes`: the midpoint of the axis' extent, the extent in its ``comment``) to the files whose
#: variables name it, and list it in the ``coordinates`` of those variables only.  (No bounds variable: the CF
#: checker refuses one-dimensional bounds of a scalar coordinate.)
REDUCED_AXES = {
    "time": {"units": "s", "long_name": "time interval the statistic is taken over (midpoint)"},
    "realization": {"units": "1", "standard_name": "realization",
                    "long_name": "Monte Carlo realizations the statistic is taken over (midpoint of the first and "
                                 "last realization index)"},
}
_EXTENT_COMMENT = {"time": "every time step from t = {0:.9g} s to {1:.9g} s",
                   "realization": "realizations {0:.0f} to {1:.0f}; failed realizations are excluded"}
_CELL_METHOD_NAME = re.compile(r"(\w+):")


def _named_axes(attrs, dims) -> list[str]:
    """The REDUCED_AXES a variable's cell_methods names that are not among its dimensions."""
    names = _CELL_METHOD_NAME.findall(str(attrs.get("cell_methods", "")))
    return [n for n in dict.fromkeys(names) if n in REDUCED_AXES and n not in dims]


def _extent(name, get):
    """(first, last) of the reduced axis ``name`` in a file, from its variables (``get(var)``: values or None):
    time from the output times ``t`` (0 ... t_end), realization from the realizations used (``realization_ok``)
    or, across sigma, from the realizations run (``n_realizations``); None when the file cannot tell."""
    if name == "time":
        t = get("t")
        return (float(t[0]), float(t[-1])) if t is not None and np.size(t) else None
    used = get("realization_ok")
    if used is not None and np.size(used):
        return float(np.min(used)), float(np.max(used))
    n = get("n_realizations")
    if n is not None and np.size(n) and np.max(n) > 0:
        return 0.0, float(np.max(n) - 1)
    return None


def reduced_axes(specs: dict) -> tuple[dict, dict]:
    """(scalar coordinates to add, {variable: the reduced axes its ``coordinates`` names}) of a file whose
    variables are ``specs`` {name: (dims, values, attrs)} (CF 7.3: each axis a scalar coordinate at the midpoint of
    its extent).  Axes without an extent in the file are left out."""
    named = {n: _named_axes(a, d) for n, (d, _, a) in specs.items()}
    wanted = dict.fromkeys(x for axes in named.values() for x in axes)
    add = {}
    for name in wanted:
        if name in specs:  # the file has a variable of that name already (e.g. one realization's coordinate)
            continue
        ext = _extent(name, lambda v: np.asarray(specs[v][1]) if v in specs else None)
        if ext is None:
            continue
        add[name] = ((), np.float64(0.5 * (ext[0] + ext[1])),
                     {**REDUCED_AXES[name], "comment": _EXTENT_COMMENT[name].format(*ext)})
    return add, {n: [x for x in axes if x in add] for n, axes in named.items()}


def _encoding(name, dims, kind, sizes, dtype, compress) -> dict:
    """How a data variable is stored: ``dtype`` for the sampled float fields (float64 for EXACT_VARS and
    1-D floats), zlib + shuffle (``compress``), float chunks of one realization."""
    e = {"zlib": True, "complevel": 1, "shuffle": True} if compress else {"zlib": False, "shuffle": False}
    if kind == "f":
        e["dtype"] = dtype if (len(dims) >= 2 and name not in EXACT_VARS) else "float64"
        if "realization" in dims and len(dims) >= 2:
            e["chunksizes"] = tuple(1 if d == "realization" else sizes[d] for d in dims)
    return e


def _write_atomic(path, names, write) -> None:
    """``write(tmp, names)`` (the data variables ``names`` and the coordinates) into a temporary file in the
    folder of ``path``, then rename it to ``path``; a process killed at any point leaves nothing under
    ``path`` (at most a hidden ``.<name>.*.tmp`` beside it)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    try:
        reach("during_write", partial=lambda: write(tmp, names[: max(1, len(names) // 2)]))
        write(tmp, names)
        reach("before_rename")
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.remove(tmp)
        raise


def write_netcdf(ds: xr.Dataset, path, dtype="float32", compress=True) -> None:
    """Write atomically: a temporary file in the same folder, then rename (design.md 5).

    Float fields are stored as ``dtype`` with zlib + shuffle (``compress``), chunked by whole realizations
    (``_encoding``).  A process killed at any point leaves nothing under ``path``.
    """
    ds = _with_reduced_axes(ds)
    enc = {name: _encoding(name, var.dims, var.dtype.kind, ds.sizes, dtype, compress)
           for name, var in ds.data_vars.items()}
    for name in ds.coords:  # CF 2.5.1: coordinate variables carry no _FillValue
        enc[name] = {"_FillValue": None}
    names = list(ds.data_vars)

    def write(tmp, part):
        ds[part].to_netcdf(tmp, engine="netcdf4", encoding=enc if part == names else {k: enc[k] for k in part})

    _write_atomic(path, names, write)


def _with_reduced_axes(ds: xr.Dataset) -> xr.Dataset:
    """``ds`` with the scalar coordinates of :func:`reduced_axes` (those it carries already, e.g. from the
    files it was made of, are made again from its own variables), each listed in the ``coordinates`` of the
    variables whose cell_methods name it and of no other."""
    ds = ds.drop_vars([n for n, a in REDUCED_AXES.items() if n in ds.variables and ds[n].ndim == 0
                       and ds[n].attrs.get("long_name") == a["long_name"]])  # made by this writer
    specs = {n: (v.dims, v.values if n in ("t", "realization_ok", "n_realizations") else None, v.attrs)
             for n, v in ds.variables.items()}
    add, named = reduced_axes(specs)
    if not add:
        return ds
    import xarray as xr

    ds = ds.copy()
    for n, (dims, values, attrs) in add.items():
        ds = ds.assign_coords({n: xr.Variable(dims, values, attrs)})
    extra = [c for c in ds.coords if c not in ds.dims]
    for n, var in ds.variables.items():  # xarray's rule (every coordinate on a subset of the dims) minus the axes
        if n in extra or n in var.dims:  # xarray names no coordinates on coordinates
            continue
        keep = sorted(c for c in extra if set(ds[c].dims) <= set(var.dims)
                      and (c not in add or c in named.get(n, ())))
        var.attrs.pop("coordinates", None)
        if keep:
            var.encoding.pop("coordinates", None)
            var.attrs["coordinates"] = " ".join(keep)
        else:
            var.encoding["coordinates"] = None  # xarray writes no coordinates attribute
    return ds


def _dims(dims) -> tuple:
    return (dims,) if isinstance(dims, str) else tuple(dims)


def write_variables(path, data, coords, attrs, dtype="float32", compress=True) -> None:
    """The file ``write_netcdf(xr.Dataset(data, coords, attrs), path, dtype, compress)`` writes, from the
    (dims, values, attrs) tuples themselves, with netCDF4 and without xarray (``hotspots run-chunk``: the
    xarray Dataset and the dask.array it imports cost a chunk job more CPU time than its file; see
    docs/performance.md).  Written as xarray writes it: dimensions in order of first use, the data variables
    then the coordinates, floats with a NaN ``_FillValue`` stored in their dtype, coordinates without one, the
    scalar coordinates named in every data variable's ``coordinates`` attribute, and last the scalar
    coordinates of the reduced axes (:func:`reduced_axes`), each named only by the variables whose
    cell_methods name it; xarray reads back the same Dataset, the same bits."""
    import netCDF4

    specs = {n: (_dims(v[0]), np.asarray(v[1]), v[2]) for n, v in {**data, **coords}.items()}
    add, named = reduced_axes(specs)
    coords = {**coords, **{n: v for n, v in add.items() if not v[0]}}
    specs.update({n: (_dims(v[0]), np.asarray(v[1]), v[2]) for n, v in add.items()})
    sizes = {}
    for dims, values, _ in specs.values():
        for d, n in zip(dims, values.shape):
            sizes.setdefault(d, n)
    plain = sorted(n for n in coords if not specs[n][0] and n not in add)

    def coordinates_of(name):
        return " ".join(sorted(plain + named.get(name, [])))

    def write(tmp, part):
        with netCDF4.Dataset(tmp, "w", format="NETCDF4") as nc:
            nc.setncatts(attrs)
            names = list(part) + list(coords)
            used = {d for n in names for d in specs[n][0]}
            for d, n in sizes.items():
                if d in used:
                    nc.createDimension(d, n)
            for name in names:
                dims, values, var_attrs = specs[name]
                if name in coords:
                    kw, stored = {}, values.dtype
                else:
                    kw = _encoding(name, dims, values.dtype.kind, sizes, dtype, compress)
                    stored = np.dtype(kw.pop("dtype", values.dtype))
                    if stored.kind == "f":
                        kw["fill_value"] = stored.type(np.nan)
                var = nc.createVariable(name, stored, dims, **kw)
                var.setncatts(var_attrs)
                if name not in coords and coordinates_of(name):
                    var.setncattr("coordinates", coordinates_of(name))
                var[...] = values.astype(stored, copy=False)

    _write_atomic(path, list(data), write)
