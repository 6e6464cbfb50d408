# Software environment of every workflow rule (used with `snakemake --use-conda`; without it the rules run in
# the active virtual environment where `pip install -e .` put the `hotspots` command).
channels:
  - conda-forge
dependencies:
  - python>=3.11
  - numpy
  - numba
  - scipy
  - xarray
  - dask
  - netcdf4
  - pyyaml
  - matplotlib
  - pip
  - pip:
      - -e ../..
