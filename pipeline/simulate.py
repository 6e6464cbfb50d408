"""Build solver inputs from a Config, run a deterministic case or one Monte Carlo chunk, and label the
result as an xarray Dataset with the NetCDF contract of design.md section 5.
"""
from __future__ import annotations

import math
import os
import signal
import tempfile
import time as _time
from pathlib import Path

import numpy as np
import xarray as xr

from solver import state as S
from solver.initial import conserved_state
from solver.integrate import TRACKED, integrate
from solver.params import Params

from . import __version__
from .config import ConfigError
from .fields import realization_rng, sample_porosity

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
                             "bed material where < 0.5)"),
    "T_c": ("K", "core temperature on the solid Hugoniot at the solid pressure"),
}
# the tracer of injected material is always saved: every statistic needs it (bed material only)
ALWAYS_SAVED = ("inflow_fraction",)
# exact quantities (per-step accumulators, per-realization diagnostics) are stored as float64 whatever
# output.dtype says; output.dtype applies to the sampled frames only
EXACT_VARS = ("time_above", "longest_above", "T_ps_max", "T_ps_time_integral", "rate_time_integral", "bed_time",
              "alpha_s_initial")
FIELD_CODE = {name: code for code, name in enumerate(S.FIELD_NAMES)}
# CF flag_meanings of ``status``: one blank-separated word per value of state.STATUS_REASONS
STATUS_WORDS = ("ok", "alpha_s_out_of_range", "inadmissible_pressure", "non_finite_state", "time_step_collapsed")
assert len(STATUS_WORDS) == len(S.STATUS_REASONS)


class NumericalFailure(RuntimeError):
    """A deterministic run left the admissible set (exit code 3 at the CLI)."""


IMPLEMENTED_FLOWS = ("kapila", "finite_rate")


def solver_params(cfg) -> Params:
    """Flat solver parameters from a Config."""
    if cfg.model.flow not in IMPLEMENTED_FLOWS:
        raise ConfigError(f"model.flow: {cfg.model.flow!r} is not implemented yet (available: "
                          f"{', '.join(IMPLEMENTED_FLOWS)}); F1 is planned (physics.md 1.2)")
    m = cfg.materials
    ce = cfg.configuration_energy
    ref_p, ref_rho = reference_state(cfg)
    return Params(
        g1=m.solid.gamma, pi1=m.solid.p_inf, cv1=m.solid.cv, g2=m.gas.gamma, pi2=m.gas.p_inf, cv2=m.gas.cv,
        dx=cfg.dx, cfl=cfg.model.cfl, order=cfg.model.order, limiter=S.LIMITER_CODES[cfg.model.limiter],
        star=S.STAR_CODES[cfg.model.star_state],
        bc_left=S.BOUNDARY_CODES[cfg.boundary.left.type], v_left=float(cfg.boundary.left.velocity or 0.0),
        bc_right=S.BOUNDARY_CODES[cfg.boundary.right.type], v_right=float(cfg.boundary.right.velocity or 0.0),
        hotspot=1, A_B=ce.A, m_B=ce.m, n_B=ce.n, a0_B=ce.alpha_s0,
        conductivity=cfg.hotspot.conductivity, n_prof=float(cfg.hotspot.profile_exponent),
        p_ref=ref_p, rho_s_ref=ref_rho, Z=cfg.reaction.Z, T_act=cfg.reaction.T_activation,
        prefactor=S.PREFACTOR_CODES[cfg.reaction.prefactor],
        flow=S.FLOW_CODES[cfg.model.flow], mu_acc=float(cfg.model.mu_acc),
        inv_tau=(1.0 / cfg.model.tau) if cfg.model.tau else 0.0,
    )


def reference_state(cfg):
    """Pre-shock (p0, rho_s0) of the core-temperature Hugoniot (physics.md 5.3): the undisturbed bed."""
    ini = cfg.initial
    if ini.type == "riemann":
        return ini.right.p, ini.right.rho_s
    return ini.p, (ini.rho_s if ini.rho_s is not None else cfg.materials.solid.rho)


def cell_centres(cfg) -> np.ndarray:
    return (np.arange(cfg.grid.cells) + 0.5) * cfg.dx


def output_times(cfg) -> np.ndarray:
    """0, dt_out, 2 dt_out, ... and t_end exactly (the last interval may be shorter)."""
    t_end, dt = cfg.time.t_end, cfg.time.output_interval
    n = max(1, math.ceil(t_end / dt - 1e-9))
    return np.minimum(np.arange(n + 1) * dt, t_end)


