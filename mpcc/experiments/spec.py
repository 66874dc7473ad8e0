"""One run of Algorithm 1 described as plain data: the TOML run spec.

A spec has the tables ``region``, ``density`` (optional), ``fleet`` and
``run``, whose keys, types, defaults and meaning are listed in
``mpcc.experiments.schema`` (also ``python -m mpcc run --help``);
:class:`RunSpec` validates one against it (every unknown key is rejected, with
the closest accepted key suggested; the region's convexity and the density's
covariances are checked when the spec is read), builds the region, density, model and
initial states from it, and runs :func:`mpcc.simulate_mpcc`.  The same dicts
are what :func:`mpcc.sweep` sends to its workers: plain data, never CasADi
objects.

``mpcc.experiments.schema.EXAMPLE`` is an example spec (shown by ``python -m mpcc run
--help`` and on the docs' "Run specs" page).
"""

from __future__ import annotations

import copy
import dataclasses
import difflib
import hashlib
import importlib
import json
import math
import numbers
import os
import re

import numpy as np

from . import schema
from .schema import SECTIONS, SHIPPED_MODELS


class SpecError(ValueError):
    """A malformed run spec; the message names the key (and the run, in sweeps)."""


class SpecTypeError(SpecError, TypeError):
    """A spec value of the wrong type (a ``TypeError`` and a ``ValueError``)."""


def _where(key, run=None):
    return f"{key}" if run is None else f"run {run}: {key}"


def _unknown(keys, accepted, table, run=None):
    for key in keys:
        if key not in accepted:
            close = difflib.get_close_matches(str(key), list(accepted), n=1, cutoff=0.6)
            hint = f" (did you mean {(table + '.' if table else '') + close[0]!r}?)" if close else ""
            raise SpecError(
                f"{_where((table + '.' if table else '') + str(key), run)}: unknown key{hint}; "
                f"accepted: {sorted(accepted)}"
            )


def _number(value, key, run, minimum=None, integer=False, strict=False):
    ok = isinstance(value, numbers.Real) and not isinstance(value, bool)
    error = SpecError if ok else SpecTypeError
    if integer:
        ok = ok and float(value).is_integer()
    if ok:
        ok = math.isfinite(float(value))
    if ok and minimum is not None:
        ok = value > minimum if strict else value >= minimum
    if not ok:
        what = "an integer" if integer else "a finite number"
        if minimum is not None:
            what += f" {'>' if strict else '>='} {minimum}"
        raise error(f"{_where(key, run)}: must be {what}, got {value!r}")
    return int(value) if integer else float(value)


def _array(value, key, run, shape):
    """A float array of the given shape (None entries: any size >= 1)."""
    try:
        a = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise SpecTypeError(f"{_where(key, run)}: must be a numeric array, got {value!r}") from None
    if a.ndim != len(shape) or any(s is not None and s != n for s, n in zip(shape, a.shape)) \
            or 0 in a.shape:
        dims = ", ".join("n" if s is None else str(s) for s in shape)
        raise SpecError(f"{_where(key, run)}: must have shape ({dims}), got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise SpecError(f"{_where(key, run)}: must be finite")
    return a


def _plain(value, key, run):
    """TOML-representable plain data only (what a worker may receive)."""
    if isinstance(value, dict):
        return {str(k): _plain(v, f"{key}.{k}", run) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v, f"{key}[{i}]", run) for i, v in enumerate(value)]
    if isinstance(value, np.ndarray):
        return _plain(value.tolist(), key, run)
    if isinstance(value, np.generic):
        return value.item()
    if value is None or isinstance(value, (bool, int, float, str)):
        return value
    raise SpecTypeError(f"{_where(key, run)}: must be plain data (numbers, strings, lists, tables), "
                    f"got {type(value).__name__}")


def run_keys():
    """The keys a spec's ``[run]`` table accepts (a sorted list; see ``mpcc.experiments.schema``)."""
    return sorted(schema.run_table().accepted())


def _mpc_keys():
    """The ``[run]`` keys that are fields of :class:`mpcc.MPCOptions`."""
    from ..control.options import MPCOptions

    return set(MPCOptions.names()) & set(run_keys())


