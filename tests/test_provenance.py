"""The provenance of outputs (pipeline/provenance.py): the commit of the checkout the package runs from, or
"unknown" outside one or without git; library versions, "not installed" for a missing one; one line for the
figure footers that names a different commit of the data."""
import subprocess
from pathlib import Path

from pipeline import provenance as prov

ROOT = Path(__file__).resolve().parents[1]


def test_commit_of_this_checkout():
    head = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "HEAD"], capture_output=True, text=True)
    commit, tree = prov.git_state()
    if head.returncode != 0:
        assert (commit, tree) == ("unknown", "unknown")
        return
    assert commit == head.stdout.strip() and len(commit) == 40
    dirty = subprocess.run(["git", "-C", str(ROOT), "status", "--porcelain", "--untracked-files=no"],
                           capture_output=True, text=True).stdout.strip()
    assert tree == ("modified" if dirty else "clean")


def test_outside_a_checkout_or_without_git_the_commit_is_unknown(tmp_path, monkeypatch):
    monkeypatch.setattr(prov, "ROOT", tmp_path)  # an installed package: no repository around it
    assert prov.git_state() == ("unknown", "unknown")
    monkeypatch.setattr(prov, "ROOT", ROOT)
    monkeypatch.setenv("PATH", str(tmp_path))  # no git on PATH
    assert prov.git_state() == ("unknown", "unknown")


def test_a_package_inside_another_repository_is_not_that_repository(tmp_path, monkeypatch):
    """A wheel installed in a virtual environment inside some project's checkout: that project's commit is not
    the package's."""
    subprocess.run(["git", "init", "-q", str(tmp_path)], check=True)
    subprocess.run(["git", "-C", str(tmp_path), "-c", "user.name=t", "-c", "user.email=t@t", "commit", "-q",
                    "--allow-empty", "-m", "x"], check=True)
    inner = tmp_path / "venv" / "site-packages"
    inner.mkdir(parents=True)
    monkeypatch.setattr(prov, "ROOT", inner)
    assert prov.git_state() == ("unknown", "unknown")
    monkeypatch.setattr(prov, "ROOT", tmp_path)
    assert prov.git_state()[0] != "unknown"


def test_versions_and_a_missing_library(monkeypatch):
    import numpy

    monkeypatch.setattr(prov, "LIBRARIES", ("numpy", "no-such-distribution-hotspots"))
    v = prov.library_versions()
    assert v == {"numpy": numpy.__version__, "no-such-distribution-hotspots": "not installed"}


def test_footer_line_names_the_data_commit_when_it_differs():
    p = prov.provenance()
    line = prov.provenance_line()
    assert line.startswith(f"code {p['code_commit']} ({p['code_tree']} tree); numpy ")
    assert line.endswith(f"CPU {p['host_cpu']}")
    assert prov.provenance_line({"code_commit": p["code_commit"]}) == line
    other = prov.provenance_line({"code_commit": "0" * 40, "code_tree": "clean"})
    assert other == line + f"; data made by code {'0' * 40} (clean tree)"
