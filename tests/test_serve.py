"""The UM-Bridge model server (``hotspots serve``, pipeline/sensitivity/serve.py): a real server process on the loopback
interface, called over HTTP with the umbridge client, against ``hotspots simulate`` of the same realization."""
from __future__ import annotations

import math
import os
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

umbridge = pytest.importorskip("umbridge")

from pipeline.products import front  # noqa: E402

from pipeline.products import blocks as products

from pipeline.rare import study as rare_study
from pipeline.run.parameters import probe_frame
from pipeline.config import SOLVER_QUANTITIES, load_config  # noqa: E402

STUDY = """\
study: served
model: {flow: finite_rate}
grid: {length: 0.016, cells: 24}
time: {t_end: 8.0e-6, output_interval: 1.0e-6}
analysis: {T_ig: [330.0, 400.0], probe: {t: 6.0e-6, front_window: 1.0e-3}}
porosity: {mean: 0.8, sigma: [0.01, 0.03], field: {type: white_noise}, bounds: [0.55, 0.99]}
output: {fields: [alpha_s, T_ps], dtype: float64}
"""
PARAMETERS = ("boundary.left.velocity", "model.compaction.mu_acc")


def _env():
    env = dict(os.environ)
    env["PATH"] = str(Path(sys.executable).parent) + os.pathsep + env.get("PATH", "")
    return env


def _free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    """`hotspots serve` in a subprocess; yields (url, config path, work dir); stopped by its process id."""
    work = tmp_path_factory.mktemp("serve")
    (work / "served.yaml").write_text(STUDY)
    port = _free_port()
    log = open(work / "serve.log", "w")
    cmd = ["hotspots", "serve", str(work / "served.yaml"), "--port", str(port), "--sigma-index", "1"]
    for key in PARAMETERS:
        cmd += ["--parameter", key]
    proc = subprocess.Popen(cmd, env=_env(), stdout=log, stderr=subprocess.STDOUT)
    url = f"http://127.0.0.1:{port}"
    deadline = time.time() + 120
    while True:
        try:
            if "hotspots" in umbridge.supported_models(url):
                break
        except Exception:
            pass
        if proc.poll() is not None or time.time() > deadline:
            log.close()
            pytest.fail(f"the server did not start: {(work / 'serve.log').read_text()[-2000:]}")
        time.sleep(0.5)
    try:
        yield url, work / "served.yaml", work
    finally:
        proc.terminate()
        proc.wait(timeout=30)
        log.close()


def _simulated(cfg_path, work, overrides, normals):
    """The per-realization quantities of `hotspots simulate` runs: the realization of ``normals`` and the mean bed
    (its front level), with the owners of each quantity (pipeline.products.blocks, front, rare_study)."""
    np.save(work / "z.npy", normals)
    sets = [a for k, v in overrides.items() for a in ("-s", f"{k}={v!r}")]
    for name, extra in (("real.nc", ["--normals", str(work / "z.npy"), "--sigma-index", "1"]), ("mean.nc", [])):
        r = subprocess.run(["hotspots", "simulate", str(cfg_path), *sets, *extra, "-o", str(work / name)],
                           env=_env(), capture_output=True, text=True, timeout=300)
        assert r.returncode == 0, r.stderr[-2000:]
    cfg = load_config(cfg_path, [f"{k}={v!r}" for k, v in overrides.items()])
    with xr.open_dataset(work / "real.nc") as real, xr.open_dataset(work / "mean.nc") as mean:
        def frames(ds):  # (field, t, x, lane) as the solver returns them
            return np.stack([ds[v].values.T for v in ("alpha_s", "T_ps", "inflow_fraction")])[..., None]

        level = rare_study.mean_bed_front_level(cfg, {"frames": frames(mean)})
        k = probe_frame(cfg)
        f = frames(real)[..., 0]
        cell = front.front_cell(f[0, k], level, front.first_bed_cell(f[2, k]))
        window = front.window_around(cell, front.window_half_cells(cfg.analysis.probe.front_window, cfg.dx),
                                     cfg.grid.cells)
        return [float(real.T_ps_max.values.max()), float(f[1, k][window].max()),
                float(products.residence_time(real.longest_above.values, axis=0)[0]),
                float(products.rate_integral(real.rate_time_integral.values, cfg.dx)),
                math.log(float(products.rate_integral(real.rate_time_integral.values, cfg.dx)))]


def test_the_server_gives_the_bits_of_hotspots_simulate(server):
    url, cfg_path, work = server
    model = umbridge.HTTPModel(url, "hotspots")
    assert model.get_input_sizes() == [len(PARAMETERS), 24] and model.get_output_sizes() == [len(SOLVER_QUANTITIES)]
    z = np.random.default_rng(7).standard_normal(24)
    out = model([[70.0, 0.2], z.tolist()])
    ref = _simulated(cfg_path, work, {"boundary.left.velocity": 70.0, "model.compaction.mu_acc": 0.2}, z)
    assert out == [ref]  # bit for bit: the same config, field and accumulators
    assert ref[2] > 0  # the residence time above 330 K is not trivially 0
    other = model([[50.0, 0.2], z.tolist()])  # the parameters reach the run
    assert other[0][0] != out[0][0]


def test_bad_input_is_a_clean_error_and_the_server_keeps_serving(server):
    url, _, _ = server
    model = umbridge.HTTPModel(url, "hotspots")
    z = np.random.default_rng(8).standard_normal(24).tolist()
    with pytest.raises(Exception, match="InvalidInput.*invalid length"):
        model([[70.0, 0.2], z[:-1]])
    with pytest.raises(Exception, match="InvalidInput.*invalid length"):
        model([[70.0], z])
    with pytest.raises(Exception, match="InvalidInput.*mu_ac: unknown key"):
        model([[70.0, 0.2], z], {"model.compaction.mu_ac": 0.1})
    with pytest.raises(Exception, match="InvalidInput.*model.compaction.mu_acc: expected a float >= 0"):
        model([[70.0, -1.0], z])
    with pytest.raises(Exception, match="InvalidInput.*Expected 30 but got 24"):
        model([[70.0, 0.2], z], {"grid.cells": 30})  # the request's config sets the size of the normals
    with pytest.raises(Exception, match="InvalidInput.*grid.cells: expected an integer >= 4"):
        model([[70.0, 0.2], z], {"grid.cells": 2})
    assert model.get_input_sizes({"grid.cells": 30}) == [2, 30]  # a request's config overrides the study
    good = model([[70.0, 0.2], z])
    assert len(good[0]) == len(SOLVER_QUANTITIES) and all(np.isfinite(good[0]))


def test_the_server_listens_on_loopback_only(server):
    """The listening socket of the port is bound to 127.0.0.1 (/proc/net/tcp: local address 0100007F), not to
    every interface (00000000)."""
    url, _, _ = server
    port = int(url.rsplit(":", 1)[1])
    tables = [Path("/proc/net/tcp"), Path("/proc/net/tcp6")]
    if not tables[0].exists():
        pytest.skip("no /proc/net/tcp on this system")
    bound = []
    for table in tables:
        if table.exists():
            for line in table.read_text().splitlines()[1:]:
                local, state = line.split()[1], line.split()[3]
                address, hex_port = local.rsplit(":", 1)
                if int(hex_port, 16) == port and state == "0A":  # LISTEN
                    bound.append(address)
    assert bound == ["0100007F"], bound