def _count(value, table, name, run, minimum):
    """An integer count >= ``minimum`` and <= the schema's documented maximum for it."""
    key = f"{table.name}.{name}"
    out = _number(value, key, run, minimum=minimum, integer=True)
    maximum = table.key(name).maximum
    if maximum is not None and out > maximum:
        raise SpecError(f"{_where(key, run)}: at most {maximum}, got {out}")
    return out


def _rows(array, table, name, run):
    """An array whose first dimension is a count of the schema (its maximum checked)."""
    maximum = table.key(name).maximum
    if maximum is not None and array.shape[0] > maximum:
        raise SpecError(f"{_where(table.name + '.' + name, run)}: at most {maximum} rows, got "
                        f"{array.shape[0]}")
    return array


# ----------------------------------------------------------------------------
# validation of the four tables
# ----------------------------------------------------------------------------
def _check_region(table, run):
    if not isinstance(table, dict):
        raise SpecTypeError(f"{_where('region', run)}: must be a table")
    accepted = schema.REGION.accepted()
    _unknown(table, accepted, "region", run)
    given = [k for k in accepted if k in table]
    if len(given) != 1:
        raise SpecError(f"{_where('region', run)}: give exactly one of {accepted}, "
                        f"got {given or 'none'}")
    kind = given[0]
    value = table[kind]
    if kind == "vertices":
        v = _array(value, "region.vertices", run, (None, 2))
        if v.shape[0] < 3:
            raise SpecError(f"{_where('region.vertices', run)}: needs at least 3 vertices")
        out = {"vertices": v.tolist()}
    elif kind == "box":
        b = _array(value, "region.box", run, (4,))
        if not (b[0] < b[2] and b[1] < b[3]):
            raise SpecError(f"{_where('region.box', run)}: must be [xmin, ymin, xmax, ymax] with "
                            f"xmin < xmax and ymin < ymax, got {b.tolist()}")
        out = {"box": b.tolist()}
    else:
        out = {"regular": _check_regular(value, run)}
    try:  # convexity, repeated vertices, area: checked now, not when the run is built
        _build_region(out)
    except (TypeError, ValueError) as exc:
        raise SpecError(f"{_where('region.' + kind, run)}: {exc}") from None
    return out


def _check_regular(value, run):
    table = schema.REGULAR
    if not isinstance(value, dict):
        raise SpecError(f"{_where('region.regular', run)}: must be a table "
                        "{ n = ..., radius = ..., center = [x, y], rotation = ... }")
    _unknown(value, table.accepted(), "region.regular", run)
    for key in ("n", "radius"):
        if key not in value:
            raise SpecError(f"{_where('region.regular.' + key, run)}: missing")
    return {
        "n": _count(value["n"], table, "n", run, minimum=3),
        "radius": _number(value["radius"], "region.regular.radius", run, minimum=0, strict=True),
        "center": _array(value.get("center", table.key("center").default),
                         "region.regular.center", run, (2,)).tolist(),
        "rotation": _number(value.get("rotation", table.key("rotation").default),
                            "region.regular.rotation", run),
    }


