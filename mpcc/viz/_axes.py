"""Small helpers every plot of :mod:`mpcc.viz` shares."""

from __future__ import annotations

import numpy as np

__all__ = ["closed", "new_axes"]


def new_axes(ax, figsize=(4.5, 4.5)):
    """``ax``, or the Axes of a new figure of size ``figsize`` when ``ax`` is None."""
    if ax is not None:
        return ax
    import matplotlib.pyplot as plt

    _, ax = plt.subplots(figsize=figsize)
    return ax


def closed(vertices):
    """``(n, 2)`` vertices with the first repeated at the end, for drawing a closed outline."""
    v = np.asarray(vertices, dtype=float)
    return np.vstack([v, v[:1]])
