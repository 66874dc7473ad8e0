"""mpcc.sweep on Dask: bit-identical to serial, survives a killed worker, resumes, rejects bad specs."""

import json
import os
import pathlib
import signal
import socket
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

import mpcc
from mpcc.__main__ import main
from mpcc.experiments import sweep as sweep_module
from mpcc.experiments.spec import RunSpec

# IPOPT: the tests below compare whole tables exactly, and a fatrop solver's memory keeps
# state between solves (a failed first solve of one run can make a later run's hang until
# its time limit), so a reused fatrop controller need not repeat a fresh one bit for bit
BASE = {
    "region": {"box": [0, 0, 1, 1]},
    "fleet": {"model": "Bicycle", "robots": 3, "seed": 0},
    "run": {"iterations": 4, "horizon": 4, "norm_epsilon": 1e-3, "backend": "ipopt",
            "solver_options": {"ipopt.bound_relax_factor": 0.0}},
}
GRID = {"fleet.seed": [0, 1], "run.horizon": [4, 6]}
# columns that a rerun reproduces exactly (wall and solve times are measured, workers vary)
EXACT = ["run", "key", "fleet.seed", "run.horizon", "status", "final_cost", "initial_cost",
         "updates", "solver_failures", "iterations", "robots", "iterations_to_1pct", "backend"]


@pytest.fixture(scope="module")
def serial():
    return mpcc.sweep(BASE, grid=GRID, scheduler="serial", progress=False)


# -- expanding and validating ----------------------------------------------------------
def test_grid_is_the_cartesian_product(serial):
    t = serial.table
    assert list(t["fleet.seed"]) == [0, 0, 1, 1] and list(t["run.horizon"]) == [4, 6, 4, 6]
    assert list(t["run"]) == [0, 1, 2, 3] and t["key"].is_unique
    assert (t["status"] == "done").all() and (t["iterations"] == 4).all()
    for i in range(4):
        r = serial.result(i)
        assert r.costs[-1] == t["final_cost"][i]
        assert r.metadata["spec"] == serial.specs[i].to_dict()
        assert r.metadata["horizon"] == t["run.horizon"][i]


def test_settling_iteration():
    assert sweep_module.settling_iteration([5.0, 3.0, 1.02, 0.995, 1.0]) == 3
    assert sweep_module.settling_iteration([1.0, 2.0, 1.0]) == 2
    assert sweep_module.settling_iteration([1.0]) == 0
    assert sweep_module.settling_iteration([2.0, 1.05, 1.0], fraction=0.1) == 1


def test_table_helpers_and_plots(serial):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = serial.table
    best = float(t["final_cost"].min())
    assert serial.fraction_within(best, rtol=0.0) == pytest.approx(1 / 4)
    by = serial.fraction_within(best, rtol=0.0, by="run.horizon")
    assert by.sum() == pytest.approx(0.5) and list(by.index) == [4, 6]
    ax = serial.plot_distribution("final_cost", "run.horizon", reference=best, reference_label="x")
    assert len(ax.collections) == 2 and [t.get_text() for t in ax.get_xticklabels()] == ["4", "6"]
    ax2 = serial.plot_scaling("run.horizon", "wall_time_s")
    assert ax2.get_xscale() == "log"
    with pytest.raises(ValueError, match="no column 'nope'"):
        serial.plot_distribution("nope", "run.horizon")
    plt.close("all")


def test_list_of_specs_tabulates_what_varies():
    runs = [BASE, {**BASE, "run": {**BASE["run"], "iterations": 2}}]
    specs, params = sweep_module.expand(runs)
    assert params == ["run.iterations"] and len(specs) == 2
    specs, params = sweep_module.expand({"base": BASE, "grid": {"fleet.robots": [2, 3, 4]}})
    assert params == ["fleet.robots"] and [s["fleet"]["robots"] for s in specs] == [2, 3, 4]


