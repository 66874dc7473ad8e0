"""The run-spec and sweep schema: every table, key, type, default and meaning, in one place.

:class:`mpcc.RunSpec` validates against it (the keys a table accepts, what is
required, the documented maximum of every count), ``python -m mpcc run --help``
and ``sweep --help`` print it (:func:`help_text`) and the documentation's
"Run specs" page is generated from it (:func:`markdown`).  Adding a key or a
table means adding it here; the validation, the help and the docs follow.

A :class:`Key` with ``kinds`` belongs to those kinds of its table only (the
``[density]`` table's keys depend on its ``kind``).  The ``[run]`` table also
takes every field of :class:`mpcc.MPCOptions` (except ``ingredients``, an
object); those rows are read from the dataclass (default and the first
sentence of its field docstring), so they never drift from it.
"""

from __future__ import annotations

import ast
import dataclasses
import functools
import inspect
import itertools
import textwrap

from .._validate import LIMITS

REQUIRED = "required"
"""The default of a key a spec must give."""


@dataclasses.dataclass(frozen=True)
class Key:
    """One key of a spec table."""

    name: str
    """The key as written in TOML."""
    type: str
    """Its type in words (``"int"``, ``"float"``, ``"(M, 2) array"``, ``"table"``, ...)."""
    default: object
    """The value used when the key is absent; :data:`REQUIRED`, or None for "not set"."""
    meaning: str
    """What it does (one or two sentences)."""
    maximum: object = None
    """The documented maximum of a count (checked when the spec is read), or None."""
    kinds: tuple = None
    """The table kinds this key belongs to (``[density]``), or None for every kind."""


@dataclasses.dataclass(frozen=True)
class Table:
    """One table of a spec: its keys and what it is for."""

    name: str
    """The table's name (``"region"``, ``"region.regular"``, ``"sweep"``)."""
    meaning: str
    """What the table describes."""
    keys: tuple
    """Its :class:`Key` rows, in the order of the docs."""
    required: bool = False
    """Whether a spec must have the table."""
    kinds: tuple = None
    """The accepted values of its ``kind`` key, when it has one."""

    def key(self, name):
        """The :class:`Key` called ``name`` (KeyError when the table has none)."""
        for k in self.keys:
            if k.name == name:
                return k
        raise KeyError(f"{self.name}.{name}")

    def accepted(self, kind=None):
        """The names of the keys the table accepts (for ``kind`` when the table has kinds)."""
        return [k.name for k in self.keys if k.kinds is None or kind in k.kinds]


# ----------------------------------------------------------------------------------------
# the tables
# ----------------------------------------------------------------------------------------
SHIPPED_MODELS = ("Bicycle", "Unicycle", "DragDoubleIntegrator")
"""Model names a spec may give as ``fleet.model`` without a module path."""

REGION = Table("region", "The convex region Q to cover: exactly one of the three keys.", (
    Key("vertices", "(n, 2) array", None,
        "Vertices of a convex polygon, n >= 3, any orientation; checked (convex, no repeated "
        "vertex, positive area) when the spec is read."),
    Key("box", "[xmin, ymin, xmax, ymax]", None, "An axis-aligned rectangle."),
    Key("regular", "table", None, "A regular polygon, the table ``[region.regular]``."),
), required=True)

REGULAR = Table("region.regular", "A regular n-gon (``mpcc.ConvexPolygon.regular``).", (
    Key("n", "int >= 3", REQUIRED, "Number of vertices.", maximum=LIMITS["vertices"]),
    Key("radius", "float > 0", REQUIRED, "Distance from the centre to every vertex."),
    Key("center", "[x, y]", [0.0, 0.0], "The centre."),
    Key("rotation", "float", 0.0, "Angle of the first vertex, radians."),
))

