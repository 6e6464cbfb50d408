"""Glue between Snakemake's ``config`` dict and the hotspots config contract (used by the Snakefile).

Snakemake parses ``--configfile`` with YAML 1.1 rules, which read ``1.0e5`` as a string; the numbers are
restored here.  ``--config set='["grid.cells=400"]'`` applies dotted overrides like ``hotspots -s``.
The resolved config is written once per study to ``results/<study>/config.yaml`` (only when its content
changes, so a rerun does not invalidate finished chunks) and every rule passes that file to ``hotspots``.
"""
from __future__ import annotations

import re
import sys
from pathlib import Path

from .config import ConfigError, config_from_dict, yaml_load

DEFAULT_STUDY = Path(__file__).resolve().parents[1] / "configs" / "paper.yaml"
_EXP_FLOAT = re.compile(r"^[-+]?(\d+\.?\d*|\.\d+)[eE][-+]?\d+$")
FIGURES = ("fig3_profiles.png", "fig4_means_vs_sigma.png", "fig5_mean_fields.png", "fig6_probe.png",
           "fig7_residence.png", "convergence_probe.png")


def _restore_numbers(v):
    if isinstance(v, dict):
        return {k: _restore_numbers(x) for k, x in v.items()}
    if isinstance(v, list):
        return [_restore_numbers(x) for x in v]
    if isinstance(v, str) and _EXP_FLOAT.match(v.strip()):
        return float(v)
    return v


def resolve(snakemake_config: dict):
    """Config object and the resolved-config path from Snakemake's ``config``; exits 2 on a bad config."""
    raw = _restore_numbers(dict(snakemake_config))
    overrides = raw.pop("set", []) or []
    if isinstance(overrides, str):
        overrides = [overrides]
    if "study" not in raw:  # no --configfile: the default study, with any --config keys on top
        base = yaml_load(DEFAULT_STUDY.read_text())
        base.update(raw)
        raw = base
    try:
        cfg = config_from_dict(raw, overrides)
    except ConfigError as e:
        for line in e.errors:
            print(f"config error: {line}", file=sys.stderr)
        sys.exit(2)
    path = Path("results") / cfg.study / "config.yaml"
    text = cfg.to_yaml()
    if not path.exists() or path.read_text() != text:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(".yaml.tmp")
        tmp.write_text(text)
        tmp.replace(path)
    return cfg, str(path)
