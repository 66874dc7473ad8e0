"""The examples shipped in the package (mpcc.examples): run specs, a sweep, the notebooks."""

import json

import numpy as np
import pytest

import mpcc
from mpcc import examples
from mpcc.__main__ import main
from mpcc.experiments import sweep as sweep_module
from mpcc.experiments.paper import paper_setup

ROOT = __import__("pathlib").Path(__file__).resolve().parents[1]


def test_shipped_examples():
    assert {"paper", "differential_drive", "moving_density", "safe_fleet"} <= set(examples.names("run"))
    assert examples.names("sweep") == ["sweep_seeds"]
    for name in examples.names("run"):
        setup = mpcc.RunSpec.from_toml(examples.path(name)).build()
        assert np.all(setup.region.contains(setup.x0 @ np.asarray(setup.model.C, float).T))
    moving = mpcc.RunSpec.from_toml(examples.path("moving_density")).build()
    assert isinstance(moving.density, mpcc.MovingGaussianMixture)
    user = mpcc.RunSpec.from_toml(examples.path("differential_drive")).build()
    assert user.model.name == "differential_drive" and user.x0.shape == (8, 4)
    assert mpcc.RunSpec.from_toml(examples.path("safe_fleet")).run_options["safety_radius"] > 0
    specs, params = sweep_module.expand(examples.path("sweep_seeds"))
    assert params == ["fleet.seed", "run.horizon"] and len(sweep_module.validate(specs, params)) == 8
    with pytest.raises(ValueError, match="no shipped run spec 'papr' \\(did you mean 'paper'\\?\\)"):
        examples.path("papr", "run")


def test_paper_example_is_the_paper_setup():
    setup = mpcc.RunSpec.from_toml(examples.path("paper")).build()
    paper = paper_setup()
    assert np.array_equal(setup.x0, paper.x0)
    assert np.array_equal(setup.region.vertices, paper.region.vertices)
    assert (setup.model.Ts, setup.model.L) == (paper.model.Ts, paper.model.L)
    assert np.array_equal(setup.model.b_u, paper.model.b_u) and np.array_equal(setup.model.b_x, paper.model.b_x)
    assert setup.iterations == paper.iterations and setup.options["horizon"] == paper.horizon
    assert setup.options["optimal_cost"] == pytest.approx(paper.optimal_cost, rel=1e-15)
    assert setup.options["mpc_options"] == mpcc.MPCOptions(**paper.mpc_options)
    assert setup.options["reference_update"] == "gate"      # Algorithm 1, as reproduce_paper


@pytest.mark.slow
def test_cli_run_example(tmp_path):
    out = tmp_path / "paper"
    assert main(["run", "--example", "paper", "--iterations", "2", "--out", str(out), "--quiet"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["iterations"] == 2 and summary["optimal_cost"] == pytest.approx(1 / 24)
    reference = mpcc.reproduce_paper(iterations=2, progress=False, backend=summary["backend"])
    assert summary["final_cost"] == reference.costs[-1]


def test_cli_needs_a_spec_or_an_example(tmp_path, capsys):
    for argv in (["run", "--out", str(tmp_path)],
                 ["run", str(tmp_path / "a.toml"), "--example", "paper", "--out", str(tmp_path)]):
        with pytest.raises(SystemExit) as exc:
            main(argv)
        assert exc.value.code == 2
        assert "--example NAME (one of them)" in capsys.readouterr().err


def test_cli_notebooks(tmp_path, capsys):
    assert main(["notebooks", str(tmp_path / "nb")]) == 0
    shipped = sorted(p.name for p in (ROOT / "notebooks").glob("*.ipynb")) + ["dashboard.ipynb"]
    copied = sorted(p.name for p in (tmp_path / "nb").iterdir())
    assert copied == sorted(shipped)
    assert (tmp_path / "nb" / "dashboard.ipynb").read_bytes() == (ROOT / "app" / "dashboard.ipynb").read_bytes()
    assert f"{len(shipped)} notebooks copied" in capsys.readouterr().out
    mine = tmp_path / "nb" / "06_your_own_robot.ipynb"
    mine.write_text("{}")  # an edited copy is never overwritten by default
    assert main(["notebooks", str(tmp_path / "nb")]) == 0
    assert mine.read_text() == "{}" and "already there, kept" in capsys.readouterr().out
