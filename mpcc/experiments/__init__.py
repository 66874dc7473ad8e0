"""Experiments: the paper's Section 6 set-up, run specs (TOML) and sweeps on Dask."""
