"""Command line: ``python -m dem_mini compress --n 2000 --law hertz --to-density 0.8 --out DIR``.

A thin wrapper over :func:`dem_mini.random_packing` and :func:`dem_mini.compress`. The law is a
:mod:`dem_contact` class chosen by name; its parameters come from ``--law-param NAME=VALUE``
(SI units; ``true``/``false`` and words such as ``variant=particle`` are passed as such), with
``E``, ``nu`` and ``radius`` filled in from ``--E``, ``--nu`` and ``--radius`` when the law takes
them.

Run directories: ``--resume`` continues the run in ``--out`` (the same arguments are needed: a
mismatch is refused, naming what differs) and refuses a directory without a run; a directory
that holds a run is not overwritten without ``--overwrite``. Ctrl-C writes a checkpoint and
prints the command that resumes. Errors are one line on standard error
(:mod:`densecontact.cli`: exit status 2 bad input, 1 file problem, 3 divergence, 4 default bound
hit, 130 interrupted).
"""

import argparse
import inspect
import shlex
import sys

import dem_contact
from densecontact import io
from densecontact.cli import ArgumentParser, run_command

from . import compress, random_packing

PROG = "python -m dem_mini"
LAW_CLASSES = {
    "hertz": "HertzLaw",
    "thornton_ning": "ThorntonNingLaw",
    "storakers": "StorakersLaw",
    "truncated_geometry": "TruncatedGeometryLaw",
    "frenning": "FrenningLaw",
    "particle_state": "ParticleStateLaw",
}


def make_law(name, law_params, E, nu, radius):
    """Build the :mod:`dem_contact` law ``name`` from ``law_params`` (a dict) and defaults.

    Unknown and missing parameters raise a ``ValueError`` that lists the law's parameters.
    """
    cls = getattr(dem_contact, LAW_CLASSES.get(name, ""), None)
    if cls is None:
        raise ValueError(f"law {name!r} is not available in this dem_contact version")
    accepted = {key: p for key, p in inspect.signature(cls).parameters.items()
                if p.kind not in (p.VAR_POSITIONAL, p.VAR_KEYWORD)}
    listed = ", ".join(accepted)
    unknown = sorted(set(law_params) - set(accepted))
    if unknown:
        raise ValueError(f"--law {name} has no parameter {', '.join(unknown)} (its parameters: {listed})")
    kwargs = {key: value for key, value in (("E", E), ("nu", nu), ("radius", radius)) if key in accepted}
    kwargs.update(law_params)
    missing = [key for key, p in accepted.items() if p.default is p.empty and key not in kwargs]
    if missing:
        raise ValueError(f"--law {name} needs " + " ".join(f"--law-param {key}=VALUE" for key in missing)
                         + f" (SI units; its parameters: {listed})")
    return cls(**kwargs)


def _law_param(text):
    key, sep, value = text.partition("=")
    key = key.strip()
    if not sep or not key.isidentifier():
        raise argparse.ArgumentTypeError(f"expected NAME=VALUE, got {text!r}")
    return key, _value(value.strip())


def _value(text):
    """A float if it reads as one, a bool for true/false, else the word itself."""
    try:
        return float(text)
    except ValueError:
        pass
    if text.lower() in ("true", "false"):
        return text.lower() == "true"
    return text


def parser():
    """The argument parser of ``python -m dem_mini``."""
    main = ArgumentParser(prog=PROG, description=__doc__.splitlines()[0])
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
    cmd.add_argument("--state-interval", type=int, default=1,
                     help="particle-state law: steps between full per-particle passes (1: every step)")
    cmd.add_argument("--hold", type=float, default=None, metavar="RATIO",
                     help="then hold until the unbalanced-force ratio is below RATIO")
    cmd.add_argument("--frames", type=int, default=0, help="a .vtu frame every FRAMES history rows")
    cmd.add_argument("--history-interval", type=int, default=1000, help="steps between history rows")
    cmd.add_argument("--checkpoint-every", type=int, default=10, metavar="ROWS",
                     help="history rows between checkpoints (10)")
    cmd.add_argument("--out", required=True, help="run directory")
    again = cmd.add_mutually_exclusive_group()
    again.add_argument("--resume", action="store_true", help="continue the run in OUT (same arguments)")
    again.add_argument("--overwrite", action="store_true", help="replace the run in OUT")
    return main


def resume_command(argv):
    """The command line that resumes the run of ``argv`` (``--resume`` instead of ``--overwrite``)."""
    words = [word for word in argv if word != "--overwrite"]
    if "--resume" not in words:
        words.append("--resume")
    return f"{PROG} {shlex.join(words)}"


def _compress(args):
    out = io.run_directory(args.out, "--out")
    if args.resume and io.existing_run(out, "dem_mini.run") is None:
        raise ValueError(f"--resume: there is no run to resume in {args.out!r} (no run.json); "
                         "start it without --resume")
    law = make_law(args.law, dict(args.law_param), args.E, args.nu, args.radius)
    packing = random_packing(args.n, args.radius, args.initial_density, seed=args.seed,
                             polydispersity=args.polydispersity, distribution=args.distribution)
    history = compress(packing, law, args.to_density, out, inertial_number=args.inertial_number,
                       hold_unbalanced_force_ratio=args.hold, frames=args.frames, resume=args.resume,
                       overwrite=args.overwrite, particle_density=args.particle_density,
                       friction=args.friction, local_damping=args.local_damping,
                       state_interval=args.state_interval,
                       history_interval=args.history_interval, checkpoint_every=args.checkpoint_every)
    print(f"relative density {history['relative_density'][-1]:.4f}, pressure "
          f"{history['pressure'][-1]:.4g} Pa, coordination {history['coordination'][-1]:.2f}, "
          f"{int(history['step'][-1])} steps; history in {args.out}")


def main(argv=None):
    """Entry point; returns the process exit status."""
    argv = sys.argv[1:] if argv is None else list(argv)
    args = parser().parse_args(argv)
    return run_command(PROG, lambda: _compress(args), resume_hint=resume_command(argv))


if __name__ == "__main__":
    sys.exit(main())