_MIXTURES = ("gaussian_mixture", "moving_gaussian_mixture")
DENSITY = Table("density", "The density Φ (optional; default uniform, Φ = 1).", (
    Key("kind", "str", "uniform",
        "``\"uniform\"``, ``\"gaussian_mixture\"`` (``mpcc.GaussianMixture``) or "
        "``\"moving_gaussian_mixture\"`` (``mpcc.MovingGaussianMixture``, means moving along "
        "closed polylines)."),
    Key("means", "(k, 2) array", REQUIRED, "The k means.", kinds=("gaussian_mixture",)),
    Key("waypoints", "(W, k, 2) array", REQUIRED,
        "W >= 2 waypoints of the k means; they move at constant speed along the closed polyline "
        "through them.", kinds=("moving_gaussian_mixture",)),
    Key("period", "float > 0", REQUIRED, "Seconds for one lap of the waypoints.",
        kinds=("moving_gaussian_mixture",)),
    Key("covariances", "(k, 2, 2) array", REQUIRED, "Symmetric positive definite covariances.",
        kinds=_MIXTURES),
    Key("weights", "(k,) array", None, "Non-negative weights (default equal).", kinds=_MIXTURES),
), kinds=("uniform", *_MIXTURES))

FLEET = Table("fleet", "The robots: their model and where they start (exactly one of "
              "``robots`` with ``seed``, ``positions`` or ``x0``).", (
    Key("model", "str", REQUIRED,
        f"A shipped model ({', '.join(SHIPPED_MODELS)}) or ``\"package.module:factory\"``, a "
        "callable returning an ``mpcc.Model`` (e.g. ``\"mpcc.examples.differential_drive:differential_drive\"``)."),
    Key("model_options", "table", {}, "Keyword arguments of the model's factory."),
    Key("robots", "int >= 1", None,
        "Number of robots M, placed uniformly at random in the region (other states 0).",
        maximum=LIMITS["robots"]),
    Key("seed", "int >= 0", None, "Seed of the random starts (required with ``robots``)."),
    Key("positions", "(M, 2) array", None, "Start positions (other states 0).",
        maximum=LIMITS["robots"]),
    Key("x0", "(M, nx) array", None, "Full initial states.", maximum=LIMITS["robots"]),
), required=True)

# the run table's own keys; the MPCOptions fields are added by run_table()
_RUN_OWN = (
    Key("iterations", "int >= 0", 100, "Number K of iterations of Algorithm 1.",
        maximum=LIMITS["iterations"]),
    Key("tol", "float >= 0", None,
        "Stop once every robot is within ``tol`` times the region's diameter of its centroid."),
    Key("safety_radius", "float >= 0", 0.0,
        "Robot footprint radius r: robots stay >= 2 r apart (buffered Voronoi cells)."),
    Key("dt", "float > 0", None,
        "Seconds per iteration for a moving density (default: the model's sampling time)."),
    Key("gate_tol", "float >= 0", None, "Tolerance of the reference gate (Algorithm 1, line 8)."),
    Key("reference_update", "str", None,
        "``\"fixed-point\"`` (default for a static density: the gate on the centroids, the robots "
        "tracking Lloyd's fixed point with the path cost), ``\"gate\"`` (Algorithm 1 as the paper "
        "states it), ``\"centroids\"`` or ``\"predicted\"`` (default for a moving one: the centroids "
        "``lookahead`` steps ahead)."),
    Key("lookahead", "int >= 0", None,
        "Steps of the prediction of ``reference_update = \"predicted\"`` (default 5)."),
    Key("settle_radius", "float >= 0", None,
        "Relaxation of the gate: a robot within this distance of its reference never blocks "
        "an update, and once every robot is within it the references move on (default: the "
        "controllers' arrival radius, target_tolerance + 2 norm_epsilon; 0: the paper's gate)."),
    Key("max_cell_rows", "int >= 1", None,
        "Half-planes per buffered cell the MPC is built for (with ``safety_radius``).",
        maximum=LIMITS["robots"]),
    Key("record_predictions", "bool", True, "Store every robot's predicted horizon."),
    Key("optimal_cost", "float >= 0", None, "Known optimum of H, reported in the summary."),
    Key("execution", "str or table", None,
        "Where the robots' solves run: a mode (``\"auto\"``, ``\"serial\"``, ``\"threads\"``, "
        "``\"processes\"``) or a table ``{ mode, workers, time_limit }`` of ``mpcc.Execution`` "
        "(default ``\"auto\"``, every solve bounded by 10 s; ``workers`` at most the robots' "
        "maximum); every mode gives the same run."),
)
# arguments of simulate_mpcc a spec never sets (objects, or what RunSpec.run passes itself)
NOT_SPEC = frozenset({"model", "x0", "region", "density", "iterations", "progress", "checkpoint",
                      "checkpoint_every", "callback", "seed", "mpc_options", "robot_options",
                      "parallel", "workers", "time_limit", "controller_factory", "horizon", "backend",
                      "learning"})