def mean_porosity(cfg) -> float:
    """alpha_g of the mean bed, which fixes the pore number density N_g (physics.md 5.1)."""
    if cfg.initial.type == "riemann":
        return 1.0 - cfg.initial.right.alpha_s
    if cfg.porosity is not None:
        return 1.0 - cfg.porosity.mean
    return 1.0 - cfg.initial.alpha_s


def pore_number_density(cfg) -> float:
    """N_g = alpha_g_mean / ((4/3) pi R_g0^3), uniform in the initial bed (physics.md 5.1)."""
    return mean_porosity(cfg) / (4.0 / 3.0 * math.pi * cfg.hotspot.pore_radius ** 3)


def initial_state(cfg, prm: Params, alpha_s=None) -> np.ndarray:
    """Conserved initial state (NVAR, nx + 2 NG, R).  ``alpha_s``: optional (nx, R) random field."""
    nx = cfg.grid.cells
    ini = cfg.initial
    n_pores = pore_number_density(cfg)
    if ini.type == "riemann":
        x = cell_centres(cfg)[:, None]
        left = x < ini.x0

        def side(name):
            return np.where(left, getattr(ini.left, name), getattr(ini.right, name))

        return conserved_state(side("alpha_s"), side("rho_s"), side("rho_g"), side("u"), side("p"),
                               n_pores, prm)
    rho_s = ini.rho_s if ini.rho_s is not None else cfg.materials.solid.rho
    rho_g = ini.rho_g if ini.rho_g is not None else cfg.materials.gas.rho
    if alpha_s is None:
        alpha_s = np.full((nx, 1), ini.alpha_s)
    return conserved_state(alpha_s, rho_s, rho_g, ini.u, ini.p, n_pores, prm)


def initial_relaxation_time(cfg) -> float:
    """tau = 1/(mu (rho_s c_s^2/alpha_s + rho_g c_g^2/alpha_g)) of the undisturbed bed (s) under F2's law
    (physics.md 1.3), or the configured model.compaction.tau."""
    if cfg.model.tau:
        return float(cfg.model.tau)
    m = cfg.materials
    ini = cfg.initial
    if ini.type == "riemann":
        a, p, rs, rg = ini.right.alpha_s, ini.right.p, ini.right.rho_s, ini.right.rho_g
    else:
        a, p = (cfg.porosity.mean if cfg.porosity is not None else ini.alpha_s), ini.p
        rs = ini.rho_s if ini.rho_s is not None else m.solid.rho
        rg = ini.rho_g if ini.rho_g is not None else m.gas.rho
    n_pores = pore_number_density(cfg)
    ag = 1.0 - a
    s_i = (4.0 * math.pi * n_pores) ** (1.0 / 3.0) * (3.0 * ag) ** (2.0 / 3.0)
    c1, c2 = m.solid.gamma * (p + m.solid.p_inf), m.gas.gamma * (p + m.gas.p_inf)
    mu = cfg.model.mu_acc * s_i / (math.sqrt(c1 * rs) + math.sqrt(c2 * rg))
    k = mu * (c1 / a + c2 / ag)
    return 1.0 / k if k > 0 else math.inf


def energy_budget(cfg) -> float:
    """Internal energy per unit mass that the shock delivers, u_p^2/2 (physics.md 11), or the configured value."""
    b = cfg.hotspot.energy_budget
    if b != "auto":
        return float(b)
    v = cfg.boundary.left.velocity if cfg.boundary.left.type == "piston" else 0.0
    return 0.5 * float(v or 0.0) ** 2


INJECT_ENV = "HOTSPOTS_INJECT_FAILURE"


def _injected(label) -> bool:
    """Fault injection for the robustness tests: HOTSPOTS_INJECT_FAILURE="1:7,0:3,deterministic" names
    (sigma_index:realization) pairs, or deterministic runs, whose initial state is made inadmissible."""
    return label in {s.strip() for s in os.environ.get(INJECT_ENV, "").split(",") if s.strip()}


def saved_fields(cfg):
    """output.fields plus the fields every product needs (ALWAYS_SAVED), in that order."""
    return tuple(cfg.output.fields) + tuple(f for f in ALWAYS_SAVED if f not in cfg.output.fields)


