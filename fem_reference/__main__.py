"""Command line of fem_reference: run a wall-loading scene into a run directory.

    python -m fem_reference hydrostatic --nu 0.3 --yield-stress 100e6 --n 24 --m 16 --to 0.78 --out DIR
    python -m fem_reference triaxial --rates 1,0.5,0.5 --nu 0.3 --yield-stress 100e6 --out DIR
    python -m fem_reference triaxial --rates 1,0,0/0,1,1 --to 0.78/0.78 --nu 0.3 --out DIR   # two stages
    python -m fem_reference lattice --kind fcc --density 1.1 --nu 0.3 --yield-stress 100e6 --out DIR
    python -m fem_reference packing --n-particles 16 --seed 1 --to-density 0.95 --path hydrostatic --nu 0.3 --out DIR
    python -m fem_reference packing --from final_packing.npz --to-density 0.9 --path closed_die --nu 0.3 --out DIR
    python -m fem_reference --resume DIR

E = 10 GPa and R = 0.5 mm by default; m defaults to round(2n/3). A checkpoint is written every
``--checkpoint-every`` seconds of wall time (120; 0: at every history row) and on Ctrl-C or
SIGTERM, which then stop with a valid partial history; ``--resume DIR`` continues from the last
checkpoint and gives the same history as an uninterrupted run. A triaxial path of several stages
separates them by "/" (``--rates`` and ``--to``). A lattice scene ends at ``--to`` (ρ of the
nearest-neighbour walls) or ``--density`` (nominal relative density, default 1.1033). Errors are
one line on standard error (:mod:`densecontact.cli`). Columns: ``fem_reference.scenes.COLUMN_DOCS``,
``Scene.column_docs()``. ``packing`` compresses a periodic packing of meshed spheres (docs/fem.md §7),
from a ``dem_mini`` packing file or from ``dem_mini.random_packing`` at ``--start-density``;
columns ``fem_reference.packing_run.COLUMNS``, the contact pairs in ``contacts.npz``.
"""

import argparse
import shlex
import sys

from densecontact import io
from densecontact.cli import ArgumentParser, run_command

from .material import Material
from .mesh import octant_mesh
from .lattices import LATTICES
from .scenes import DEFAULT_DAMPING, DEFAULT_LOADING_PERIODS, DEFAULT_RAMP_PERIODS, Scene, hydrostatic, lattice, triaxial
from .packing import Packing
from .packing_run import PATHS, PackingScene


PROG = "python -m fem_reference"


def _material_options(parser):
    parser.add_argument("--E", type=float, default=10e9, help="Young's modulus [Pa] (10e9)")
    parser.add_argument("--nu", type=float, required=True, help="Poisson's ratio")
    parser.add_argument("--yield-stress", type=float, default=None, help="σy [Pa] (omit: elastic)")
    parser.add_argument("--volumetric", default="quadratic", help="U(J): quadratic, simo_hughes, logarithmic")


def _scene_options(parser, axis_walls=True):
    _material_options(parser)
    parser.add_argument("--radius", type=float, default=0.5e-3, help="R_p0 [m] (0.5e-3)")
    parser.add_argument("--n", type=int, default=24, help="inner-cube elements per edge (24)")
    parser.add_argument("--m", type=int, default=None, help="radial shell elements (round(2n/3))")
    if axis_walls:
        parser.add_argument("--to", default="0.78", help="final ρ = w/R_p0 of the fastest wall (0.78; per stage: a/b)")
        parser.add_argument("--start", default="1,1,1", help="initial wall positions / R_p0, x,y,z (1,1,1)")
    parser.add_argument("--loading-periods", type=float, default=DEFAULT_LOADING_PERIODS,
                        help=f"loading time in fundamental periods T1 ({DEFAULT_LOADING_PERIODS:g})")
    parser.add_argument("--damping", type=float, default=DEFAULT_DAMPING,
                        help=f"damping ratio while loading ({DEFAULT_DAMPING:g})")
    parser.add_argument("--ramp-periods", type=float, default=DEFAULT_RAMP_PERIODS,
                        help=f"smooth start from rest [T1] ({DEFAULT_RAMP_PERIODS:g})")
    parser.add_argument("--hold-periods", type=float, default=0.0, help="damped hold after loading [T1] (0)")
    parser.add_argument("--outputs", type=int, default=440, help="history rows after t = 0 (440)")
    parser.add_argument("--stabilisation", default="gamma", help="hourglass vectors: gamma or h")
    parser.add_argument("--hourglass-scale", type=float, default=1.0,
                        help="factor on the hourglass moduli, a diagnostic (1)")
    parser.add_argument("--time-step-safety", type=float, default=0.85, help="Δt / (L_e/c_d) (0.85)")
    parser.add_argument("--frames", type=int, default=0, help="number of .vtu frames (0)")
    parser.add_argument("--out", required=True, help="run directory")
    _checkpoint_option(parser, argparse.SUPPRESS)