# (workers, time_limit: deprecated spellings of execution in simulate_mpcc)
# documented maxima of the MPCOptions counts (mpcc._validate.LIMITS)
_MPC_MAXIMA = {"horizon": LIMITS["horizon"], "max_solver_iterations": LIMITS["iterations"]}
# MPCOptions fields that are objects, not plain data
_MPC_NOT_SPEC = frozenset({"ingredients"})

LEARNING = Table("learning", "Learn Φ while covering it (``mpcc.ActiveLearning``): the ``[density]`` "
                 "table is then the true Φ the robots measure; the server only sees their "
                 "measurements (optional).", (
    Key("strategy", "str", "probabilistic",
        "``\"probabilistic\"`` (explore the cell's most uncertain point with a probability that "
        "falls with the uncertainty), ``\"exploit\"`` (centroids of the posterior mean), "
        "``\"ucb\"`` (centroids of mean + beta std) or ``\"random\"`` (a random point of the cell)."),
    Key("noise_std", "float >= 0", 0.0, "Standard deviation of the measurement noise."),
    Key("beta", "float >= 0", 2.0, "Beta of the ``\"ucb\"`` strategy."),
    Key("exploration_rate", "float in [0, 1]", 1.0,
        "Exploration probability scale of ``\"probabilistic\"`` and ``\"random\"``."),
    Key("std_threshold", "float > 0", 0.05,
        "Exploration ends where the posterior std is below this fraction of the largest "
        "measured value."),
    Key("sensing_radius", "float >= 0", 0.0,
        "Radius of the disc around each robot where ``sensing_samples`` more points are measured."),
    Key("sensing_samples", "int >= 0", 0, "Extra measurements per robot and iteration.", maximum=1000),
    Key("seed", "int >= 0", None, "Seed of the noise, the sensing points and the exploration draws."),
    Key("kernel", "str", "rbf", "The GP's covariance: ``\"rbf\"`` or ``\"matern52\"``."),
    Key("oracle", "bool", False,
        "Also run the known-density run from the same start; the regret is taken against it."),
))

SWEEP = Table("sweep", "A sweep file: a base spec and a grid; the runs are the Cartesian "
              "product of the grid's values (the first key varying slowest).", (
    Key("base", "table", REQUIRED,
        "A run spec, its tables written ``[base.region]``, ``[base.fleet]``, ..."),
    Key("grid", "table", {},
        "Dotted spec keys and lists of values, e.g. ``\"fleet.seed\" = [0, 1, 2]``, "
        "``\"run.horizon\" = [5, 20]``."),
), required=True)

# Solver options a spec may set (run.solver_options): an allow-list.  The solvers also take
# options that write files (ipopt.output_file truncates any file it names), read them
# (ipopt.option_file_name), load libraries (ipopt.hsllib, linear_solver) or run a compiler
# (jit, compiler): none of those can come from a spec.  Values are numbers or booleans, or
# one of the listed words.  Python callers pass any option to mpcc.MPCOptions directly.
_NUMBER = "number"
SOLVER_OPTIONS = {
    "ipopt.bound_relax_factor": _NUMBER, "ipopt.max_iter": _NUMBER, "ipopt.tol": _NUMBER,
    "ipopt.acceptable_tol": _NUMBER, "ipopt.acceptable_iter": _NUMBER,
    "ipopt.constr_viol_tol": _NUMBER, "ipopt.dual_inf_tol": _NUMBER, "ipopt.mu_init": _NUMBER,
    "ipopt.print_level": _NUMBER, "ipopt.max_cpu_time": _NUMBER, "ipopt.max_wall_time": _NUMBER,
    "ipopt.warm_start_bound_push": _NUMBER, "ipopt.warm_start_mult_bound_push": _NUMBER,
    "ipopt.mu_strategy": ("adaptive", "monotone"),
    "ipopt.hessian_approximation": ("exact", "limited-memory"),
    "ipopt.warm_start_init_point": ("yes", "no"),
    "ipopt.nlp_scaling_method": ("gradient-based", "none"),
    "fatrop.max_iter": _NUMBER, "fatrop.tol": _NUMBER, "fatrop.acceptable_tol": _NUMBER,
    "fatrop.acceptable_iter": _NUMBER, "fatrop.mu_init": _NUMBER, "fatrop.print_level": _NUMBER,
    "fatrop.linsol_lu_fact_tol": _NUMBER,
    "rti.sqp_steps": _NUMBER, "rti.damping": _NUMBER, "rti.terminal_tol": _NUMBER,
    "rti.exact_fallback": _NUMBER, "rti.step_tol": _NUMBER, "rti.stop_tol": _NUMBER,
    "rti.damping_w": _NUMBER, "rti.lag_ratio": _NUMBER,
    "rti.qp_solver": ("hpipm", "qrqp"), "rti.hessian": ("gauss-newton", "convexified"),
    "print_time": _NUMBER,
}
"""The ``run.solver_options`` a spec may set: key -> ``"number"`` (a number or a boolean) or
the accepted words."""