def _run(cfg, alpha_s, threads=1, labels=None):
    prm = solver_params(cfg)
    U = initial_state(cfg, prm, alpha_s)
    for k, label in enumerate(labels or []):
        if _injected(label):
            U[S.A_S, S.NG + cfg.grid.cells // 2, k] = 1.5  # alpha_s outside (0, 1): the solver must stop it
    field_ids = [FIELD_CODE[f] for f in saved_fields(cfg)]
    t0 = _time.perf_counter()
    out = integrate(U, output_times(cfg), prm, field_ids, np.asarray(cfg.analysis.T_ig, float), threads=threads)
    out["wall_time"] = _time.perf_counter() - t0
    return out


def _attrs(cfg, title):
    return {
        "Conventions": "CF-1.10",
        "title": title,
        "history": f"{_time.strftime('%Y-%m-%dT%H:%M:%SZ', _time.gmtime())} hotspots {__version__}",
        "source": f"hotspots {__version__}",
        "preset": cfg.preset,
        "study": cfg.study,
        "config": cfg.to_yaml(),
        "seed": int(cfg.monte_carlo.seed),
        "flow": cfg.model.flow,
        # F2's rate (docs/finite_rate.md), recorded in every output whatever the flow
        "compaction_mu_acc": float(cfg.model.mu_acc),
        "compaction_tau": float(cfg.model.tau) if cfg.model.tau else "none (from mu_acc)",
        "compaction_tau_initial": initial_relaxation_time(cfg),
    }


def _diagnostics(cfg, out, dims):
    """Per-realization diagnostics: status, failure location, steps, conservation, energy budget."""
    tot0, tot1, bf = out["totals0"], out["totals1"], out["boundary_flux"]
    # relative error of the discrete balance  sum U dx (t_end) - sum U dx (0) = int (F_left - F_right) dt
    with np.errstate(divide="ignore", invalid="ignore"):  # the momentum total may start at 0
        err = (tot1 - tot0 - (bf[:, 0] - bf[:, 1])) / np.abs(tot0)
    k_e = TRACKED.index(S.ENE)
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
        "energy_error": (dims, err[k_e], {"long_name": "relative error of the total-energy balance incl. "
                                                       "boundary work", "units": "1"}),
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


# how a frame is sampled (solver.integrate._advance_block): the time steps do not depend on the output times,
# so a frame at an output time inside a step interpolates linearly in time between the step's two states
FRAME_COMMENT = ("sampled at the output times (time.output_interval), not averaged: linear interpolation in time "
                 "between the two time steps around each output time",
                 "sampled at the output times (time.output_interval), not averaged: the Arrhenius rate of T_ps and "
                 "of the mass-fraction prefactor, each interpolated linearly in time between the two time steps "
                 "around each output time")


def _result_vars(cfg, out):
    """Labelled fields, exact accumulators and diagnostics of a batch, dims led by ``realization``."""
    data = {}
    for q, name in enumerate(saved_fields(cfg)):
        units, long = FIELD_META[name]
        data[name] = (("realization", "x", "t"), np.transpose(out["frames"][q], (2, 1, 0)),
                      {"units": units, "long_name": long, "comment": FRAME_COMMENT[name == "rate"]})
    bed = "; bed material only (inflow_fraction < 0.5 at the end of the step)"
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
                        {"units": "s", "long_name": "time the cell held bed material (inflow_fraction < 0.5)",
                         "comment": "sum of dt over the steps that end with bed material in the cell",
                         "cell_methods": "time: sum"})
    data.update(_diagnostics(cfg, out, ("realization",)))
    return data


def deterministic_dataset(cfg, alpha_s=None, title="hotspots simulation", extra_attrs=None, threads=1):
    """One run with dims (x, t); ``alpha_s`` (nx,) optional initial field.  Raises NumericalFailure."""
    a = None if alpha_s is None else np.asarray(alpha_s, float)[:, None]
    out = _run(cfg, a, threads, ["deterministic"])
    if out["status"][0] != 0:
        code = int(out["status"][0])
        raise NumericalFailure(f"{S.STATUS_REASONS[code]} at cell {int(out['fail_cell'][0])}, "
                               f"t = {out['fail_time'][0]:.6e} s (status {code})")
    coords = _coords(cell_centres(cfg), output_times(cfg), np.asarray(cfg.analysis.T_ig, float))
    ds = xr.Dataset(_result_vars(cfg, out), coords=coords, attrs=_attrs(cfg, title)).isel(realization=0)
    ds = ds.transpose("x", "t", "T_ig", ...)
    ds.attrs["wall_time_s"] = out["wall_time"]
    ds.attrs.update(extra_attrs or {})
    return ds


def _coords(x, t, T_ig):
    return {
        "x": ("x", x, {"units": "m", "long_name": "cell centre"}),
        "t": ("t", t, {"units": "s", "long_name": "time"}),
        "T_ig": ("T_ig", T_ig, {"units": "K", "long_name": "ignition threshold temperature"}),
    }