def _checkpoint_option(parser, default):
    parser.add_argument("--checkpoint-every", type=float, default=default, metavar="SECONDS",
                        help="wall-clock seconds between checkpoints (120; 0: at every history row)")


def _parser():
    parser = ArgumentParser(prog=PROG, description=__doc__.splitlines()[0])
    parser.add_argument("--resume", metavar="DIR", help="continue the run in DIR from its last checkpoint")
    _checkpoint_option(parser, 120.0)
    commands = parser.add_subparsers(dest="scene")
    _scene_options(commands.add_parser("hydrostatic", help="equal wall rates"))
    tri = commands.add_parser("triaxial", help="wall rates in a given ratio (1,0,0: closed die)")
    tri.add_argument("--rates", required=True, help="relative wall rates x,y,z, e.g. 1,0.5,0.5 (stages: 1,0,0/0,1,1)")
    _scene_options(tri)
    lat = commands.add_parser("lattice", help="isotropic compression in the Voronoi cell of a cubic lattice")
    lat.add_argument("--kind", required=True, choices=tuple(LATTICES), help="lattice: bcc, fcc or sc")
    lat.add_argument("--to", type=float, default=None, help="final ρ = d_nn/R_p0 of the nearest-neighbour walls")
    lat.add_argument("--density", type=float, default=None, help="final nominal relative density (1.1033)")
    _scene_options(lat, axis_walls=False)
    _packing_options(commands.add_parser("packing", help="a periodic packing of meshed spheres (MPFEM)"))
    return parser


def _packing_options(parser):
    source = parser.add_mutually_exclusive_group(required=True)
    source.add_argument("--from", dest="source", metavar="NPZ",
                        help="a dem_mini packing file (positions, radii, lengths)")
    source.add_argument("--n-particles", type=int, help="particles of a dem_mini.jamming.jammed_packing")
    parser.add_argument("--seed", type=int, default=1, help="seed of the random packing (1)")
    parser.add_argument("--polydispersity", type=float, default=0.1, help="radius coefficient of variation (0.1)")
    parser.add_argument("--to-density", type=float, required=True, help="final relative density")
    parser.add_argument("--path", choices=PATHS, default="hydrostatic", help="strain path (hydrostatic)")
    _material_options(parser)
    parser.add_argument("--radius", type=float, default=0.5e-3, help="mean radius of a random packing [m] (0.5e-3)")
    parser.add_argument("--n", type=int, default=6, help="inner-cube elements per octant edge (6)")
    parser.add_argument("--m", type=int, default=None, help="radial shell elements (round(2n/3))")
    parser.add_argument("--loading-periods", type=float, default=DEFAULT_LOADING_PERIODS,
                        help=f"loading time in fundamental periods T1 ({DEFAULT_LOADING_PERIODS:g})")
    parser.add_argument("--damping", type=float, default=DEFAULT_DAMPING, help=f"damping ratio ({DEFAULT_DAMPING:g})")
    parser.add_argument("--ramp-periods", type=float, default=DEFAULT_RAMP_PERIODS,
                        help=f"smooth start from rest [T1] ({DEFAULT_RAMP_PERIODS:g})")
    parser.add_argument("--hold-periods", type=float, default=0.0, help="damped hold after loading [T1] (0)")
    parser.add_argument("--outputs", type=int, default=100, help="history rows (100)")
    parser.add_argument("--penalty", type=float, default=1.0, help="contact stiffness α (1)")
    parser.add_argument("--time-step-safety", type=float, default=0.85,
                        help="Δt / (L_e/c_d) before the contact factor (0.85)")
    parser.add_argument("--out", required=True, help="run directory")
    _checkpoint_option(parser, argparse.SUPPRESS)


def _build_packing(args):
    from dem_mini.jamming import jammed_packing
    from dem_mini.packing import Packing as DemPacking

    material = Material(E=args.E, nu=args.nu, yield_stress=args.yield_stress, volumetric=args.volumetric)
    m = args.m if args.m is not None else max(1, round(2 * args.n / 3))
    if args.source is not None:
        loaded = DemPacking.load(args.source)
        dem = loaded.separated()  # a jammed DEM packing overlaps a little; the FEM starts at contact
        if dem.relative_density < loaded.relative_density:
            print(f"fem_reference packing: {args.source} expanded to close its overlaps, D "
                  f"{loaded.relative_density:.5f} → {dem.relative_density:.5f}", file=sys.stderr)
    else:
        jammed = jammed_packing(args.n_particles, args.radius, seed=args.seed, polydispersity=args.polydispersity)
        dem = jammed.packing
        print(f"fem_reference packing: seed {args.seed} jammed at D = {jammed.jammed_density:.5f} with "
              f"{jammed.rattlers} rattlers, Z = {jammed.coordination:.3f}; expanded to touching contacts, "
              f"D = {dem.relative_density:.5f}", file=sys.stderr)
    return PackingScene(material, Packing.from_dem(dem, n=args.n, m=m), args.path, args.to_density,
                        loading_periods=args.loading_periods, ramp_periods=args.ramp_periods,
                        hold_periods=args.hold_periods, damping=args.damping, outputs=args.outputs,
                        penalty=args.penalty, time_step_safety=args.time_step_safety)