SWEEP_RUNS = Key("runs", "int", None, "Number of runs of a sweep (the product of the grid's "
                 "list lengths).", maximum=LIMITS["runs"])
"""The count of a sweep's runs; its ``maximum`` is checked before anything is built."""


def _field_docs(cls):
    """``{field: docstring}`` of a dataclass's attribute docstrings (read from its source)."""
    try:
        tree = ast.parse(textwrap.dedent(inspect.getsource(cls)))
    except (OSError, TypeError):  # pragma: no cover - no source (frozen app)
        return {}
    body = tree.body[0].body
    docs = {}
    for node, after in itertools.pairwise(body):
        if isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name) and \
                isinstance(after, ast.Expr) and isinstance(getattr(after, "value", None),
                                                           ast.Constant) and \
                isinstance(after.value.value, str):
            docs[node.target.id] = inspect.cleandoc(after.value.value)
    return docs


def _first_sentence(text):
    text = " ".join(text.split())
    end = text.find(". ")
    return text if end < 0 else text[:end + 1]


@functools.cache
def _mpc_keys():
    # once per process: reading MPCOptions' field docstrings from its source takes about
    # 30 ms, and every RunSpec.from_dict asks for the [run] table several times
    from ..control.options import MPCOptions

    docs = _field_docs(MPCOptions)
    out = []
    for f in dataclasses.fields(MPCOptions):
        if f.name in _MPC_NOT_SPEC:
            continue
        default = f.default if f.default is not dataclasses.MISSING else None
        kind = {"horizon": "int >= 1", "backend": "str", "target_cost": "str", "terminal": "str",
                "max_solver_iterations": "int >= 1", "solver_options": "table", "jit": "bool",
                "target_weight": "float >= 0", "norm_epsilon": "float > 0",
                "Q": "(nx, nx) or (nx,) array", "R": "(nu, nu) or (nu,) array"}.get(f.name, "any")
        out.append(Key(f.name, kind, default,
                       _first_sentence(docs.get(f.name, "")) + " (``mpcc.MPCOptions``)",
                       maximum=_MPC_MAXIMA.get(f.name)))
    return tuple(out)


def run_table():
    """The ``[run]`` table: its own keys and every plain-data field of ``mpcc.MPCOptions``."""
    return Table("run", "How to run Algorithm 1 (optional; every key has a default).",
                 _RUN_OWN + _mpc_keys())


def tables():
    """Every table of a run spec, by name, in the order of the docs (``region``, ...)."""
    return {t.name: t for t in (REGION, REGULAR, DENSITY, FLEET, run_table(), LEARNING)}


SECTIONS = ("region", "density", "fleet", "run", "learning")
"""The top-level tables of a run spec."""


# ----------------------------------------------------------------------------------------
# rendering: the CLI's help and the docs page
# ----------------------------------------------------------------------------------------
def _default_text(key):
    if key.default is REQUIRED:
        return "required"
    if key.default is None or key.default == {}:
        return "-"
    return repr(key.default) if isinstance(key.default, str) else str(key.default)


