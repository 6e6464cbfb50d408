"""One realization of the solver as an UM-Bridge model (``hotspots serve``, docs/sensitivity.md).

UM-Bridge (umbridge on PyPI) lets UQ software (UQLab, MUQ, QMCPy, or any UM-Bridge client) call a model over
HTTP.  The model here, named ``hotspots``, is one realization of the study's config, evaluated exactly as a
sensitivity run is (:func:`pipeline.sensitivity.analysis.evaluate_realization`: the same config, field, batch and
quantities, so the same bits as ``hotspots simulate`` of the same realization):

- **inputs**: two vectors, ``[parameters, normals]``: the values of the ``--parameter`` config key paths (SI; by
  default the inputs of the config's sensitivity block), in order, and the grid.cells standard normals behind
  the porosity field (pipeline.run.fields.porosity_from_normals, as subset simulation uses them);
- **config** (the request's JSON object): further config overrides, ``{"key.path": value, ...}``, applied like
  ``-s key.path=value`` before the parameters (``{"grid.cells": 400}`` changes the size of the normals);
- **outputs**: one vector, the per-realization quantities in the order of :data:`pipeline.config.SOLVER_QUANTITIES`
  (or ``sensitivity.quantities``).

A bad request (a wrong input size, an unknown config key, a value the key refuses, normals whose field leaves
the bounds) gets an UM-Bridge error of type ``InvalidInput``, a realization that fails one of type
``NumericalFailure``; the server keeps serving.  umbridge's ``serve_models`` binds every interface and lets
an exception in the model escape as an HTTP 500 without the JSON body its client reads, so its aiohttp
application is given a loopback host and a middleware that turns exceptions into UM-Bridge errors (the
``web`` namespace umbridge's server module uses is replaced by a copy with those two changes; aiohttp
itself is untouched).  Evaluations run one at a time.
"""
from __future__ import annotations

import functools
import json
import sys
import types

import numpy as np
import umbridge

from ..config import SOLVER_QUANTITIES, ConfigError, config_from_dict
from ..errors import NumericalFailure
from .analysis import RunSpec, evaluate_realization, n_normals, run_spec

MODEL_NAME = "hotspots"
LOOPBACK = "127.0.0.1"


def _one_line(exc: BaseException) -> str:
    return " | ".join(" ".join(str(line).split()) for line in str(exc).splitlines()) or type(exc).__name__


def server_spec(cfg, parameters=None, sigma_index: int = 0) -> RunSpec:
    """The RunSpec of the served model: ``parameters`` (config key paths) or the sensitivity block's inputs."""
    if parameters is None and cfg.sensitivity is not None and cfg.sensitivity.model == "solver":
        return run_spec(cfg)
    keys = tuple(parameters or ())
    for key in keys:  # each key must be a value of the contract: checked by applying the key's current value
        path = key.split(".")
        value = cfg.to_dict()
        try:
            for part in path:
                value = value[part]
        except (KeyError, TypeError):
            raise ConfigError(f"--parameter {key}: unknown config key path") from None
    return RunSpec("solver", keys, SOLVER_QUANTITIES, None, sigma_index)


class RealizationModel(umbridge.Model):
    """The UM-Bridge model ``hotspots``: one realization of ``cfg`` with the inputs of ``spec``."""

    def __init__(self, cfg, spec: RunSpec, threads: int = 1):
        super().__init__(MODEL_NAME)
        self.cfg, self.spec, self.threads = cfg, spec, threads

    def _config(self, config):
        """The study's config with the request's overrides (a JSON object of key paths to values)."""
        if not config:
            return self.cfg
        if not isinstance(config, dict):
            raise ConfigError(f"config: expected a JSON object of config key paths to values, got {config!r}")
        d = self.cfg.to_dict()
        d.pop("sensitivity", None)
        overrides = [f"{key}={json.dumps(value)}" for key, value in config.items()]
        return config_from_dict(d, overrides)

    def get_input_sizes(self, config={}):  # noqa: B006 - umbridge's signature
        return [len(self.spec.keys), n_normals(self._config(config))]

    def get_output_sizes(self, config={}):  # noqa: B006
        return [len(self.spec.quantities)]

    def __call__(self, parameters, config={}):  # noqa: B006
        cfg = self._config(config)
        values, z = parameters
        z = np.asarray(z, float)
        if not np.isfinite(z).all() or not np.isfinite(np.asarray(values, float)).all():
            raise ConfigError("input: expected finite parameters and finite standard normals")
        try:
            q, status = evaluate_realization(cfg, self.spec, values, z, self.threads)
        except ValueError as e:
            raise ConfigError(_one_line(e)) from None
        if status != 0 or not np.isfinite(q).all():
            from solver.state import STATUS_REASONS

            reason = STATUS_REASONS[status] if status else "a quantity is not defined (no front at t_h?)"
            raise NumericalFailure(f"the realization failed: {reason} (status {status})")
        return [[float(v) for v in q]]

    def supports_evaluate(self):
        return True


def _web_namespace(host: str, log):
    """A copy of the aiohttp.web namespace whose run_app binds ``host`` and whose Application turns exceptions
    of the handlers into UM-Bridge error responses."""
    from aiohttp import web

    @web.middleware
    async def errors(request, handler):
        try:
            return await handler(request)
        except web.HTTPException:
            raise
        except Exception as exc:  # every model error becomes a JSON error the umbridge client reports
            kind = "NumericalFailure" if isinstance(exc, NumericalFailure) else "InvalidInput"
            message = _one_line(exc)
            log(f"{kind}: {message}")
            return web.json_response({"error": {"type": kind, "message": message}}, status=400)

    ns = types.SimpleNamespace(**{k: v for k, v in vars(web).items() if not k.startswith("__")})
    ns.run_app = functools.partial(web.run_app, host=host, print=lambda text: log(text.strip()))
    ns.Application = functools.partial(web.Application, middlewares=[errors])
    return ns


def serve(cfg, port: int, spec: RunSpec, threads: int = 1, host: str = LOOPBACK,
          log=lambda m: print(f"[hotspots] {m}", file=sys.stderr, flush=True)) -> None:
    """Serve the model on http://host:port until interrupted."""
    import umbridge.um as um

    m = RealizationModel(cfg, spec, threads)
    log(f"model {MODEL_NAME!r}: inputs [{len(spec.keys)} parameters ({', '.join(spec.keys) or 'none'}), "
        f"{n_normals(cfg)} standard normals], outputs [{', '.join(spec.quantities)}]")
    um.web = _web_namespace(host, log)
    um.serve_models([m], port=port, max_workers=1)