def _run_packing(scene, out, resume, checkpoint_every):
    print(f"fem_reference packing: {scene.packing!r}, {scene.options['path']} to D = "
          f"{scene.options['to_density']:g} → {out}", file=sys.stderr)
    history = scene.run(out, resume=resume, checkpoint_every=checkpoint_every)
    print(f"done: {len(history['time'])} rows, final D = {history['relative_density'][-1]:.4f}, "
          f"σ_xx = {history['stress_xx'][-1]:.5g} Pa, {int(history['contacts'][-1])} contacts")


def _triple(name, text):
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        values = []
    if len(values) != 3:
        raise ValueError(f"--{name} must be three numbers like 1,0.5,0.5, got {text!r}")
    return values


def _stages(name, text, parse):
    """One value of ``parse`` per "/"-separated stage of ``text``; a single stage unwrapped."""
    values = [parse(name, part) for part in text.split("/")]
    return values[0] if len(values) == 1 else values


def _number(name, text):
    try:
        return float(text)
    except ValueError:
        raise ValueError(f"--{name} must be a number (stages separated by /), got {text!r}") from None


def _build(args):
    material = Material(E=args.E, nu=args.nu, yield_stress=args.yield_stress, volumetric=args.volumetric)
    m = args.m if args.m is not None else max(1, round(2 * args.n / 3))
    mesh = octant_mesh(radius=args.radius, n=args.n, m=m)
    options = dict(
        loading_periods=args.loading_periods, damping=args.damping, hold_periods=args.hold_periods,
        outputs=args.outputs, stabilisation=args.stabilisation, time_step_safety=args.time_step_safety,
        ramp_periods=args.ramp_periods, hourglass_scale=args.hourglass_scale,
    )
    if args.scene == "lattice":
        return lattice(material, mesh, kind=args.kind, to=args.to, density=args.density, **options)
    options["start"] = _triple("start", args.start)
    to = _stages("to", args.to, _number)
    if args.scene == "hydrostatic":
        return hydrostatic(material, mesh, to=to, **options)
    return triaxial(material, mesh, _stages("rates", args.rates, _triple), to=to, **options)


def scene_from_arguments(argv):
    """The scene a command line of this CLI builds (``argv`` without ``--out``: a list of words)."""
    return _build(_parser().parse_args([*argv, "--out", "unused"]))


def _run(args):
    if args.scene == "packing":
        return _run_packing(_build_packing(args), io.run_directory(args.out, "--out"), False, args.checkpoint_every)
    record = io.existing_run(io.run_directory(args.resume, "--resume"), "fem_reference") if args.resume else None
    if record is not None and record["kind"] == "fem_reference.packing":
        return _run_packing(PackingScene.from_directory(args.resume), args.resume, True, args.checkpoint_every)
    if args.resume:
        scene, options = Scene.from_run(io.run_directory(args.resume, "--resume"))
        out, frames, resume = args.resume, options["frames"], True
    else:
        out = io.run_directory(args.out, "--out")
        scene, frames, resume = _build(args), args.frames, False
    print(f"fem_reference {scene.kind}: {scene.mesh!r}, walls {', '.join(scene.names)} at rates "
          f"{scene.rates.tolist()} to {scene.to}, {scene.loading_periods:g} T1 → {out}", file=sys.stderr)
    history = scene.run(out=out, frames=frames, resume=resume, checkpoint_interval=args.checkpoint_every)
    lead = scene.lead_name
    print(f"done: {len(history['time'])} rows, final ρ_{lead} = {history[f'relative_position_{lead}'][-1]:.4f}, "
          f"F_{lead} = {history[f'force_{lead}'][-1]:.5g} N, R_eq = {history['equivalent_radius'][-1]:.6g} m, "
          f"D = {history['relative_density'][-1]:.4f}")


def main(argv=None):
    """Entry point; returns the process exit status (:mod:`densecontact.cli`)."""
    parser = _parser()
    args = parser.parse_args(argv)
    if (args.resume is None) == (args.scene is None):
        parser.error("give a scene (hydrostatic, triaxial, lattice or packing) or --resume DIR")
    out = args.resume or args.out
    return run_command(PROG, lambda: _run(args), resume_hint=f"{PROG} --resume {shlex.quote(out)}")


if __name__ == "__main__":
    sys.exit(main())