def _plain(text):
    return text.replace("``", "")


EXAMPLE = """\
[region]
box = [0, 0, 1, 1]
[density]
kind = "gaussian_mixture"
means = [[0.3, 0.3], [0.7, 0.7]]
covariances = [[[0.01, 0], [0, 0.01]], [[0.01, 0], [0, 0.01]]]
[fleet]
model = "Bicycle"
robots = 4
seed = 0
[run]
iterations = 100
horizon = 20
"""

SWEEP_EXAMPLE = """\
[base.region]
box = [0, 0, 1, 1]
[base.fleet]
model = "Bicycle"
robots = 4
seed = 0
[base.run]
iterations = 50
[grid]
"fleet.seed" = [0, 1, 2, 3]
"run.horizon" = [5, 20]
"""


def _table_lines(table, width):
    lines = [f"[{table.name}]" + (" (required)" if table.required else ""),
             *textwrap.wrap(_plain(table.meaning), width, initial_indent="  ",
                            subsequent_indent="  ")]
    for k in table.keys:
        head = f"  {k.name} ({_plain(k.type)}; default {_default_text(k)}"
        if k.maximum is not None:
            head += f"; at most {k.maximum}"
        head += ")"
        if k.kinds is not None:
            head += f" [kind = {' | '.join(k.kinds)}]"
        lines.append(head)
        lines += textwrap.wrap(_plain(k.meaning), width, initial_indent="      ",
                               subsequent_indent="      ")
    return lines


def help_text(which="run", width=88):
    """The schema as plain text, for ``python -m mpcc run --help`` (``which="sweep"``: sweep files).

    Parameters
    ----------
    which : {"run", "sweep"}
        The run spec's tables, or the sweep file's.
    width : int
        Line width.

    Returns
    -------
    str
    """
    if which not in ("run", "sweep"):
        raise ValueError(f"which must be 'run' or 'sweep', got {which!r}")
    if which == "sweep":
        lines = ["sweep file (TOML):", *_table_lines(SWEEP, width)]
        if SWEEP_RUNS.maximum is not None:
            lines.append(f"  at most {SWEEP_RUNS.maximum} runs")
        lines += ["", "the [base] spec's tables are those of `python -m mpcc run --help`.",
                  "example:", *("  " + line for line in SWEEP_EXAMPLE.splitlines())]
        return "\n".join(lines) + "\n"
    lines = ["run spec (TOML):"]
    for t in tables().values():
        lines += _table_lines(t, width)
    lines += ["", "example:", *("  " + line for line in EXAMPLE.splitlines()),
              "", "examples shipped with mpcc: python -m mpcc run --example NAME --out DIR"]
    return "\n".join(lines) + "\n"


def _cell(text):
    return " ".join(str(text).split()).replace("|", "\\|").replace("``", "`")


def _table_markdown(table):
    lines = [f"## `[{table.name}]`" + (" (required)" if table.required else ""), "",
             _cell(table.meaning), "", "| key | type | default | meaning |", "|---|---|---|---|"]
    for k in table.keys:
        meaning = _cell(k.meaning)
        if k.kinds is not None:
            meaning += f" Only with `kind = {' / '.join(repr(x) for x in k.kinds)}`."
        if k.maximum is not None:
            meaning += f" At most {k.maximum}."
        default = _default_text(k)
        lines.append(f"| `{k.name}` | {_cell(k.type)} | "
                     f"{'`' + default + '`' if default not in ('-', 'required') else default} | "
                     f"{meaning} |")
    return lines + [""]


def markdown():
    """The schema as Markdown, headings from level 1 (the docs' "Run specs" page includes it
    one level down).

    Returns
    -------
    str
    """
    lines = ["# Run spec", "", "```toml", EXAMPLE.rstrip(), "```", ""]
    for t in tables().values():
        lines += _table_markdown(t)
    lines += ["# Sweep file", "", "```toml", SWEEP_EXAMPLE.rstrip(), "```", ""]
    lines += _table_markdown(SWEEP)
    if SWEEP_RUNS.maximum is not None:
        lines += [f"A sweep has at most {SWEEP_RUNS.maximum} runs.", ""]
    return "\n".join(lines)
