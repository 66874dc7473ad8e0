"""Serial against worker processes per fleet size: the threshold of ``Execution("auto")``.

For M = 4, 8, 16, 25, 50, 100 bicycles (``bench_speed.fleet_setup``: a square of side
sqrt(M), the paper's MPC options, N = 20, the default backend) the same run is timed in
this process (``Execution("serial")``) and in 2 worker processes
(``Execution("processes", workers=2)``), interleaved; reported per M: the median
iteration time of each (iterations 1..K-1, the first holds the cold solves) and the
start-up (time to the end of the first iteration).  Then the default path at M = 100
(``execution`` left to ``"auto"``, default backend) against IPOPT in this process.

Run: ``python benchmarks/bench_execution.py [--quick]``; it prints a table and writes
nothing.  Needs a quiet machine for absolute figures; the ratios are what decide.
"""

from __future__ import annotations

import os
import sys
import time

import numpy as np

import mpcc
from mpcc.experiments.paper import PAPER_MPC_OPTIONS

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from bench_speed import fleet_setup  # noqa: E402

SIZES = (4, 8, 16, 25, 50, 100)


def _cpu(pid):
    """CPU seconds (user + system) of process ``pid`` so far (Linux /proc)."""
    with open(f"/proc/{pid}/stat") as fh:
        fields = fh.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def timed(M, execution, iterations, backend=None, seed=0):
    """(median iteration ms over iterations 1.., seconds to the end of iteration 0, result, cpu ms).

    ``cpu ms`` is the load-independent estimate of a quiet machine's iteration: this
    process's CPU time per iteration plus, with worker processes, the largest worker's
    (the workers solve in parallel while this process waits; its partition runs after).
    """
    region, x0 = fleet_setup(M, seed)
    stamps, cpu, workers = [], [], []
    session = execution if hasattr(execution, "pids") else None

    def callback(k, view):
        stamps.append(time.perf_counter())
        cpu.append(time.process_time())
        workers.append([_cpu(p) for p in session.pids] if session is not None else [])

    t0 = time.perf_counter()
    res = mpcc.simulate_mpcc(mpcc.Bicycle(), x0, region, iterations=iterations, horizon=20,
                             backend=backend, progress=False, execution=execution,
                             mpc_options=mpcc.MPCOptions(**PAPER_MPC_OPTIONS), callback=callback)
    steps = np.diff(stamps) * 1e3
    own = np.diff(cpu) * 1e3
    if session is not None and workers and len(workers[0]):   # worker processes: the busiest one
        est = own + np.diff(np.array(workers), axis=0).max(axis=1) * 1e3
    else:
        est = own
    return float(np.median(steps)), stamps[0] - t0, res, float(np.median(est))


def run(quick=False, repeats=3):
    """The table (dict) of serial / processes per M and the M = 100 default against IPOPT.

    Each measurement is repeated ``repeats`` times, the variants interleaved; the
    figures are the medians over the repeats of each run's median iteration time.
    """
    iterations = 4 if quick else 10
    sizes = SIZES[:3] if quick else SIZES
    repeats = 1 if quick else repeats
    rows = {}
    for M in sizes:
        s_ms, p_ms, s_up, p_up, s_cpu, p_cpu, same = [], [], [], [], [], [], True
        for r in range(repeats):
            order = ("serial", "processes") if r % 2 == 0 else ("processes", "serial")
            out = {}
            for kind in order:
                if kind == "serial":
                    out[kind] = timed(M, mpcc.Execution("serial"), iterations)
                else:
                    with mpcc.Execution("processes", workers=2).session() as ex:
                        out[kind] = timed(M, ex, iterations)
            s_cpu.append(out["serial"][3])
            p_cpu.append(out["processes"][3])
            s_ms.append(out["serial"][0])
            p_ms.append(out["processes"][0])
            s_up.append(out["serial"][1])
            p_up.append(out["processes"][1])
            same = same and bool(np.array_equal(out["serial"][2].states, out["processes"][2].states))
        sm, pm = float(np.median(s_ms)), float(np.median(p_ms))
        sc, pc = float(np.median(s_cpu)), float(np.median(p_cpu))
        rows[M] = {"serial_ms": sm, "processes_ms": pm, "ratio": pm / sm, "serial_ms_all": s_ms,
                   "serial_cpu_ms": sc, "processes_cpu_ms": pc, "cpu_ratio": pc / sc,
                   "processes_ms_all": p_ms, "serial_start_s": float(np.median(s_up)),
                   "processes_start_s": float(np.median(p_up)), "bit_identical": same}
        print(f"M = {M:3d}: serial {sm:7.1f} ms/it  2 workers {pm:7.1f} ms/it  ratio {pm / sm:4.2f}"
              f"  start-up {np.median(s_up):4.1f} s / {np.median(p_up):4.1f} s  same bits {same}"
              f"  (runs: {[round(v) for v in s_ms]} / {[round(v) for v in p_ms]})"
              f"  CPU estimate {sc:6.1f} / {pc:6.1f} ms/it ratio {pc / sc:4.2f}  load {os.getloadavg()[0]:.1f}",
              flush=True)
    out = {"sizes": rows}
    if not quick:
        M, ip_ms, d_ms, ip_cpu, d_cpu, mode = 100, [], [], [], [], None
        for r in range(repeats):
            for kind in (("ipopt", "default") if r % 2 == 0 else ("default", "ipopt")):
                if kind == "ipopt":
                    ms, _, _, c = timed(M, mpcc.Execution("serial"), iterations, backend="ipopt")
                    ip_ms.append(ms)
                    ip_cpu.append(c)
                else:   # the default execution, through a session only to read the workers' CPU
                    with mpcc.Execution().session() as ex:
                        ms, _, d, c = timed(M, ex, iterations)
                    d_ms.append(ms)
                    d_cpu.append(c)
                    mode = (d.metadata["backend"], d.metadata["execution"]["mode"])
        ip, dm = float(np.median(ip_ms)), float(np.median(d_ms))
        ic, dc = float(np.median(ip_cpu)), float(np.median(d_cpu))
        out["default_vs_ipopt"] = {"ipopt_serial_ms": ip, "default_ms": dm, "ratio": dm / ip,
                                   "default": mode, "ipopt_all": ip_ms, "default_all": d_ms,
                                   "ipopt_cpu_ms": ic, "default_cpu_ms": dc, "cpu_ratio": dc / ic}
        print(f"M = 100: IPOPT serial {ip:.1f} ms/it, default {mode} {dm:.1f} ms/it: {dm / ip:.3f} x"
              f"  (runs: {[round(v) for v in ip_ms]} / {[round(v) for v in d_ms]})"
              f"  CPU estimate {ic:.1f} / {dc:.1f}: {dc / ic:.3f} x", flush=True)
    out["load"] = os.getloadavg()
    print("load", out["load"])
    return out


if __name__ == "__main__":
    run(quick="--quick" in sys.argv)
