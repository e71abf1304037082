"""Compaction curves of dem_mini runs at several ``state_interval`` values against the exact one.

Each run directory holds a ``python -m dem_mini compress ... --state-interval K --out DIR`` run
(``history.npz``). The pressure of every run is interpolated linearly in the relative density D
onto the history rows of the reference run (``state_interval`` 1) inside ``--window``; printed:
the largest and the mean relative pressure deviation from the reference there, where the largest
lies, and the final D, pressure, coordination, steps and mean time step of each run.

Run (the 500-sphere scene; ``--n 2000`` for the issue's)::

    for k in 1 5 10 20; do python -m dem_mini compress --n 500 --radius 50e-6 --polydispersity 0.1 \\
        --law particle_state --law-param yield_stress=200e6 --to-density 0.95 --particle-density 1500 \\
        --history-interval 100 --state-interval $k --out runs/ref500_k$k; done
    python -m validation.benchmarks.compare_state_interval runs/ref500_k1 runs/ref500_k5 runs/ref500_k10 \\
        runs/ref500_k20
"""

import argparse
import json
from pathlib import Path

import numpy as np


def history(run):
    """The history arrays and the ``state_interval`` setting of a run directory."""
    directory = Path(run)
    arrays = dict(np.load(directory / "history.npz"))
    settings = json.loads((directory / "run.json").read_text())["parameters"]["settings"]
    return arrays, settings.get("state_interval", 1)


def deviation(reference, other, window):
    """(largest |P/P_ref - 1|, the D where it lies, mean |P/P_ref - 1|) over the reference's rows in
    ``window`` that ``other`` reached (NaN if none: a run still going)."""
    density, pressure = reference["relative_density"], reference["pressure"]
    inside = (density >= window[0]) & (density <= window[1]) & (density <= other["relative_density"].max())
    if not inside.any():
        return float("nan"), float("nan"), float("nan")
    interpolated = np.interp(density[inside], other["relative_density"], other["pressure"])
    relative = np.abs(interpolated / pressure[inside] - 1.0)
    k = int(np.argmax(relative))
    return float(relative[k]), float(density[inside][k]), float(np.mean(relative))


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("reference", help="run directory at state_interval 1")
    parser.add_argument("runs", nargs="+", help="run directories at other state_interval values")
    parser.add_argument("--window", type=float, nargs=2, default=(0.7, 0.95), metavar=("D_LOW", "D_HIGH"))
    options = parser.parse_args(argv)
    reference, interval = history(options.reference)
    print(f"reference {options.reference} (state_interval {interval}); pressure deviation over D in "
          f"[{options.window[0]}, {options.window[1]}] at the reference's {len(reference['step'])} history rows")
    print()
    print("| run | state_interval | max dP/P | at D | mean dP/P | final D | final P [Pa] | final Z | steps | mean dt [s] |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for run in [options.reference] + options.runs:
        arrays, interval = history(run)
        largest, where, mean = deviation(reference, arrays, options.window)
        steps = int(arrays["step"][-1])
        print(f"| {run} | {interval} | {largest:.2e} | {where:.3f} | {mean:.2e} | {arrays['relative_density'][-1]:.4f} "
              f"| {arrays['pressure'][-1]:.4g} | {arrays['coordination'][-1]:.2f} | {steps} | "
              f"{arrays['time'][-1] / steps:.4g} |")


if __name__ == "__main__":
    main()
