"""Imports of optional dependencies: one clear error naming the extra that installs them.

The core (``import mpcc``, the command line, Algorithm 1, the plots) needs none of them;
the notebook panels need ``mpcc[lab]`` (ipywidgets), sweeps on a cluster ``mpcc[dask]``.
"""

from __future__ import annotations

import importlib

EXTRAS = {"ipywidgets": "lab", "IPython": "lab", "distributed": "dask", "dask": "dask",
          "sklearn": "learning"}
"""Optional module -> the extra of ``pip install 'mpcc[EXTRA]'`` that installs it."""


def require(module, feature):
    """Import an optional dependency, or raise one ``ModuleNotFoundError`` naming its extra.

    Parameters
    ----------
    module : str
        The module to import (a key of :data:`EXTRAS`).
    feature : str
        What needs it, for the message (``"mpcc.viz.fleet_explorer"``).

    Returns
    -------
    module

    Raises
    ------
    ModuleNotFoundError
        ``mpcc.sweep on Dask needs distributed, which is not installed: pip install 'mpcc[dask]'``.
    """
    if module not in EXTRAS:
        raise ValueError(f"{module!r} is not an optional dependency of mpcc ({sorted(EXTRAS)})")
    try:
        return importlib.import_module(module)
    except ModuleNotFoundError as exc:
        if exc.name is not None and exc.name.split(".")[0] != module.split(".")[0]:
            raise  # the module is there, one of its own imports is not
        raise ModuleNotFoundError(
            f"{feature} needs {module}, which is not installed: pip install "
            f"'mpcc[{EXTRAS[module]}]'", name=module) from None