def _check_density(table, run):
    if table is None:
        return None
    if not isinstance(table, dict):
        raise SpecTypeError(f"{_where('density', run)}: must be a table")
    spec = schema.DENSITY
    if "kind" not in table:
        others = [k for k in table if k != "kind"]
        if others:
            kinds = [k for k in spec.kinds
                     if all(k in (_kinds_of(spec, key) or ()) for key in others)]
            raise SpecError(f"{_where('density.kind', run)}: missing; the keys {others} need a "
                            f"kind ({' or '.join(repr(k) for k in kinds) or list(spec.kinds)})")
    kind = table.get("kind", spec.key("kind").default)
    if kind not in spec.kinds:
        close = difflib.get_close_matches(str(kind), list(spec.kinds), n=1)
        hint = f" (did you mean {close[0]!r}?)" if close else ""
        raise SpecError(f"{_where('density.kind', run)}: unknown kind {kind!r}{hint}; "
                        f"accepted: {list(spec.kinds)}")
    accepted = spec.accepted(kind)
    for key in table:
        if key not in accepted and _kinds_of(spec, key):
            raise SpecError(f"{_where('density.' + key, run)}: not a key of kind {kind!r} (only of "
                            f"{' / '.join(repr(k) for k in _kinds_of(spec, key))}); "
                            f"accepted for {kind!r}: {accepted}")
    _unknown(table, accepted, "density", run)
    if kind == "uniform":
        return None
    for key in accepted:
        if spec.key(key).default is schema.REQUIRED and key not in table:
            raise SpecError(f"{_where('density.' + key, run)}: missing (kind = {kind!r})")
    out = {"kind": kind}
    if kind == "gaussian_mixture":
        means = _rows(_array(table["means"], "density.means", run, (None, 2)), spec, "means", run)
        out["means"] = means.tolist()
        k = means.shape[0]
    else:
        waypoints = _array(table["waypoints"], "density.waypoints", run, (None, None, 2))
        if waypoints.shape[0] < 2:
            raise SpecError(f"{_where('density.waypoints', run)}: needs at least 2 waypoints, "
                            f"got {waypoints.shape[0]}")
        _rows(waypoints, spec, "waypoints", run)
        out["waypoints"] = waypoints.tolist()
        k = waypoints.shape[1]
        out["period"] = _number(table["period"], "density.period", run, minimum=0, strict=True)
    out["covariances"] = _array(table["covariances"], "density.covariances", run,
                                (k, 2, 2)).tolist()
    if "weights" in table:
        out["weights"] = _array(table["weights"], "density.weights", run, (k,)).tolist()
    try:  # symmetric positive definite covariances, non-negative weights: checked now
        _build_density(out)
    except (TypeError, ValueError) as exc:
        raise SpecError(f"{_where('density', run)}: {exc}") from None
    return out


def _kinds_of(table, key):
    try:
        return table.key(key).kinds
    except KeyError:
        return None


def _check_fleet(table, run):
    if not isinstance(table, dict):
        raise SpecTypeError(f"{_where('fleet', run)}: must be a table")
    spec = schema.FLEET
    _unknown(table, spec.accepted(), "fleet", run)
    if "model" not in table:
        raise SpecError(f"{_where('fleet.model', run)}: missing (a shipped model "
                        f"{list(SHIPPED_MODELS)} or 'package.module:factory')")
    model = table["model"]
    if not isinstance(model, str) or not (model in SHIPPED_MODELS or ":" in model):
        close = difflib.get_close_matches(str(model), list(SHIPPED_MODELS), n=1)
        hint = f" (did you mean {close[0]!r}?)" if close else ""
        raise SpecError(f"{_where('fleet.model', run)}: {model!r} is neither a shipped model "
                        f"{list(SHIPPED_MODELS)} nor 'package.module:factory'{hint}")
    if model not in SHIPPED_MODELS:
        _check_factory_name(model, run)
    out = {"model": model}
    if "model_options" in table:
        if not isinstance(table["model_options"], dict):
            raise SpecError(f"{_where('fleet.model_options', run)}: must be a table of keyword "
                            "arguments of the model's factory")
        out["model_options"] = _plain(table["model_options"], "fleet.model_options", run)
    starts = [k for k in ("robots", "positions", "x0") if k in table]
    if len(starts) != 1:
        raise SpecError(f"{_where('fleet', run)}: give exactly one of robots (with seed), "
                        f"positions or x0; got {starts or 'none'}")
    if "seed" in table and starts != ["robots"]:
        raise SpecError(f"{_where('fleet.seed', run)}: only used with fleet.robots")
    if starts == ["robots"]:
        out["robots"] = _count(table["robots"], spec, "robots", run, minimum=1)
        if "seed" not in table:
            raise SpecError(f"{_where('fleet.seed', run)}: missing; random starts need an "
                            "explicit seed")
        out["seed"] = _number(table["seed"], "fleet.seed", run, minimum=0, integer=True)
    elif starts == ["positions"]:
        out["positions"] = _rows(_array(table["positions"], "fleet.positions", run, (None, 2)),
                                 spec, "positions", run).tolist()
    else:
        out["x0"] = _rows(_array(table["x0"], "fleet.x0", run, (None, None)),
                          spec, "x0", run).tolist()
    return out


