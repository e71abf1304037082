"""Command line: ``python -m dem_contact.lammps build`` and ``python -m dem_contact.lammps table``.

``build`` compiles the plug-in against the installed LAMMPS and prints its path and how to load
it; ``table`` writes a ``pair_style table`` file for a monodisperse Hertz or Frenning law and
prints its interpolation error and the LAMMPS commands.
"""

import argparse
import sys

from ..baselines import HertzLaw
from ..frenning import FrenningLaw
from .build import build_plugin, installation
from .laws import PAIR_STYLES
from .table import write_pair_table


def parser():
    """The argument parser of ``python -m dem_contact.lammps``."""
    main = argparse.ArgumentParser(prog="python -m dem_contact.lammps", description=__doc__.splitlines()[0])
    commands = main.add_subparsers(dest="command", required=True)
    build = commands.add_parser("build", help="compile the LAMMPS plug-in")
    build.add_argument("--out", default=None, help="directory (default: a per-version cache directory)")
    build.add_argument("--force", action="store_true", help="rebuild even if it exists")
    build.add_argument("--verbose", action="store_true", help="print the compiler command")
    table = commands.add_parser("table", help="write a pair_style table file for a monodisperse law")
    table.add_argument("--law", choices=("hertz", "frenning"), default="frenning")
    table.add_argument("--E", type=float, default=10e9, help="Young's modulus [Pa]")
    table.add_argument("--nu", type=float, default=0.3, help="Poisson's ratio")
    table.add_argument("--yield-stress", type=float, default=200e6, help="yield stress [Pa] (frenning)")
    table.add_argument("--pressure", choices=("state", "hardness", "cavity"), default="state",
                       help="frenning: the calibrated state-dependent pressure (default) or the paper's "
                            "Model A+G (hardness, alpha = 3, beta = 1)")
    table.add_argument("--radius", type=float, default=50e-6, help="particle radius [m]")
    table.add_argument("--points", type=int, default=10000, help="table points")
    table.add_argument("--out", required=True, help="table file to write")
    return main


def main(argv=None):
    """Entry point; returns the process exit status."""
    args = parser().parse_args(argv)
    try:
        if args.command == "build":
            path = build_plugin(args.out, force=args.force, verbose=args.verbose)
            lammps = installation()
            print(f"{path}\n(built for LAMMPS {lammps.version_text}, {lammps.version}); in a LAMMPS input:\n"
                  f"  plugin load {path}\n  pair_style {' | '.join(PAIR_STYLES.values())}\n"
                  "  pair_coeff * * LAWFILE   (dem_contact.lammps.write_law_file)")
            return 0
        if args.law == "hertz":
            law = HertzLaw(E=args.E, nu=args.nu, radius=args.radius)
        else:
            law = FrenningLaw(E=args.E, nu=args.nu, yield_stress=args.yield_stress, radius=args.radius,
                              pressure=args.pressure)
        table = write_pair_table(args.out, law, args.points)
    except (ValueError, RuntimeError) as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    print(f"{table.path}: {table.n_points} points, r in [{table.min_distance:.6g}, {table.cutoff:.6g}] m; force "
          f"interpolation error: max relative {table.max_relative_error:.3g} (where F >= 1e-3 F_max), max "
          f"{table.max_error_over_max_force:.3g} F_max\n  " + "\n  ".join(table.commands))
    return 0


if __name__ == "__main__":
    sys.exit(main())
