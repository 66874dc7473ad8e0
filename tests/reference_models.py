"""Plain-float references for the model tests, written independently of the package."""

import math

import numpy as np


def eq7(x, u, Ts=0.1, L=0.005):
    """The paper's bicycle, eq. (7), in plain floats: x = (px, py, theta, gamma), u = (v, delta)."""
    px, py, th, g = x
    v, d = u
    return np.array([px + Ts * math.cos(th) * v, py + Ts * math.sin(th) * v,
                     th + Ts * math.tan(g) * v / L, g + Ts * d])