@pytest.mark.parametrize("runs, grid, message", [
    (BASE, {"fleet.sed": [0, 1]},
     "run 0 (fleet.sed=0): fleet.sed: unknown key (did you mean 'fleet.seed'?)"),
    (BASE, {"run.horizon": [5, 0]}, "run 1 (run.horizon=0): run.horizon: must be an integer >= 1"),
    (BASE, {"run.horizon": []}, "grid.run.horizon: must be a non-empty list"),
    (BASE, {"seed": [1]}, "must be a dotted spec key"),
    ([BASE, {**BASE, "fleet": {"model": "Bicycle", "positions": [[2, 2]]}}], None,
     "fleet.positions=[[2, 2]]): fleet.positions: robot 0 at [2.0, 2.0] is outside"),
    ({"base": BASE, "grid": {}, "grids": {}}, None, "unknown key(s) ['grids']"),
    ([], None, "no runs"),
])
def test_bad_sweeps_are_rejected_before_anything_runs(tmp_path, runs, grid, message):
    with pytest.raises(ValueError) as exc:
        mpcc.sweep(runs, grid=grid, scheduler="serial", out=tmp_path / "o", progress=False)
    assert message in str(exc.value)
    assert not (tmp_path / "o").exists()


# -- failures are data -----------------------------------------------------------------
def test_a_raising_run_is_recorded_and_the_others_go_on(monkeypatch, serial):
    original = RunSpec.run

    def flaky(self, progress=True, **extra):
        if self.fleet["seed"] == 1 and self.run_options["horizon"] == 4:
            raise RuntimeError("injected failure")
        return original(self, progress=progress, **extra)

    monkeypatch.setattr(RunSpec, "run", flaky)
    res = mpcc.sweep(BASE, grid=GRID, scheduler="serial", progress=False)
    t = res.table
    assert list(t["status"]) == ["done", "done", "failed", "done"]
    assert "RuntimeError: injected failure" in t["error"][2] and "Traceback" in t["error"][2]
    assert np.isnan(t["final_cost"][2]) or t["final_cost"][2] is None
    assert list(res.failed["run"]) == [2]
    with pytest.raises(ValueError, match="run 2 did not finish"):
        res.result(2)
    keep = [0, 1, 3]
    assert list(t["final_cost"][keep]) == list(serial.table["final_cost"][keep])


def test_missing_solver_plugin_is_a_clear_error(monkeypatch):
    import casadi

    monkeypatch.setattr(casadi, "has_nlpsol", lambda name: name != "fatrop")
    spec = {**BASE, "run": {**BASE["run"], "backend": "fatrop", "iterations": 1}}
    record = sweep_module.execute(spec)
    assert not record["ok"]
    assert "backend 'fatrop' needs the CasADi nlpsol plugin 'fatrop'" in record["error"]


# -- resuming ---------------------------------------------------------------------------
def test_interrupted_sweep_resumes_to_the_same_table(tmp_path, monkeypatch, serial):
    out = tmp_path / "study"
    calls = []
    original = sweep_module.execute

    def interrupted(spec):
        if len(calls) == 2:
            raise KeyboardInterrupt
        calls.append(spec)
        return original(spec)

    monkeypatch.setattr(sweep_module, "execute", interrupted)
    with pytest.raises(KeyboardInterrupt):
        mpcc.sweep(BASE, grid=GRID, scheduler="serial", out=out, progress=False)
    monkeypatch.setattr(sweep_module, "execute", original)
    done = sorted((out / "runs").glob("*.npz"))
    assert len(done) == 2
    partial = mpcc.experiments.SweepResult.load(out).table
    assert list(partial["status"]) == ["done", "done", "pending", "pending"]
    stamps = {p.name: p.stat().st_mtime_ns for p in done}

    resumed = mpcc.sweep(BASE, grid=GRID, scheduler="serial", out=out, progress=False)
    assert resumed.skipped == 2
    assert {p.name: p.stat().st_mtime_ns for p in done} == stamps  # not run again
    assert resumed.table[EXACT].equals(serial.table[EXACT])
    reread = mpcc.experiments.SweepResult.load(out)
    assert reread.table[EXACT].equals(serial.table[EXACT])
    assert np.array_equal(reread.result(3).costs, serial.result(3).costs)
    assert not [p for p in out.rglob(".*")]  # no temporary files left


