"""Files of a fleet run: atomic ``.npz`` writes, JSON-safe metadata, checkpoints.

A :class:`mpcc.FleetResult` saves through :func:`atomic_savez` (a reader or a
crash never sees a half-written file); a checkpoint is a result plus every
robot's last MPC solution (the warm start), so a resumed run ends bit for bit
where an uninterrupted one ends.
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import json
import os
import platform
import tempfile
from importlib import metadata as _importlib_metadata

import numpy as np

__all__ = ["FORMAT_TAG", "FORMAT_VERSION", "atomic_savez", "fingerprint", "jsonable", "load_checkpoint",
           "package_versions", "save_checkpoint"]

FORMAT_VERSION = 1
"""Version of the ``.npz`` layout written by :meth:`FleetResult.save`."""

FORMAT_TAG = "mpcc.FleetResult"


def atomic_savez(path, arrays):
    directory = os.path.dirname(os.path.abspath(path))
    fd, tmp = tempfile.mkstemp(prefix=".tmp-", suffix=".npz", dir=directory)
    try:
        # mkstemp makes the file private (0600); give it the permissions open() would
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        with os.fdopen(fd, "wb") as fh:
            np.savez(fh, **arrays)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise


def jsonable(obj):
    """Best-effort conversion of options and metadata to JSON (arrays -> lists)."""
    if isinstance(obj, dict):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return jsonable(obj.tolist())
    if isinstance(obj, (np.generic,)):
        return obj.item()
    if obj is None or isinstance(obj, (bool, int, float, str)):
        if isinstance(obj, float) and not np.isfinite(obj):
            return repr(obj)
        return obj
    return repr(obj)


def package_versions() -> dict:
    """Versions of Python and of the packages a result depends on (a new dict each call)."""
    return dict(_versions())


@functools.lru_cache(maxsize=1)
def _versions():
    # read once per process: importlib.metadata scans the installed distributions
    # (about 12 ms, 2 % of a whole paper reproduction)
    out = {"python": platform.python_version()}
    for pkg in ("mpcc", "numpy", "scipy", "casadi", "matplotlib"):
        try:
            out[pkg] = _importlib_metadata.version(pkg)
        except _importlib_metadata.PackageNotFoundError:
            out[pkg] = None
    return out


def fingerprint(x0, vertices, robot_models, md, record_predictions):
    h = hashlib.sha256()
    h.update(np.ascontiguousarray(x0).tobytes())
    h.update(np.ascontiguousarray(vertices, dtype=float).tobytes())
    for m in robot_models:
        for attr in ("A_x", "b_x", "A_u", "b_u", "C"):
            a = getattr(m, attr, None)
            if a is not None:
                h.update(np.ascontiguousarray(a, dtype=float).tobytes())
    keys = ("backend", "horizon", "options", "robot_options", "models", "density", "gate_tol")
    # the safety and time options enter only when used, so older checkpoints still resume
    extra = {k: md[k] for k in ("safety_radius", "dt", "reference_update")
             if md.get(k) not in (None, 0.0, "gate")}
    h.update(json.dumps({**{k: md[k] for k in keys}, **extra}, sort_keys=True).encode())
    h.update(bytes([record_predictions]))
    return h.hexdigest()


def _solution_arrays(prefix, sol):
    out = {}
    if sol is None:
        return out
    none_fields = []
    for f in dataclasses.fields(sol):
        value = getattr(sol, f.name)
        if value is None:
            none_fields.append(f.name)
            continue
        a = np.asarray(value)
        if a.dtype.kind == "O":
            raise TypeError(f"cannot checkpoint MPCSolution.{f.name} of type {type(value).__name__}")
        out[f"{prefix}{f.name}"] = a
    out[f"{prefix}__none__"] = np.array(json.dumps(none_fields))
    return out


def save_checkpoint(path, result, agents):
    extra = {}
    for ag in agents:
        extra.update(_solution_arrays(f"warm/{ag.index}/", ag.previous))
    result.metadata = {**result.metadata, "checkpoint": True}
    result.save(path, extra=extra)


def load_checkpoint(path, fingerprint):
    from ..control.mpc import MPCSolution
    from .result import FleetResult

    prev, extra = FleetResult.load(path, _with_extra=True)
    if prev.metadata.get("fingerprint") != fingerprint:
        raise ValueError(
            f"checkpoint {os.fspath(path)} was written by another set-up (x0, region, models, "
            "horizon, backend or options differ); remove it or pass another path"
        )
    M = prev.n_robots
    warm = []
    names = [f.name for f in dataclasses.fields(MPCSolution)]
    for i in range(M):
        prefix = f"warm/{i}/"
        if f"{prefix}__none__" not in extra:
            warm.append(None)
            continue
        none_fields = json.loads(str(extra[f"{prefix}__none__"]))
        kwargs = {}
        for n in names:
            if n in none_fields:
                kwargs[n] = None
            elif f"{prefix}{n}" in extra:
                a = extra[f"{prefix}{n}"]
                kwargs[n] = a.item() if a.ndim == 0 else a
            else:
                raise ValueError(f"checkpoint {os.fspath(path)}: robot {i} warm start misses {n!r}")
        warm.append(MPCSolution(**kwargs))
    return prev, warm
