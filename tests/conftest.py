"""Test-suite set-up shared by every test module.

The notebooks read ``MPCC_FAST`` to shorten their runs; setting it here (the
Makefile sets it too) means a plain ``pytest`` behaves like ``make test``.
The kernels nbmake starts inherit this environment.
"""

import os

os.environ.setdefault("MPCC_FAST", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("MPLBACKEND", "Agg")

# Property tests: no wall-clock deadlines (the machines are shared and noisy),
# and in CI (CI=true) a derandomised search, so a red run is reproducible.
from hypothesis import settings

settings.register_profile("mpcc", deadline=None)
settings.register_profile("mpcc-ci", deadline=None, derandomize=True)
settings.load_profile("mpcc-ci" if os.environ.get("CI") == "true" else "mpcc")