def _check_run(table, run):
    if table is None:
        table = {}
    if not isinstance(table, dict):
        raise SpecTypeError(f"{_where('run', run)}: must be a table")
    spec = schema.run_table()
    _unknown(table, spec.accepted(), "run", run)
    out = {k: _plain(v, f"run.{k}", run) for k, v in table.items()}
    out["iterations"] = _count(table.get("iterations", spec.key("iterations").default), spec,
                               "iterations", run, minimum=0)
    for key, minimum in (("horizon", 1), ("max_cell_rows", 1), ("max_solver_iterations", 1), ("lookahead", 0)):
        if out.get(key) is not None:
            out[key] = _count(out[key], spec, key, run, minimum=minimum)
    if out.get("backend") is not None:
        from ..control.options import BACKENDS

        if out["backend"] not in BACKENDS:
            raise SpecError(f"{_where('run.backend', run)}: must be one of {list(BACKENDS)}, "
                            f"got {out['backend']!r}")
    for key in ("tol", "safety_radius", "gate_tol", "settle_radius", "optimal_cost"):
        if out.get(key) is not None:
            out[key] = _number(out[key], f"run.{key}", run, minimum=0)
    for key in ("dt",):
        if out.get(key) is not None:
            out[key] = _number(out[key], f"run.{key}", run, minimum=0, strict=True)
    if out.get("reference_update") is not None:
        from ..fleet.simulate import REFERENCE_UPDATES

        if out["reference_update"] not in REFERENCE_UPDATES:
            raise SpecError(f"{_where('run.reference_update', run)}: must be one of "
                            f"{', '.join(map(repr, REFERENCE_UPDATES))}, got {out['reference_update']!r}")
    if out.get("execution") is not None:
        _execution(out["execution"], run)
    if "record_predictions" in out and not isinstance(out["record_predictions"], bool):
        raise SpecTypeError(f"{_where('run.record_predictions', run)}: must be true or false, "
                            f"got {out['record_predictions']!r}")
    if "solver_options" in out:
        _check_solver_options(out["solver_options"], run)
    _mpc_options(out, run)  # every MPC option checked now, naming its key
    return out


def _execution(value, run):
    """The ``mpcc.Execution`` of ``run.execution`` (a mode, or a table of its fields)."""
    from ..fleet.execution import Execution

    if not isinstance(value, (str, dict)):
        raise SpecTypeError(f"{_where('run.execution', run)}: must be a mode or a table "
                            f"{{ mode, workers, time_limit }}, got {value!r}")
    fields = {"mode": value} if isinstance(value, str) else value
    try:
        return Execution(**fields)
    except (TypeError, ValueError) as exc:
        raise SpecError(f"{_where('run.execution', run)}: {exc}") from None


def _check_solver_options(options, run):
    """``run.solver_options`` against the schema's allow-list (no file, library or compiler)."""
    if options is None:
        return
    if not isinstance(options, dict):
        raise SpecTypeError(f"{_where('run.solver_options', run)}: must be a table of solver "
                            f"options, got {type(options).__name__}")
    allowed = schema.SOLVER_OPTIONS
    for key, value in options.items():
        where = _where(f"run.solver_options.{key}", run)
        if key not in allowed:
            close = difflib.get_close_matches(str(key), list(allowed), n=1, cutoff=0.8)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise SpecError(f"{where}: not an allowed solver option{hint}; a spec may set only "
                            "the options of the schema's allow-list (options that write or read "
                            "files, load libraries or run a compiler are refused; pass them to "
                            f"mpcc.MPCOptions in Python); allowed: {sorted(allowed)}")
        kind = allowed[key]
        if kind == schema._NUMBER:
            ok = isinstance(value, (bool, int, float)) and (isinstance(value, bool)
                                                            or math.isfinite(value))
        else:
            ok = isinstance(value, str) and value in kind
        if not ok:
            what = "a finite number or a boolean" if kind == schema._NUMBER else \
                f"one of {list(kind)}"
            raise (SpecError if isinstance(value, (bool, int, float, str)) else SpecTypeError)(
                f"{where}: must be {what}, got {value!r}")


def _mpc_options(run_table, run):
    """The :class:`mpcc.MPCOptions` of the run table's MPC keys (horizon and backend excepted,
    which ``simulate_mpcc`` takes itself); None when there are none."""
    from ..control.options import MPCOptions

    mpc = {k: v for k, v in run_table.items() if k in _mpc_keys() - {"horizon", "backend"}}
    if not mpc:
        return None
    try:
        return MPCOptions(**mpc)
    except (TypeError, ValueError) as exc:
        bad = [k for k in sorted(mpc) if not _valid_option(MPCOptions, k, mpc[k])]
        key = f"run.{bad[0]}" if len(bad) == 1 else "run"
        raise SpecError(f"{_where(key, run)}: {exc}") from None