def sample_fields(cfg, sigma_index: int, realizations) -> tuple[np.ndarray, np.ndarray]:
    """Initial alpha_s (nx, R) and rejection counts, seeded per (sigma_index, realization) (design.md 6)."""
    por = cfg.porosity
    nx = cfg.grid.cells
    fields = np.empty((nx, len(realizations)))
    rejections = np.zeros(len(realizations), dtype=np.int64)
    for k, r in enumerate(realizations):
        rng = realization_rng(cfg.monte_carlo.seed, sigma_index, int(r))
        fields[:, k], rejections[k] = sample_porosity(
            rng, nx, cfg.dx, por.mean, por.sigma[sigma_index], por.field.type, por.field.correlation_length,
            tuple(por.bounds))
    return fields, rejections


def check_chunk_arguments(cfg, sigma_index: int, chunk: int) -> None:
    """ValueError (one line naming the argument) unless (sigma_index, chunk) exists in the study."""
    if cfg.porosity is None:
        raise ValueError("porosity: a Monte Carlo chunk needs a porosity block (got null)")
    if not 0 <= sigma_index < len(cfg.porosity.sigma):
        raise ValueError(f"--sigma-index: expected 0..{len(cfg.porosity.sigma) - 1}, got {sigma_index}")
    if not 0 <= chunk < cfg.n_chunks():
        raise ValueError(f"--chunk: expected 0..{cfg.n_chunks() - 1}, got {chunk}")


def chunk_dataset(cfg, sigma_index: int, chunk: int, threads=1) -> xr.Dataset:
    """One Monte Carlo chunk: realizations advanced together, dims (realization, x, t)."""
    check_chunk_arguments(cfg, sigma_index, chunk)
    real = np.asarray(cfg.chunk_realizations(chunk))
    alpha0, rejections = sample_fields(cfg, sigma_index, real)
    out = _run(cfg, alpha0, threads, [f"{sigma_index}:{r}" for r in real])
    x = cell_centres(cfg)
    t = output_times(cfg)
    T_ig = np.asarray(cfg.analysis.T_ig, float)
    data = _result_vars(cfg, out)
    data["alpha_s_initial"] = (("realization", "x"), alpha0.T, {"units": "1", "long_name": "initial solid volume fraction"})
    data["rejections"] = (("realization",), rejections, {"units": "1", "long_name": "resampled out-of-bounds draws"})
    coords = _coords(x, t, T_ig)
    coords["realization"] = ("realization", real, {"standard_name": "realization", "long_name": "realization index within its sigma", "units": "1"})
    coords["sigma"] = ((), cfg.porosity.sigma[sigma_index], {"units": "1", "long_name": "standard deviation of the initial alpha_s"})
    coords["sigma_index"] = ((), sigma_index, {"units": "1", "long_name": "index of sigma in porosity.sigma"})
    ds = xr.Dataset(data, coords=coords, attrs=_attrs(cfg, f"hotspots chunk {chunk} of sigma index {sigma_index}"))
    ds.attrs["chunk"] = chunk
    ds.attrs["wall_time_s"] = out["wall_time"]
    return ds


KILL_ENV = "HOTSPOTS_INJECT_KILL"


def _killed_here(point) -> None:
    """Fault injection for the robustness tests: HOTSPOTS_INJECT_KILL="during_write" or "before_rename"
    makes the writer kill its own process (SIGKILL, no clean-up runs) at that point."""
    if os.environ.get(KILL_ENV, "") == point:
        os.kill(os.getpid(), signal.SIGKILL)


def write_netcdf(ds: xr.Dataset, path, dtype="float32") -> None:
    """Write atomically: a temporary file in the same folder, then rename (design.md 5).

    Float fields are stored as ``dtype`` with zlib + shuffle, chunked by whole realizations.  A process
    killed at any point leaves nothing under ``path`` (at most a hidden ``.<name>.*.tmp`` beside it).
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    enc = {}
    for name, var in ds.data_vars.items():
        e = {"zlib": True, "complevel": 1, "shuffle": True}
        if var.dtype.kind == "f":
            e["dtype"] = dtype if (var.ndim >= 2 and name not in EXACT_VARS) else "float64"
            if "realization" in var.dims and var.ndim >= 2:
                e["chunksizes"] = tuple(1 if d == "realization" else ds.sizes[d] for d in var.dims)
        enc[name] = e
    for name in ds.coords:  # CF 2.5.1: coordinate variables carry no _FillValue
        enc[name] = {"_FillValue": None}
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    try:
        if os.environ.get(KILL_ENV, "") == "during_write":  # a partial file: half of the variables
            part = list(ds.data_vars)[: max(1, len(ds.data_vars) // 2)]
            ds[part].to_netcdf(tmp, engine="netcdf4", encoding={k: enc[k] for k in part})
            _killed_here("during_write")
        ds.to_netcdf(tmp, engine="netcdf4", encoding=enc)
        _killed_here("before_rename")
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.remove(tmp)
        raise
