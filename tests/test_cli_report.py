"""The command line reports: sweep's results table, one line and exit code 130 on Ctrl-C,
--quiet hiding only the progress bar."""

import csv
import json
import os
import signal
import subprocess
import time

import pytest
from mpcc_process import child_env, mpcc_argv, run_spec, sweep_spec, toml_text

from mpcc.cli import main

BASE = run_spec(iterations=2, horizon=4, robots=3, backend="ipopt")
SWEEP = toml_text(sweep_spec(BASE, {"fleet.seed": [0, 1], "run.horizon": [3, 4]}))


def test_sweep_prints_and_writes_its_table(tmp_path, capsys):
    path = tmp_path / "sweep.toml"
    path.write_text(SWEEP)
    out = tmp_path / "out"
    assert main(["sweep", str(path), "--out", str(out), "--scheduler", "serial", "--quiet"]) == 0
    printed = capsys.readouterr()
    assert "sweep:" not in printed.err  # --quiet: no bar
    with (out / "runs.csv").open() as fh:
        runs = list(csv.DictReader(fh))
    with (out / "overview.csv").open() as fh:
        overview = list(csv.DictReader(fh))
    # grouped by the grid's keys, seeds aggregated: one row per horizon
    assert [row["run.horizon"] for row in overview] == ["3", "4"]
    for row in overview:
        mine = [r for r in runs if r["run.horizon"] == row["run.horizon"]]
        costs = sorted(float(r["final_cost"]) for r in mine)
        assert int(row["runs"]) == len(mine) == 2 and int(row["failed"]) == 0
        assert float(row["final_H_min"]) == costs[0] and float(row["final_H_max"]) == costs[-1]
        assert float(row["wall_time_s"]) == pytest.approx(sum(float(r["wall_time_s"]) for r in mine))
        assert int(row["solver_failures"]) == sum(int(r["solver_failures"]) for r in mine)
    lines = printed.out.splitlines()
    assert lines[0].split() == ["run.horizon", "runs", "failed", "final_H_median", "final_H_min",
                                "final_H_max", "updates_median", "solver_failures", "wall_time_s"]
    assert lines[-1].startswith("4 runs (0 already done, 0 failed)")


def test_quiet_hides_only_the_bar(tmp_path, capsys):
    assert main(["reproduce", "--out", str(tmp_path), "--iterations", "2", "--backend", "ipopt",
                 "--quiet"]) == 0
    printed = capsys.readouterr()
    assert json.loads(printed.out)["iterations"] == 2 and "MPCC" not in printed.err


def _interrupt(argv, ready, tmp_path):
    """Start ``python -m mpcc argv`` in its own process group, wait until ``ready(stderr so
    far)``, then send SIGINT to the group (what Ctrl-C in a terminal does)."""
    out_file, err_file = tmp_path / "stdout.txt", tmp_path / "stderr.txt"
    with out_file.open("wb") as out, err_file.open("wb") as err:
        proc = subprocess.Popen(mpcc_argv(*argv), stdout=out, stderr=err, start_new_session=True,
                                env=child_env(PYTHONUNBUFFERED="1"), cwd=tmp_path)
        deadline = time.monotonic() + 120
        while not ready(err_file.read_text(errors="replace")) and proc.poll() is None \
                and time.monotonic() < deadline:
            time.sleep(0.2)
        try:
            assert proc.poll() is None, err_file.read_text()
            os.killpg(proc.pid, signal.SIGINT)
            proc.wait(timeout=120)
        finally:   # a run that did not end must not outlive the test
            if proc.poll() is None:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait()
    stderr = err_file.read_text()
    # everything but the progress bar's lines (tqdm, "MPCC: ..." / "sweep: ...", and the
    # blank line it leaves when it closes)
    lines = [line for line in stderr.replace("\r", "\n").splitlines()
             if line.strip() and not line.startswith(("MPCC:", "sweep:"))]
    return proc.returncode, out_file.read_text(), "\n".join(lines)


def test_ctrl_c_ends_run_with_one_line(tmp_path):
    out = tmp_path / "run"
    code, stdout, stderr = _interrupt(
        ["run", "--example", "paper", "--iterations", "100000", "--backend", "ipopt",
         "--out", str(out)], lambda err: "/100000 [" in err and " 0/100000" not in err[-80:],
        tmp_path)
    assert code == 130
    assert "Traceback" not in stderr and len(stderr.splitlines()) == 1, stderr
    done = json.loads((out / "summary.json").read_text())["iterations"]
    assert 0 < done < 100000 and json.loads(stdout)["iterations"] == done
    assert stderr.startswith(f"mpcc run: interrupted after {done} iterations; the partial run is "
                             f"saved in {out}")


@pytest.mark.slow
def test_ctrl_c_ends_sweep_with_one_line(tmp_path):
    path = tmp_path / "sweep.toml"
    path.write_text(toml_text(sweep_spec(BASE, {"fleet.seed": [0, 1, 2], "run.iterations": [1, 5000]})))
    out = tmp_path / "out"
    code, _, stderr = _interrupt(["sweep", str(path), "--out", str(out), "--quiet"],
                                 lambda err: len(list((out / "runs").glob("*.json"))) >= 1, tmp_path)
    assert code == 130
    assert "Traceback" not in stderr and len(stderr.splitlines()) == 1, stderr
    # a run is saved when its record and its result are both there (what a rerun skips)
    saved = sum((out / "runs" / f"{p.stem}.npz").is_file() for p in (out / "runs").glob("*.json"))
    assert saved >= 1
    assert stderr.startswith(f"mpcc sweep: interrupted; {saved} of 6 runs finished and saved in "
                             f"{out}; run the same command again to resume")