def _normalise(d, run=None):
    if isinstance(d, RunSpec):
        return d.to_dict()
    if not isinstance(d, dict):
        raise SpecTypeError(f"{_where('spec', run)}: must be a dict (or RunSpec), got "
                        f"{type(d).__name__}")
    _unknown(d, SECTIONS, "", run)
    for key in ("region", "fleet"):
        if key not in d:
            raise SpecError(f"{_where(key, run)}: missing table [{key}]")
    out = {"region": _check_region(d["region"], run)}
    density = _check_density(d.get("density"), run)
    if density is not None:
        out["density"] = density
    out["fleet"] = _check_fleet(d["fleet"], run)
    out["run"] = _check_run(d.get("run"), run)
    if d.get("learning") is not None:
        out["learning"] = _check_learning(d["learning"], out.get("density"), run)
    return out


def _check_learning(table, density, run):
    """The ``[learning]`` table, checked by building its :class:`mpcc.ActiveLearning` once."""
    if not isinstance(table, dict):
        raise SpecTypeError(f"{_where('learning', run)}: must be a table")
    spec = schema.LEARNING
    _unknown(table, spec.accepted(), "learning", run)
    if density is not None and density.get("kind") == "moving_gaussian_mixture":
        raise SpecError(f"{_where('learning', run)}: learns a static density; [density] is moving")
    out = {k: _plain(v, f"learning.{k}", run) for k, v in table.items()}
    if "sensing_samples" in out:
        out["sensing_samples"] = _count(out["sensing_samples"], spec, "sensing_samples", run, minimum=0)
    for key in ("oracle",):
        if key in out and not isinstance(out[key], bool):
            raise SpecTypeError(f"{_where('learning.' + key, run)}: must be true or false, got {out[key]!r}")
    if out.get("kernel", "rbf") not in ("rbf", "matern52"):
        raise SpecError(f"{_where('learning.kernel', run)}: must be 'rbf' or 'matern52', got {out['kernel']!r}")
    try:
        _build_learning(out, _build_density(density) or (lambda q: np.ones(len(q))), None)
    except (TypeError, ValueError) as exc:
        bad = [k for k in out if k in str(exc)]
        raise SpecError(f"{_where('learning.' + bad[0] if bad else 'learning', run)}: {exc}") from None
    return out


def _build_learning(table, true_density, oracle):
    """The :class:`mpcc.ActiveLearning` of a checked ``[learning]`` table."""
    from ..fleet.learning import ActiveLearning

    kw = {k: v for k, v in table.items() if k != "oracle"}
    return ActiveLearning(true_density, oracle=oracle, **kw)


# ----------------------------------------------------------------------------
# building objects from a validated spec
# ----------------------------------------------------------------------------
def _build_region(table):
    from ..coverage.geometry import ConvexPolygon

    if "vertices" in table:
        return ConvexPolygon(np.asarray(table["vertices"], float))
    if "box" in table:
        return ConvexPolygon.box(*table["box"])
    r = table["regular"]
    return ConvexPolygon.regular(r["n"], r["radius"], center=tuple(r["center"]),
                                 rotation=r["rotation"])


def _build_density(table):
    import mpcc

    if table is None:
        return None
    if table["kind"] == "moving_gaussian_mixture":
        return mpcc.MovingGaussianMixture(np.asarray(table["waypoints"], float),
                                          table["covariances"], table.get("weights"),
                                          period=table["period"])
    return mpcc.GaussianMixture(table["means"], table["covariances"], table.get("weights"))


_DOTTED = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*(\.[A-Za-z_][A-Za-z0-9_]*)*$")


