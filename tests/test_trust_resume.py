"""Issue 23: the command line resumes; every file is written atomically by one writer.

A ``python -m mpcc run`` SIGKILLed mid-run and rerun with the same spec and out
dir ends bit for bit where an uninterrupted run ends; a read-only out dir is
found before the run; a full disk names the file; a killed writer's temp file
is removed by the next run.
"""

import errno
import os
import signal
import subprocess
import time

import numpy as np
import pytest
from mpcc_process import child_env, mpcc_argv, run_spec, toml_text

from mpcc import FleetResult, _files
from mpcc.cli import main


def _spec(iterations):
    return toml_text(run_spec(iterations=iterations, horizon=5, robots=4, seed=3))


SAME = ("states", "inputs", "references", "errors", "centroids", "costs", "updated", "success",
        "statuses", "solver_iterations", "fallback", "predictions", "planned_inputs",
        "artificial_references", "state_violation", "input_violation", "region")


def _cmd(spec, out, *extra):
    return mpcc_argv("run", spec, "--out", out, "--quiet", *extra)


def test_sigkilled_run_resumes_bit_for_bit(tmp_path):
    iterations = 60
    spec = tmp_path / "spec.toml"
    spec.write_text(_spec(iterations))
    out = tmp_path / "killed"
    env = child_env()
    proc = subprocess.Popen(_cmd(spec, out, "--checkpoint-every", "2"), env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    checkpoint = out / "checkpoint.npz"
    deadline = time.monotonic() + 120
    while not checkpoint.exists() and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.05)
    time.sleep(0.1)               # mid-run: past a checkpoint, far from the end
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=30)
    assert proc.returncode == -signal.SIGKILL, "the run ended before it could be killed"
    assert checkpoint.is_file() and not (out / "summary.json").exists()
    done = FleetResult.load(checkpoint).iterations
    assert 0 < done < iterations
    # what a kill during a write leaves: a temp file of a process that no longer runs
    stale = out / f".tmp-{proc.pid}-deadbeef-result.npz"
    stale.write_bytes(b"")

    rerun = subprocess.run(_cmd(spec, out), env=env, capture_output=True, text=True,
                           timeout=300, check=False)
    assert rerun.returncode == 0, rerun.stderr
    assert not stale.exists() and not checkpoint.exists()
    resumed = FleetResult.load(out / "result.npz")
    assert resumed.metadata["resumed_from"] >= done

    whole = tmp_path / "whole"
    assert main(_cmd(spec, whole, "--checkpoint-every", "0")[3:]) == 0
    reference = FleetResult.load(whole / "result.npz")
    assert "resumed_from" not in reference.metadata
    for name in SAME:
        np.testing.assert_array_equal(getattr(resumed, name), getattr(reference, name),
                                      err_msg=name)
    assert not [p for p in out.iterdir() if p.name.startswith(".tmp-")]


def test_unwritable_out_dir_is_found_before_the_run(tmp_path, monkeypatch):
    import mpcc.experiments.spec as spec_module

    spec = tmp_path / "spec.toml"
    spec.write_text(_spec(3))
    blocker = tmp_path / "file"
    blocker.write_text("")           # an out dir under a file can never be created
    ran = []
    monkeypatch.setattr(spec_module.RunSpec, "run", lambda *a, **k: ran.append(1))
    with pytest.raises(SystemExit) as exc:
        main(["run", str(spec), "--out", str(blocker / "out"), "--quiet"])
    assert exc.value.code == 2
    assert ran == []                 # refused before the simulation started


def test_check_writable_names_the_directory(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("")
    with pytest.raises(ValueError, match=f"out dir {blocker / 'sub'} is not writable"):
        _files.check_writable(blocker / "sub")


def test_disk_full_names_the_file_and_leaves_no_temp(tmp_path, monkeypatch):
    target = tmp_path / "result.npz"

    def full(*args, **kwargs):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(np, "savez", full)
    from test_fleet_result import make_result

    with pytest.raises(OSError, match=f"cannot write {target}: No space left") as exc:
        make_result().save(target)
    assert exc.value.errno == errno.ENOSPC
    assert list(tmp_path.iterdir()) == []


def test_figures_are_written_atomically(tmp_path, monkeypatch):
    from test_fleet_result import make_result

    from mpcc import cli

    result = make_result(K=2)
    cli.write_figures(tmp_path, result)
    before = (tmp_path / "fig1.png").read_bytes()
    assert before[:8] == b"\x89PNG\r\n\x1a\n"
    import matplotlib.figure

    def killed(self, *args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", killed)
    with pytest.raises(KeyboardInterrupt):
        cli.write_figures(tmp_path, result)
    assert (tmp_path / "fig1.png").read_bytes() == before   # never a 0-byte figure
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".tmp-")]


def test_stale_temps_of_live_writers_are_kept(tmp_path):
    live = tmp_path / f".tmp-{os.getpid()}-00ff-x.npz"
    dead = tmp_path / ".tmp-999999999-00ff-x.npz"
    legacy = tmp_path / ".tmp-abc123.npz"
    for p in (live, dead, legacy):
        p.write_bytes(b"")
    removed = _files.remove_stale_temps(tmp_path)
    assert sorted(removed) == sorted([dead, legacy]) and live.exists()


def test_one_atomic_writer():
    """Every file of the package is written through mpcc._files (no other os.replace)."""
    import pathlib

    import mpcc

    root = pathlib.Path(mpcc.__file__).parent
    writers = [p.relative_to(root).as_posix() for p in root.rglob("*.py")
               if p.name != "_files.py" and any(w in p.read_text() for w in (
                   "os.replace(", "os.rename(", "shutil.copy", ".write_text(", ".write_bytes("))]
    assert writers == []


def test_sweep_resume_runs_a_truncated_file_again(tmp_path):
    from mpcc import sweep

    base = {"region": {"box": [0, 0, 1, 1]}, "fleet": {"model": "Bicycle", "robots": 2, "seed": 0},
            "run": {"iterations": 1, "horizon": 3, "backend": "ipopt"}}
    first = sweep([base], scheduler="serial", out=tmp_path, progress=False)
    key = first.table["key"][0]
    npz = tmp_path / "runs" / f"{key}.npz"
    data = npz.read_bytes()
    npz.write_bytes(data[: len(data) // 2])
    with pytest.warns(RuntimeWarning, match="does not load"):
        again = sweep([base], scheduler="serial", out=tmp_path, progress=False)
    assert again.skipped == 0
    assert again.result(0).iterations == 1
