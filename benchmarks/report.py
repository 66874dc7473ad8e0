"""Write the README's benchmark table from a ``bench.json`` (run by ``make bench``).

Usage: ``python benchmarks/report.py results/bench/bench.json [README.md]``.
The table replaces the lines between ``<!-- bench:start -->`` and
``<!-- bench:end -->``; nothing else in the README changes, and no figure in it
is typed by hand.
"""

from __future__ import annotations

import json
import pathlib
import sys

START, END = "<!-- bench:start -->", "<!-- bench:end -->"


def _fmt(value):
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, float):   # ratios near 1 (H over 1/24, wall ratios) need their digits
        return f"{value:.6g}" if 0.9 < abs(value) < 1.1 else f"{value:.3g}"
    if isinstance(value, (list, dict)):
        return json.dumps(value)[:40]
    return str(value)


def table(report):
    """The markdown table of a bench.json report's ``targets``.

    Parameters
    ----------
    report : dict
        The parsed bench.json.

    Returns
    -------
    str
    """
    m = report.get("machine", {})
    lines = [f"Figures of `make bench` run {report.get('date', '?')} on {m.get('cpu_count', '?')} cores "
             f"({m.get('platform', '?')}, OMP_NUM_THREADS={m.get('OMP_NUM_THREADS')})"
             + (", quick mode" if report.get("quick") else "") + "; medians, each ratio taken in that run.",
             "", "| target | measured | goal | baseline in the same run | met |", "|---|---|---|---|---|"]
    for name, t in sorted(report.get("targets", {}).items()):
        if not isinstance(t, dict):
            continue
        base = t.get("baseline")
        base_val = next((t[k] for k in t if k.startswith("baseline_median")), None)
        baseline = "" if base is None else f"{base}" + ("" if base_val is None else f": {_fmt(base_val)}")
        measured = t.get("measured", t.get("value", t.get("cost_difference", "")))
        lines.append(f"| {name} | {_fmt(measured)} | {_fmt(t.get('target', ''))} | {baseline} | "
                     f"{_fmt(t.get('met', ''))} |")
    errors = [k for k, v in report.get("benchmarks", {}).items() if isinstance(v, dict) and "error" in v]
    if errors:
        lines += ["", f"Scripts that failed in that run: {', '.join(errors)} (tracebacks in bench.json)."]
    return "\n".join(lines)


def update(readme, report):
    """``readme`` text with the table between the markers replaced."""
    if START not in readme or END not in readme:
        raise ValueError(f"the README has no {START} ... {END} block")
    head, rest = readme.split(START, 1)
    _, tail = rest.split(END, 1)
    return f"{head}{START}\n{table(report)}\n{END}{tail}"


def main(argv=None):
    """Command line entry: ``report.py BENCH_JSON [README]``."""
    argv = sys.argv[1:] if argv is None else argv
    if not argv:
        print(__doc__, file=sys.stderr)
        return 2
    report = json.loads(pathlib.Path(argv[0]).read_text())
    readme = pathlib.Path(argv[1] if len(argv) > 1 else "README.md")
    readme.write_text(update(readme.read_text(), report))
    return 0


if __name__ == "__main__":
    sys.exit(main())