def _check_factory_name(name, run):
    """``package.module:factory``: an absolute dotted module and a dotted attribute."""
    module_name, _, attr = name.partition(":")
    form = "'package.module:factory' (an absolute module path, a colon, a callable's name)"
    if not module_name:
        raise SpecError(f"{_where('fleet.model', run)}: {name!r} has no module before the colon; "
                        f"expected {form}")
    if module_name.startswith("."):
        raise SpecError(f"{_where('fleet.model', run)}: {name!r} names the relative module "
                        f"{module_name!r}; relative imports are refused, expected {form}")
    if not _DOTTED.match(module_name):
        raise SpecError(f"{_where('fleet.model', run)}: {module_name!r} is not a dotted module "
                        f"path; expected {form}")
    if not attr or not _DOTTED.match(attr):
        raise SpecError(f"{_where('fleet.model', run)}: {name!r} has no valid factory name after "
                        f"the colon; expected {form}")


def _build_model(table, run=None):
    import mpcc

    name = table["model"]
    kwargs = table.get("model_options", {})
    if name in SHIPPED_MODELS:
        factory = getattr(mpcc, name)
    else:
        module_name, _, attr = name.partition(":")
        _check_factory_name(name, run)
        try:
            module = importlib.import_module(module_name)
        except ImportError as exc:
            raise SpecError(f"{_where('fleet.model', run)}: cannot import {module_name!r}: "
                            f"{exc} (python -m mpcc does not import from the current directory "
                            "unless given --allow-cwd-imports; docs/security.md)") from exc
        factory = module
        for part in attr.split("."):
            factory = getattr(factory, part, None)
        if not callable(factory):
            raise SpecError(f"{_where('fleet.model', run)}: {module_name!r} has no callable "
                            f"{attr!r}")
    try:
        model = factory(**kwargs)
    except TypeError as exc:
        raise SpecError(f"{_where('fleet.model_options', run)}: {name} rejected its options "
                        f"{kwargs}: {exc}") from exc
    if not isinstance(model, mpcc.Model):
        raise SpecError(f"{_where('fleet.model', run)}: {name} returned "
                        f"{type(model).__name__}, not an mpcc.Model")
    return model


def _build_x0(table, model, region, run=None):
    if "x0" in table:
        x0 = np.asarray(table["x0"], float)
        if x0.shape[1] != model.nx:
            raise SpecError(f"{_where('fleet.x0', run)}: rows must have nx = {model.nx} entries "
                            f"({table['model']}), got {x0.shape[1]}")
        return x0
    if "positions" in table:
        positions = np.asarray(table["positions"], float)
        key = "fleet.positions"
    else:
        positions = region.sample(table["robots"], np.random.default_rng(table["seed"]))
        key = "fleet.seed"
    inside = region.contains(positions)
    if not np.all(inside):
        i = int(np.flatnonzero(~np.asarray(inside))[0])
        raise SpecError(f"{_where(key, run)}: robot {i} at {positions[i].tolist()} is outside "
                        "the region")
    # other states 0: the least-norm state with C x = p (C selects the position)
    C = np.asarray(model.C, float)
    x0 = positions @ np.linalg.pinv(C).T
    if not np.allclose(x0 @ C.T, positions, rtol=0, atol=1e-12):
        raise SpecError(f"{_where(key, run)}: {table['model']}'s output C cannot place a robot at a "
                        "given position; give fleet.x0")
    return x0


@dataclasses.dataclass(frozen=True)
class Setup:
    """The objects a spec describes, ready for :func:`mpcc.simulate_mpcc`."""

    model: object
    """the fleet's Model (one for every robot)"""
    x0: np.ndarray
    """(M, nx) initial states"""
    region: object
    """ConvexPolygon"""
    density: object
    """GaussianMixture or None (uniform)"""
    iterations: int
    """K"""
    options: dict
    """keyword arguments of simulate_mpcc besides the above"""


