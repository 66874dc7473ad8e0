"""``python -m mpcc`` in a child process, and the TOML files the command-line tests give it.

One place for what the tests of the command line (``test_trust_*``, ``test_cli_report``) spell
alike: the command, the child's environment, a run with its output captured, and spec files
written from plain dicts.
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys

BARE_KEY = re.compile(r"^[A-Za-z0-9_-]+$")


def mpcc_argv(*args):
    """The command ``python -m mpcc ARGS`` of this interpreter (a list; paths become strings)."""
    return [sys.executable, "-m", "mpcc", *map(str, args)]


def child_env(drop=(), **extra):
    """This process's environment for a child: off-screen plotting, one OpenMP thread, the
    variables named in ``drop`` removed and ``extra`` added."""
    env = {k: v for k, v in os.environ.items() if k not in drop}
    env.update({"MPLBACKEND": "Agg", "OMP_NUM_THREADS": "1"}, **extra)
    return env


def run_mpcc(*args, cwd=None, env=None, timeout=300):
    """Run ``python -m mpcc ARGS`` to its end (at most ``timeout`` s); the CompletedProcess with
    text stdout and stderr (a non-zero exit is returned, not raised)."""
    return subprocess.run(mpcc_argv(*args), cwd=cwd, env=child_env() if env is None else env,
                          capture_output=True, text=True, timeout=timeout, check=False)


def toml_text(tables):
    """TOML of ``{table name: {key: value}}`` (values: numbers, strings, booleans and lists of
    them; a key that is not bare, such as ``"fleet.seed"``, is quoted)."""
    lines = []
    for name, keys in tables.items():
        lines.append(f"[{name}]")
        for key, value in keys.items():
            lines.append(f"{key if BARE_KEY.match(key) else json.dumps(key)} = {json.dumps(value)}")
    return "\n".join(lines) + "\n"


def run_spec(iterations=1, horizon=3, robots=2, seed=0, model="Bicycle", **run):
    """A run spec (dict) on the unit square: ``robots`` robots of ``model``; ``run`` adds keys
    of its ``[run]`` table (``backend="ipopt"``)."""
    return {"region": {"box": [0, 0, 1, 1]}, "fleet": {"model": model, "robots": robots, "seed": seed},
            "run": {"iterations": iterations, "horizon": horizon, **run}}


def sweep_spec(base, grid):
    """A sweep file (dict): the run spec ``base`` and the ``grid`` of dotted keys to values."""
    return {**{f"base.{table}": keys for table, keys in base.items()}, "grid": grid}
