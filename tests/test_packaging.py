"""The built-in defaults in a non-editable install: the build puts configs/paper.yaml into the
package, and the code reads it from there when the repository's configs/ is not beside the package."""
import os
import subprocess
import sys
from pathlib import Path

import pytest

from pipeline.config import DEFAULTS, yaml_load

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    """The package tree a wheel would hold: setuptools build_py of this repository (what `pip install .`
    copies into site-packages), built outside the repository."""
    lib = tmp_path_factory.mktemp("build") / "lib"
    r = subprocess.run([sys.executable, "-c", "from setuptools import setup; setup()", "-q", "build_py",
                        "--build-lib", str(lib)], cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    return lib


def test_the_build_ships_configs_paper_yaml_byte_for_byte(built):
    packaged = built / "pipeline" / "defaults" / "paper.yaml"
    assert packaged.is_file(), sorted(p.name for p in (built / "pipeline").iterdir())
    assert packaged.read_bytes() == (ROOT / "configs" / "paper.yaml").read_bytes()


def test_an_install_without_configs_reads_the_packaged_defaults(built, tmp_path):
    """The built package imported on its own (no configs/ beside it): DEFAULTS come from the packaged copy
    (pipeline/defaults/paper.yaml beside the built pipeline/config.py) and equal configs/paper.yaml."""
    assert not (built / "configs").exists()
    code = ("import json, pipeline, pipeline.config as c; "
            "print(json.dumps([pipeline.__file__, c.DEFAULTS_FILE, c.DEFAULTS]))")
    env = dict(os.environ, PYTHONPATH=str(built))
    r = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, env=env, capture_output=True, text=True,
                       timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    import json

    module, defaults_file, defaults = json.loads(r.stdout)
    assert Path(module).is_relative_to(built)  # the built tree, not the repository's editable package
    assert Path(defaults_file) == built / "pipeline" / "defaults" / "paper.yaml"
    assert defaults == json.loads(json.dumps(yaml_load((ROOT / "configs" / "paper.yaml").read_text())))
    assert defaults == json.loads(json.dumps(DEFAULTS))


def test_the_repository_reads_configs_paper_yaml_itself():
    """In a checkout (editable install) there is no second copy to go stale: the defaults are the file."""
    from pipeline import config

    assert not os.path.exists(config.PACKAGED_DEFAULTS_FILE)
    assert Path(config.DEFAULTS_FILE) == ROOT / "configs" / "paper.yaml"
