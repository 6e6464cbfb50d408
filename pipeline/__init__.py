"""hotspots pipeline: configuration, orchestration and I/O.

Importing it changes nothing in Numba: the solver's Numba settings (cache folder, ...) are made by
``solver/numba_setup.py`` when ``solver`` is first imported.
"""


def _version() -> str:
    """The version pyproject.toml declares (its one owner): from the installed distribution's metadata, or, in
    a checkout that is not installed, from the pyproject.toml beside the package."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("hotspots")
    except PackageNotFoundError:
        import os
        import tomllib

        path = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "pyproject.toml")
        try:
            with open(path, "rb") as fh:
                return str(tomllib.load(fh)["project"]["version"])
        except (OSError, KeyError, tomllib.TOMLDecodeError):
            return "unknown"


__version__ = _version()
