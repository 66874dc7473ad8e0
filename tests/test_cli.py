"""``python -m mpcc``: reproduce writes every file; bad arguments exit with status 2."""

import json
import subprocess
import sys

import numpy as np
import pytest

from mpcc.cli import main

SUMMARY_KEYS = {"iterations", "final_cost", "optimal_cost", "max_distance_to_centroid", "updates",
                "solver_failures", "max_constraint_violation", "wall_time_s",
                "solve_time_median_ms", "solve_time_p95_ms", "backend", "versions"}


@pytest.fixture(scope="module")
def out(tmp_path_factory):
    d = tmp_path_factory.mktemp("paper")
    assert main(["reproduce", "--out", str(d), "--iterations", "3", "--backend", "ipopt",
                 "--quiet"]) == 0
    return d


def test_reproduce_writes_every_file(out):
    for name in ("summary.json", "trajectory.npz", "fig1.png", "fig2.png", "fig3.png"):
        f = out / name
        assert f.is_file() and f.stat().st_size > 0, name
    for name in ("fig1.png", "fig2.png", "fig3.png"):
        assert (out / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert not [p for p in out.iterdir() if p.name.startswith(".")]


def test_summary_json(out):
    s = json.loads((out / "summary.json").read_text())
    assert SUMMARY_KEYS <= set(s)
    assert s["iterations"] == 3 and s["backend"] == "ipopt"
    assert s["optimal_cost"] == pytest.approx(1 / 24, rel=1e-12)
    assert s["versions"]["numpy"] == np.__version__


def test_trajectory_npz_agrees_with_summary(out):
    s = json.loads((out / "summary.json").read_text())
    with np.load(out / "trajectory.npz", allow_pickle=False) as t:
        assert t["states"].shape == (4, 4, 4)
        assert t["inputs"].shape == (3, 4, 2)
        assert t["references"].shape == (4, 4, 2)
        assert t["costs"].shape == (4,)
        assert t["updated"].shape == (3,) and t["updated"].dtype == bool
        for name in ("success", "statuses", "solve_times"):
            assert t[name].shape == (3, 4)
        assert s["final_cost"] == t["costs"][-1]
        assert s["updates"] == int(t["updated"].sum())
        assert s["solver_failures"] == int((~t["success"]).sum())


def test_starved_solver_on_the_cli(tmp_path):
    assert main(["reproduce", "--out", str(tmp_path), "--iterations", "4", "--backend", "ipopt",
                 "--max-solver-iterations", "3", "--quiet"]) == 0
    s = json.loads((tmp_path / "summary.json").read_text())
    assert s["solver_failures"] == 16 and s["max_solver_iterations"] == 3
    assert s["max_constraint_violation"] == 0.0


@pytest.mark.parametrize(
    "argv, message",
    [
        ([], "required"),
        (["reproduce"], "--out"),
        (["reproduce", "--out", "X", "--iterations", "-1"], "integer >= 0"),
        (["reproduce", "--out", "X", "--iterations", "ten"], "integer >= 0"),
        (["reproduce", "--out", "X", "--max-solver-iterations", "0"], "positive integer"),
        (["frobnicate"], "invalid choice"),
        (["reproduce", "--out", "X", "--bogus"], "unrecognized arguments"),
    ],
)
def test_bad_arguments_exit_2(argv, message, capsys):
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 2
    assert message in capsys.readouterr().err


def test_unknown_backend_exit_2(tmp_path, capsys):
    with pytest.raises(SystemExit) as exc:
        main(["reproduce", "--out", str(tmp_path), "--iterations", "1", "--backend", "nope",
              "--quiet"])
    assert exc.value.code == 2
    assert "backend" in capsys.readouterr().err


def test_bench_hook(tmp_path):
    bench_dir = tmp_path / "benchmarks"
    bench_dir.mkdir()
    (bench_dir / "bench_toy.py").write_text("def run():\n    return {'median_ms': 1.5}\n")
    assert main(["bench", "--out", str(tmp_path / "o"), "--benchmarks", str(bench_dir),
                 "--quiet"]) == 0
    report = json.loads((tmp_path / "o" / "bench.json").read_text())
    assert report["benchmarks"]["bench_toy"]["result"] == {"median_ms": 1.5}
    assert report["machine"]["cpu_count"] >= 1


def test_python_dash_m_entry_point():
    done = subprocess.run([sys.executable, "-m", "mpcc", "reproduce", "--iterations", "x"],
                          capture_output=True, text=True, check=False)
    assert done.returncode == 2 and "--out" in done.stderr


def test_bench_hook_records_a_failing_script_and_keeps_the_others(tmp_path):
    bench_dir = tmp_path / "benchmarks"
    bench_dir.mkdir()
    (bench_dir / "bench_a_broken.py").write_text("def run():\n    raise RuntimeError('boom')\n")
    (bench_dir / "bench_b_ok.py").write_text(
        "def run(quick=False):\n"
        "    return {'quick': quick, 'targets': {'t': {'measured': 1.0, 'target': 2.0, 'met': True}}}\n")
    assert main(["bench", "--out", str(tmp_path / "o"), "--benchmarks", str(bench_dir),
                 "--quiet"]) == 0
    report = json.loads((tmp_path / "o" / "bench.json").read_text())
    assert "RuntimeError: boom" in report["benchmarks"]["bench_a_broken"]["error"]
    ok = report["benchmarks"]["bench_b_ok"]["result"]
    assert ok["quick"] is (report["quick"] is True)
    assert report["targets"]["bench_b_ok.t"]["met"] is True
    assert {"platform", "OMP_NUM_THREADS", "casadi"} <= set(report["machine"])