# ----------------------------------------------------------------------------
# RunSpec
# ----------------------------------------------------------------------------
@dataclasses.dataclass(frozen=True)
class RunSpec:
    """One run of Algorithm 1 as plain data (the TOML run spec of ``mpcc.experiments.schema``).

    Build it with :meth:`from_dict` or :meth:`from_toml`, which validate
    every key; the constructor takes the four tables as they are.

    Examples
    --------
    >>> import mpcc
    >>> spec = mpcc.RunSpec.from_dict({
    ...     "region": {"box": [0, 0, 1, 1]},
    ...     "fleet": {"model": "Bicycle", "robots": 4, "seed": 0},
    ...     "run": {"iterations": 2, "horizon": 5}})
    >>> spec.fleet["robots"]
    4
    """

    region: dict
    """``vertices = [[x, y], ...]`` | ``box = [xmin, ymin, xmax, ymax]`` |
    ``regular = {n, radius, center, rotation}`` (exactly one)."""
    fleet: dict
    """``model`` (shipped name or ``"package.module:factory"``), ``model_options``
    (keyword arguments of the factory), and one of ``robots`` + ``seed`` (uniform
    random positions in the region, other states 0), ``positions`` ``(M, 2)`` or
    ``x0`` ``(M, nx)``."""
    run_options: dict = dataclasses.field(default_factory=dict)
    """The ``[run]`` table: ``iterations`` (default 100), ``horizon``, ``backend``, ``tol``,
    ``safety_radius``, ``gate_tol``, ``optimal_cost`` and any MPC option
    (``mpcc.experiments.spec.run_keys()`` lists what this build accepts)."""
    density: dict = None
    """None (uniform) or ``{kind = "gaussian_mixture", means, covariances, weights}`` or
    ``{kind = "moving_gaussian_mixture", waypoints, period, covariances, weights}``."""
    learning: dict = None
    """None, or the ``[learning]`` table (``strategy``, ``noise_std``, ``beta``, ``sensing_radius``,
    ...): the density is then learned from the robots' measurements of ``density``."""
    source: str = dataclasses.field(default=None, compare=False, repr=False)
    """The file the spec was read from (named in error messages), or None."""

    # -- construction ---------------------------------------------------------
    @classmethod
    def from_dict(cls, d, *, run=None):
        """Validate a spec dict (a RunSpec is returned as it is).

        Parameters
        ----------
        d : dict
            The tables ``region``, ``density`` (optional), ``fleet``, ``run``.
        run : int, optional
            Index of the run in a sweep, named in error messages.

        Raises
        ------
        ValueError
            (:class:`SpecError`) naming the key, e.g. ``run.horizion: unknown key
            (did you mean 'horizon'?)``, and the run when given.
        """
        if isinstance(d, RunSpec):
            return d
        norm = _normalise(copy.deepcopy(d), run)
        return cls(region=norm["region"], fleet=norm["fleet"], run_options=norm["run"],
                   density=norm.get("density"), learning=norm.get("learning"))

    @classmethod
    def from_toml(cls, path):
        """Read and validate a TOML run spec file.

        Parameters
        ----------
        path : str or os.PathLike
            The ``.toml`` file.

        Returns
        -------
        RunSpec
        """
        data = _read_toml(path)
        try:
            spec = cls.from_dict(data)
        except SpecError as exc:
            raise SpecError(f"{os.fspath(path)}: {exc}") from None
        return dataclasses.replace(spec, source=os.fspath(path))

    @classmethod
    def from_result(cls, result, *, trusted=False):
        """The spec stored in a saved run, to run it again: an explicit action.

        Loading and plotting a file never rebuild its run.  A spec whose
        ``fleet.model`` is ``"module:factory"`` names code that :meth:`build`
        would import and call, so it is refused unless the caller says the file
        is ``trusted`` (it came from a source they would run code from).
        Validating the spec calls nothing.

        Parameters
        ----------
        result : FleetResult
            A loaded result (``metadata["spec"]``, written by :meth:`run`).
        trusted : bool
            Accept a ``module:factory`` model.

        Returns
        -------
        RunSpec

        Raises
        ------
        ValueError
            (:class:`SpecError`) no spec in the file, an invalid spec, or a
            ``module:factory`` model without ``trusted=True``.
        """
        metadata = getattr(result, "metadata", None)
        data = metadata.get("spec") if isinstance(metadata, dict) else None
        if not isinstance(data, dict):
            raise SpecError("the result holds no run spec (metadata['spec'])")
        spec = cls.from_dict(data)
        model = spec.fleet["model"]
        if model not in SHIPPED_MODELS and not trusted:
            raise SpecError(f"fleet.model: the file names the factory {model!r}, which building "
                            "the run would import and call; pass trusted=True only for a file "
                            "from a source you would run code from")
        return spec

    def to_dict(self):
        """The spec as a plain dict (what :meth:`from_dict` reads back)."""
        out = {"region": copy.deepcopy(self.region)}
        if self.density is not None:
            out["density"] = copy.deepcopy(self.density)
        out["fleet"] = copy.deepcopy(self.fleet)
        out["run"] = copy.deepcopy(self.run_options)
        if self.learning is not None:
            out["learning"] = copy.deepcopy(self.learning)
        return out

    def key(self):
        """A short hash of the canonical spec: equal specs, equal keys."""
        text = json.dumps(self.to_dict(), sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(text.encode()).hexdigest()[:16]

    # -- running ----------------------------------------------------------------
    def build(self, *, run=None):
        """The region, density, model and x0 the spec describes (a ``Setup``).

        Parameters
        ----------
        run : int or str, optional
            The run's label in a sweep, named in error messages.

        Raises
        ------
        ValueError
            (:class:`SpecError`) a model that cannot be built, starts outside the
            region, an x0 that violates the model's constraints; the message names
            the spec's file (when read from one) and the key.
        """
        try:
            return self._build(run)
        except SpecError as exc:
            if self.source is None:
                raise
            raise SpecError(f"{self.source}: {exc}") from None

    def _build(self, run):
        region = _build_region(self.region)
        density = _build_density(self.density)
        model = _build_model(self.fleet, run)
        x0 = _build_x0(self.fleet, model, region, run)
        constrained = model.with_region(region)
        for i, x in enumerate(x0):
            try:
                constrained.validate_state(x, name=f"x0[{i}]")
            except ValueError as exc:
                raise SpecError(f"{_where('fleet', run)}: robot {i}: initial state outside its "
                                f"constraints: {exc}") from None
        mpc_names = _mpc_keys() - {"horizon", "backend"}
        options = {k: v for k, v in self.run_options.items()
                   if k != "iterations" and k not in mpc_names}
        if "seed" in self.fleet:
            options["seed"] = self.fleet["seed"]  # recorded in the result's metadata
        if "execution" in options:
            options["execution"] = _execution(options["execution"], run)
        mpc_options = _mpc_options(self.run_options, run)
        if mpc_options is not None:
            options["mpc_options"] = mpc_options
        return Setup(model=model, x0=x0, region=region, density=density,
                     iterations=self.run_options.get("iterations", 100), options=options)

    def run(self, progress=True, **extra):
        """Run Algorithm 1 on the spec; returns the :class:`mpcc.FleetResult`.

        ``extra`` are further keyword arguments of :func:`mpcc.simulate_mpcc`
        (``callback``, ``checkpoint``, ...).  The spec is stored in the
        result's ``metadata["spec"]`` (so ``python -m mpcc plot`` can draw the
        density).

        Parameters
        ----------
        progress : bool
            Show a progress bar.
        **extra
            Further keyword arguments of :func:`mpcc.simulate_mpcc`.
        """
        setup = self.build()
        density, options = setup.density, {**setup.options, **extra}
        if self.learning is not None:       # Φ is measured, not given; the oracle knows it
            true = density if density is not None else _uniform()
            oracle = None
            if self.learning.get("oracle"):
                oracle = _simulate()(setup.model, setup.x0, setup.region, density=density,
                                     iterations=setup.iterations, progress=progress, **options)
            options["learning"] = _build_learning(self.learning, true, oracle)
            density = None
        result = _simulate()(setup.model, setup.x0, setup.region, density=density,
                                    iterations=setup.iterations, progress=progress, **options)
        result.metadata["spec"] = self.to_dict()
        return result


def _uniform():
    from ..coverage.density import UniformDensity

    return UniformDensity(1.0)


def _valid_option(options, key, value):
    try:
        options(**{key: value})
    except (TypeError, ValueError):
        return False
    return True


def _simulate():
    import mpcc

    return mpcc.simulate_mpcc


def _toml():
    """The TOML reader: ``tomllib`` (Python >= 3.11) or ``tomli``."""
    try:
        import tomllib
    except ModuleNotFoundError:  # Python 3.10
        import tomli as tomllib
    return tomllib


def _read_toml(path):
    tomllib = _toml()
    path = os.fspath(path)
    try:
        with open(path, "rb") as fh:
            return tomllib.load(fh)
    except FileNotFoundError:
        raise
    except tomllib.TOMLDecodeError as exc:
        raise SpecError(f"{path}: not valid TOML: {exc}") from None
