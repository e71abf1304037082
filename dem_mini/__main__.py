"""Command line: ``python -m dem_mini compress --n 2000 --law hertz --to-density 0.8 --out DIR``.

A thin wrapper over :func:`dem_mini.random_packing` and :func:`dem_mini.compress`. The law is a
:mod:`dem_contact` class chosen by name; its parameters come from ``--law-param NAME=VALUE``
(SI units), with ``E``, ``nu`` and ``radius`` filled in from ``--E``, ``--nu`` and ``--radius``
when the law takes them.
"""

import argparse
import inspect
import sys

import dem_contact

from . import compress, random_packing

LAW_CLASSES = {
    "hertz": "HertzLaw",
    "thornton_ning": "ThorntonNingLaw",
    "storakers": "StorakersLaw",
    "truncated_geometry": "TruncatedGeometryLaw",
    "frenning": "FrenningLaw",
}


def make_law(name, law_params, E, nu, radius):
    """Build the :mod:`dem_contact` law ``name`` from ``law_params`` (dict of floats) and defaults."""
    cls = getattr(dem_contact, LAW_CLASSES[name], None)
    if cls is None:
        raise ValueError(f"law {name!r} is not available in this dem_contact version")
    accepted = inspect.signature(cls).parameters
    kwargs = {key: value for key, value in (("E", E), ("nu", nu), ("radius", radius)) if key in accepted}
    kwargs.update(law_params)
    return cls(**kwargs)


def _law_param(text):
    key, sep, value = text.partition("=")
    if not sep:
        raise argparse.ArgumentTypeError(f"expected NAME=VALUE, got {text!r}")
    return key, float(value)


def parser():
    """The argument parser of ``python -m dem_mini``."""
    main = argparse.ArgumentParser(prog="python -m dem_mini", description=__doc__.splitlines()[0])
    commands = main.add_subparsers(dest="command", required=True)
    cmd = commands.add_parser("compress", help="isotropic compression of a random packing")
    cmd.add_argument("--n", type=int, default=2000, help="number of particles")
    cmd.add_argument("--radius", type=float, default=50e-6, help="mean radius [m]")
    cmd.add_argument("--polydispersity", type=float, default=0.0, help="coefficient of variation of radii")
    cmd.add_argument("--distribution", choices=("uniform", "lognormal"), default="uniform")
    cmd.add_argument("--initial-density", type=float, default=0.6, help="relative density of the start packing")
    cmd.add_argument("--seed", type=int, default=1)
    cmd.add_argument("--law", choices=sorted(LAW_CLASSES), default="hertz")
    cmd.add_argument("--law-param", type=_law_param, action="append", default=[], metavar="NAME=VALUE")
    cmd.add_argument("--E", type=float, default=10e9, help="Young's modulus [Pa]")
    cmd.add_argument("--nu", type=float, default=0.3, help="Poisson's ratio")
    cmd.add_argument("--particle-density", type=float, default=1500.0, help="solid density [kg/m^3]")
    cmd.add_argument("--to-density", type=float, required=True, help="target relative density")
    cmd.add_argument("--inertial-number", type=float, default=1e-3)
    cmd.add_argument("--friction", type=float, default=0.0)
    cmd.add_argument("--local-damping", type=float, default=0.7)
    cmd.add_argument("--hold", type=float, default=None, metavar="RATIO",
                     help="then hold until the unbalanced-force ratio is below RATIO")
    cmd.add_argument("--frames", type=int, default=0, help="a .vtu frame every FRAMES history rows")
    cmd.add_argument("--history-interval", type=int, default=1000, help="steps between history rows")
    cmd.add_argument("--out", required=True, help="run directory")
    cmd.add_argument("--resume", action="store_true", help="continue from OUT/checkpoint.npz")
    return main


def main(argv=None):
    """Entry point; returns the process exit status."""
    args = parser().parse_args(argv)
    try:
        law = make_law(args.law, dict(args.law_param), args.E, args.nu, args.radius)
        packing = random_packing(args.n, args.radius, args.initial_density, seed=args.seed,
                                 polydispersity=args.polydispersity, distribution=args.distribution)
        history = compress(packing, law, args.to_density, args.out, inertial_number=args.inertial_number,
                           hold_unbalanced_force_ratio=args.hold, frames=args.frames, resume=args.resume,
                           particle_density=args.particle_density, friction=args.friction,
                           local_damping=args.local_damping, history_interval=args.history_interval)
    except ValueError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    print(f"relative density {history['relative_density'][-1]:.4f}, pressure "
          f"{history['pressure'][-1]:.4g} Pa, coordination {history['coordination'][-1]:.2f}, "
          f"{int(history['step'][-1])} steps; history in {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