# -- Dask --------------------------------------------------------------------------------
@pytest.mark.slow
def test_local_cluster_is_bit_identical_to_serial(serial):
    res = mpcc.sweep(BASE, grid=GRID, out=None, progress=False, n_workers=2)
    assert res.table[EXACT].equals(serial.table[EXACT])
    workers = set(res.table["worker"])
    assert len(workers) == 2 and os.getpid() not in {int(w.rsplit(":", 1)[1]) for w in workers}
    for i in range(4):
        assert np.array_equal(res.result(i).states, serial.result(i).states)


def _free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _dask(*args, log):
    exe = pathlib.Path(sys.executable).with_name("dask")
    return subprocess.Popen([str(exe), *args], stdout=log, stderr=subprocess.STDOUT,
                            stdin=subprocess.DEVNULL, start_new_session=True)


def _stop(proc):
    if proc.poll() is None:
        try:
            os.killpg(proc.pid, signal.SIGTERM)
            proc.wait(10)
        except (ProcessLookupError, subprocess.TimeoutExpired):
            try:
                os.killpg(proc.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
            proc.wait(10)


@pytest.mark.slow
def test_real_scheduler_survives_a_killed_worker(tmp_path, serial):
    """A `dask scheduler` and two `dask worker`s on 127.0.0.1; one is killed mid-sweep."""
    from distributed import Client

    address = f"tcp://127.0.0.1:{_free_port()}"
    log = open(tmp_path / "dask.log", "wb")  # noqa: SIM115 - closed in finally, after the processes
    procs = []
    try:
        procs.append(_dask("scheduler", "--host", "127.0.0.1", "--port", address.rsplit(":", 1)[1],
                           "--no-dashboard", log=log))
        for i in range(2):
            procs.append(_dask("worker", address, "--nthreads", "1", "--no-nanny", "--host",
                               "127.0.0.1", "--no-dashboard", "--name", f"w{i}", log=log))
        with Client(address, timeout=60) as monitor:
            monitor.wait_for_workers(2, timeout=60)
            pid_of = monitor.run(os.getpid)  # worker address -> its process id
            out = tmp_path / "study"
            # eight runs: the fixture's four, and four longer ones
            grid = {"fleet.seed": [0, 1], "run.horizon": [4, 6], "run.iterations": [4, 12]}
            box = {}
            thread = threading.Thread(target=lambda: box.update(res=mpcc.sweep(
                BASE, grid=grid, scheduler=address, out=out, progress=False)))
            thread.start()
            victim = busy = None
            deadline = time.monotonic() + 60
            while victim is None and time.monotonic() < deadline:
                processing = monitor.processing()
                stored = {p.stem for p in (out / "runs").glob("*.npz")}
                for addr, tasks in processing.items():
                    # a worker holding a run not yet stored, once the study is under way
                    if stored and {k.split("-")[2] for k in tasks} - stored:
                        victim, busy = addr, tasks
                        break
                time.sleep(0.05)
            assert victim is not None, "no worker got busy"
            proc = next(p for p in procs[1:] if p.pid == pid_of[victim])
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(10)
            finished = {p.stem for p in (out / "runs").glob("*.npz")}
            thread.join(120)
            assert not thread.is_alive()
        res = box["res"]
        t = res.table
        assert len(t) == 8 and t["key"].is_unique and (t["status"] == "done").all()
        assert len(list((out / "runs").glob("*.npz"))) == 8
        survivor = next(pid for a, pid in pid_of.items() if a != victim)
        # the runs the killed worker held and had not finished were run again, on the other one
        lost = {k.split("-")[2] for k in busy} - finished
        assert lost
        for key in lost:
            assert t.loc[t["key"] == key, "worker"].item().endswith(f":{survivor}")
        # the four runs that are the serial fixture's end exactly where they did there
        same = t[t["run.iterations"] == 4].reset_index(drop=True)
        assert list(same["final_cost"]) == list(serial.table["final_cost"])
    finally:
        for p in reversed(procs):
            _stop(p)
        log.close()


def test_bad_arguments():
    with pytest.raises(ValueError, match="n_workers must be an integer >= 1"):
        mpcc.experiments.local_cluster(0)
    with pytest.raises(TypeError, match="n_workers must be an integer >= 1"):
        mpcc.sweep(BASE, n_workers=1.5, progress=False)
    with pytest.raises(ValueError, match="retries must be an integer >= 0"):
        mpcc.sweep(BASE, retries=-1, progress=False)
    with pytest.raises(TypeError, match="scheduler must be None"):
        mpcc.sweep(BASE, scheduler=8786, progress=False)
    with pytest.raises(TypeError, match="runs must be a list of specs"):
        mpcc.sweep(42, progress=False)


def test_unreachable_scheduler(tmp_path, capsys):
    address = f"tcp://127.0.0.1:{_free_port()}"
    with pytest.raises(OSError, match="cannot connect to the Dask scheduler"):
        sweep_module._run_on_dask(["k"], {}, address, 0, None, None, timeout=1)
    with pytest.raises(ValueError, match="scheduler must be None, 'serial' or an address"):
        mpcc.sweep(BASE, scheduler="localhost:8786", progress=False)


# -- the command line -----------------------------------------------------------------------
def test_cli_sweep(tmp_path, capsys, serial):
    path = tmp_path / "sweep.toml"
    path.write_text(
        '[base.region]\nbox = [0, 0, 1, 1]\n'
        '[base.fleet]\nmodel = "Bicycle"\nrobots = 3\nseed = 0\n'
        '[base.run]\niterations = 4\nhorizon = 4\nnorm_epsilon = 1e-3\nbackend = "ipopt"\n'
        'solver_options = { "ipopt.bound_relax_factor" = 0.0 }\n'
        '[grid]\n"fleet.seed" = [0, 1]\n"run.horizon" = [4, 6]\n')
    out = tmp_path / "o"
    assert main(["sweep", str(path), "--out", str(out), "--scheduler", "serial", "--quiet"]) == 0
    import pandas as pd

    table = pd.read_csv(out / "runs.csv")
    assert list(table["final_cost"]) == list(serial.table["final_cost"])
    assert sorted(p.stem for p in (out / "runs").glob("*.npz")) == sorted(table["key"])
    assert json.loads((out / "sweep.json").read_text())["params"] == ["fleet.seed", "run.horizon"]
    path.write_text(path.read_text().replace('"fleet.seed"', '"fleet.sede"'))
    with pytest.raises(SystemExit) as exc:
        main(["sweep", str(path), "--out", str(out), "--scheduler", "serial", "--quiet"])
    assert exc.value.code == 2
    assert "fleet.sede: unknown key (did you mean 'fleet.seed'?)" in capsys.readouterr().err


def test_controllers_are_built_once_per_process_and_change_nothing():
    cache = sweep_module.ControllerCache()
    spec = RunSpec.from_dict({**BASE, "fleet": {"model": "Bicycle", "robots": 2, "seed": 5}})
    fresh = spec.run(progress=False)
    first = spec.run(progress=False, controller_factory=cache.for_run())
    again = spec.run(progress=False, controller_factory=cache.for_run())
    assert cache.builds == 1 and cache.hits == 1
    for r in (first, again):
        assert np.array_equal(r.states, fresh.states) and np.array_equal(r.costs, fresh.costs)
    # another horizon, another model parameter: other controllers
    other = RunSpec.from_dict({**BASE, "run": {**BASE["run"], "horizon": 5}})
    other.run(progress=False, controller_factory=cache.for_run())
    slower = {**BASE, "fleet": {**BASE["fleet"], "model_options": {"v_max": 0.5}}}
    RunSpec.from_dict(slower).run(progress=False, controller_factory=cache.for_run())
    assert cache.builds == 3
    # within one run, robots of two model objects ask twice: two controllers, never one shared
    factory = cache.for_run()
    m = spec.build().model.with_region(spec.build().region)
    assert factory(m, horizon=4) is not factory(m, horizon=4)
