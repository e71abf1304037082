"""Lattice dies (BCC, FCC): the Voronoi cells, Hertz at small strain, the average stress, symmetry,
the scenes and their command line; the multi-stage triaxial paths."""

import json
import math
import pathlib
import tempfile

import numpy as np
import pytest
from scipy.spatial import cKDTree

from densecontact import io
from fem_reference import (
    LATTICES, Material, Scene, Simulation, WallSchedule, WallSet, lattice, octant_cell_volume, octant_mesh,
    triaxial,
)
from fem_reference.__main__ import main
from fem_reference.scenes import DEFAULT_LATTICE_DENSITY, _Run

R = 0.5e-3
PLASTIC = Material(E=10e9, nu=0.3, yield_stress=100e6)
ELASTIC = Material(E=10e9, nu=0.3)


def lattice_sites(kind, a, reach=2):
    """Sites of the lattice with cubic constant a within ``reach`` unit cells of the origin."""
    k = np.arange(-reach, reach + 1)
    cube = np.stack(np.meshgrid(k, k, k, indexing="ij"), -1).reshape(-1, 3).astype(float)
    if kind == "sc":
        return a * cube
    if kind == "bcc":
        return a * np.vstack([cube, cube + 0.5])
    half = np.stack(np.meshgrid(*[np.arange(-2 * reach, 2 * reach + 1)] * 3, indexing="ij"), -1).reshape(-1, 3)
    return 0.5 * a * half[half.sum(axis=1) % 2 == 0].astype(float)  # fcc: even sums of half-steps


CUBIC_CONSTANT = {"sc": 2.0, "bcc": 4.0 / math.sqrt(3.0), "fcc": 2.0 * math.sqrt(2.0)}
"""a / d_nn of each lattice (independent of fem_reference.lattices)."""


@pytest.mark.parametrize("kind", ["sc", "bcc", "fcc"])
def test_walls_bound_the_voronoi_cell_of_the_lattice(kind):
    """Monte Carlo in the positive octant: a point is inside the walls exactly when the origin is its
    nearest lattice site (the Voronoi cell), and the cell volume is a³/(particles per unit cell)."""
    geometry = LATTICES[kind]
    d = 1.0
    a = CUBIC_CONSTANT[kind] * d
    rng = np.random.default_rng(3)
    points = rng.uniform(0.0, a / 2 * 1.05, size=(400_000, 3))  # the cell reaches a/2 along the axes
    nearest = cKDTree(lattice_sites(kind, a)).query(points)[1]
    origin = int(np.argmin(np.linalg.norm(lattice_sites(kind, a), axis=1)))
    in_voronoi = nearest == origin
    in_walls = np.all(points @ geometry.normals.T <= geometry.distance_ratios * d, axis=1)
    assert np.mean(in_voronoi != in_walls) == 0.0
    box = (a / 2 * 1.05) ** 3
    per_cell = {"sc": 1, "bcc": 2, "fcc": 4}[kind]
    monte_carlo = 8 * box * in_voronoi.mean()
    exact = a**3 / per_cell
    assert monte_carlo == pytest.approx(exact, rel=4 * math.sqrt(1 / in_voronoi.sum()))
    assert geometry.cell_volume(d) == pytest.approx(exact, rel=1e-14)
    assert 8 * octant_cell_volume(geometry.normals, geometry.distance_ratios * d) == pytest.approx(exact, rel=1e-12)
    touching = {"sc": math.pi / 6, "bcc": math.pi * math.sqrt(3) / 8, "fcc": math.pi / (3 * math.sqrt(2))}[kind]
    assert geometry.packing_fraction == pytest.approx(touching, rel=1e-14)
    assert geometry.nominal_density(geometry.position_for_density(1.1)) == pytest.approx(1.1, rel=1e-14)


def small_strain(kind, delta, n=8):
    """Elastic lattice compressed homothetically until the nearest-neighbour walls have moved by
    δ (smooth), then held; the final Output and the simulation."""
    geometry = LATTICES[kind]
    mesh = octant_mesh(radius=R, n=n, m=max(1, round(2 * n / 3)))
    T1 = ELASTIC.fundamental_period(R)
    start = geometry.distance_ratios * R
    schedule = (WallSchedule(start=start).move(duration=6 * T1, to=start * (1 - delta), damping=0.2, profile="smooth")
                .hold(duration=4 * T1, damping=1.0))
    sim = Simulation(mesh, ELASTIC, WallSet.from_schedule(schedule, geometry.normals, geometry.wall_names))
    return sim.run(output_every=10_000, progress=False).final, sim


@pytest.mark.parametrize("kind", ["bcc", "fcc"])
def test_elastic_contacts_approach_hertz_at_small_strain(kind):
    """Per nearest-neighbour contact F → (4/3) E* √R δ^(3/2) as δ → 0 (fem.md §6 test 6).

    The lattice's contacts are not independent: each is pushed outward by the others' Poisson
    bulge, an interaction linear in the forces, so F/F_Hertz − 1 grows like √δ. Measured at n = 8:
    F/F_Hertz = 1.018 / 1.185 (bcc) and 1.084 / 1.179 (fcc) at δ = 0.01 / 0.02 R; the simple-cubic
    hydrostatic octant (6 contacts) over two plates (2) on the same mesh is 1.087 / 1.146, and the
    lattice over two plates along the same normal on the mirrored whole sphere (n = 6) 1.09 / 1.18
    (bcc) and 1.11 / 1.19 (fcc). The {100} walls of bcc (2/√3 R away) stay free."""
    ratios = []
    for delta in (0.01, 0.02):
        out, sim = small_strain(kind, delta)
        hertz = 4 / 3 * ELASTIC.E / (1 - ELASTIC.nu**2) * math.sqrt(R) * (delta * R) ** 1.5
        full = out.wall_force * sim.walls.multiplicities
        nearest = full[:3] if kind == "fcc" else full[:1]
        ratios.append(nearest[0] / hertz)
        if kind == "bcc":
            assert full[1:].tolist() == [0.0, 0.0, 0.0]
        assert np.ptp(nearest) <= 1e-9 * nearest[0]
        # equilibrium: each symmetry plane carries the normal components of the octant wall forces
        assert out.symmetry_reaction == pytest.approx(out.wall_force @ sim.walls.normals, rel=1e-3)
        assert out.kinetic_energy < 1e-6 * out.external_work
    assert ratios[0] == pytest.approx(1.0, abs=0.1)
    assert 1.0 < ratios[0] < ratios[1] < 1.25


def plastic_run(kind, n=4, density=1.2):
    """A plastic lattice scene to the nominal ``density`` (at 1.2 nodes on the edges between walls
    touch both) with a hold, run through the scene machinery; its history and the finished simulation."""
    scene = lattice(PLASTIC, octant_mesh(radius=R, n=n, m=max(1, round(2 * n / 3))), kind=kind,
                    density=density, loading_periods=10.0, hold_periods=4.0, outputs=14)
    with tempfile.TemporaryDirectory() as directory:
        run = _Run(scene, pathlib.Path(directory), 0, False, 1e9)
        history = run.execute(False)
    return scene, history, run.sim


@pytest.fixture(scope="module", params=["bcc", "fcc"])
def plastic(request):
    return plastic_run(request.param)


def test_average_stress_of_the_wall_forces_is_the_volume_average_of_the_body(plastic):
    """(S-2) from the wall forces, σ_ii = −(8/V) Σ_k f_k d_k n_k,i² (the history's columns), against
    (1/V_h) Σ_I f_I,i x_I,i of the internal forces (the virial; equal in equilibrium, as the contact
    nodes lie on the walls and the faces are symmetric) and against the volume average of the
    element stresses Σ_e V0_e τ_e,ii / V_h, which leaves out the hourglass forces' virial (1.1 % at
    n = 4, 0.6 % at n = 6)."""
    scene, history, sim = plastic
    u = sim.displacement
    volume = sim.mesh.volume(u)
    virial = np.einsum("ia,ia->a", sim.solid.internal_forces(u), sim.mesh.points + u) / volume
    F = sim.solid.deformation_gradients(u)
    tau, _ = sim.material.kirchhoff_stress(F, sim.solid.state)
    elements = np.einsum("e,eaa->a", sim.solid.reference.volumes, tau) / volume
    columns = np.array([history[f"average_stress_{a}{a}"][-1] for a in "xyz"])
    octant = columns * history["volume"][-1] / (8 * volume)  # the columns' V is normalised by V_h0
    assert virial == pytest.approx(octant, rel=1e-6)
    assert elements == pytest.approx(octant, rel=0.02)
    assert history["pressure"][-1] == pytest.approx(-columns.mean(), rel=1e-14)
    assert history["relative_density"][-1] > 0.99 and history["kinetic_to_internal"][-1] < 1e-12


def test_equivalent_walls_and_planes_carry_equal_loads(plastic):
    """The octant mesh is symmetric under axis permutation, so FCC's three walls, BCC's x, y, z
    walls and the three symmetry planes agree to round-off, deep into plasticity."""
    scene, history, sim = plastic
    walls = scene.names[-3:]
    for quantity in ("force", "area", "tributary_area", "contact_nodes"):
        values = np.array([history[f"{quantity}_{w}"] for w in walls])
        assert np.all(np.ptp(values, axis=0) <= 1e-9 * np.abs(values).max()), quantity
    reactions = np.array([history[f"reaction_{a}"] for a in "xyz"])
    assert np.all(np.ptp(reactions, axis=0) <= 1e-9 * reactions.max())
    stresses = np.array([history[f"average_stress_{a}{a}"] for a in "xyz"])
    assert np.all(np.ptp(stresses, axis=0) <= 1e-9 * np.abs(stresses).max())
    assert history[f"force_{walls[0]}"][-1] > 0


def test_wall_totals_split_each_node_force_onto_its_walls(plastic):
    """numpy twin of the per-chunk wall totals: per node, the least-squares split of −f_int (free
    dofs) onto the normals of the walls holding it, and the roller reactions f_a + Σ μ_k n_k,a."""
    scene, history, sim = plastic
    f = sim.solid.assemble(sim.solid.element_forces)  # forces of the last step's element pass
    normals, free = sim.walls.normals, sim.fixed == 0
    force, reaction = np.zeros(len(normals)), np.zeros(3)
    for node in range(sim.mesh.n_nodes):
        held = np.flatnonzero(sim.contact[node])
        share = np.zeros(len(normals))
        if held.size:
            A = normals[held][:, free[node]].T
            share[held] = np.linalg.lstsq(A, -f[node, free[node]], rcond=None)[0]
        force += share
        reaction += np.where(free[node], 0.0, f[node] + share @ normals)
    out = sim._output(sim.time_step)
    assert out.wall_force == pytest.approx(force, rel=1e-10)
    assert out.symmetry_reaction == pytest.approx(reaction, rel=1e-10)
    assert (sim.contact.sum(axis=1) > 1).any()  # nodes on edges between walls were split


def test_lattice_scene_walls_shrink_the_cell_homothetically():
    mesh = octant_mesh(radius=R, n=2, m=1)
    bcc = lattice(PLASTIC, mesh, kind="bcc", to=0.9)
    assert bcc.names == ("111", "x", "y", "z") and bcc.lead_name == "111" and bcc.kind == "lattice_bcc"
    start, end = bcc.walls.start, bcc.walls.end
    assert start / R == pytest.approx([1.0] + [2 / math.sqrt(3)] * 3, rel=1e-14)
    assert end / start == pytest.approx(np.full(4, 0.9), rel=1e-12)
    for t in np.linspace(0.0, bcc.walls.duration, 7):
        position = bcc.walls.position(t)
        assert position / position[0] == pytest.approx(start / start[0], rel=1e-12)
    fcc = lattice(PLASTIC, mesh, kind="fcc")
    assert fcc.names == ("110", "101", "011") and fcc.walls.multiplicities.tolist() == [2.0, 2.0, 2.0]
    assert LATTICES["fcc"].nominal_density(fcc.to) == pytest.approx(DEFAULT_LATTICE_DENSITY, rel=1e-12)
    assert lattice(PLASTIC, mesh, kind="fcc", density=1.0).to == pytest.approx((math.pi / (3 * math.sqrt(2))) ** (1 / 3))
    assert lattice(PLASTIC, mesh, kind="sc", to=0.8).parameters() == Scene.from_parameters(
        lattice(PLASTIC, mesh, kind="sc", to=0.8).parameters()).parameters()
    for scene in (bcc, fcc):
        record = scene.record()["scene"]
        assert record["walls"]["names"] == list(scene.names) and record["lead"] == scene.names[0]
        assert Scene.from_parameters(record).record()["scene"] == record
    with pytest.raises(ValueError, match="at most one of to and density"):
        lattice(PLASTIC, mesh, kind="bcc", to=0.9, density=1.0)
    with pytest.raises(ValueError, match="kind must be one of"):
        lattice(PLASTIC, mesh, kind="hcp")
    with pytest.raises(ValueError, match="density must be in"):
        lattice(PLASTIC, mesh, kind="fcc", density=-1.0)
    with pytest.raises(ValueError, match=r"to must be in \(0.5, 1\)"):
        lattice(PLASTIC, mesh, kind="fcc", to=1.1)


def test_cli_runs_a_lattice_and_resumes_it(tmp_path, capsys):
    out = tmp_path / "fcc"
    argv = ["lattice", "--kind", "fcc", "--density", "0.9", "--nu", "0.3", "--yield-stress", "100e6", "--n", "3",
            "--loading-periods", "6", "--outputs", "8", "--out", str(out)]
    assert main(argv) == 0
    h = io.read_history(out)
    assert {"force_110", "force_101", "force_011", "area_110", "relative_position_110"} <= set(h)
    assert "force_x" not in h
    assert h["nominal_relative_density"][-1] == pytest.approx(0.9, rel=2e-3)  # one step short
    assert h["force_110"][-1] > 0 and h["relative_density"][-1] < 0.9
    assert main(["--resume", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "done: 9 rows, final ρ_110" in printed
    record = json.loads((out / "run.json").read_text())["parameters"]["scene"]
    assert record["kind"] == "lattice_fcc" and record["walls"]["names"] == ["110", "101", "011"]
    assert main(["lattice", "--kind", "fcc", "--to", "0.9", "--density", "1", "--nu", "0.3",
                 "--out", str(tmp_path / "bad")]) == 2  # one line on stderr (densecontact.cli)


def test_a_two_stage_path_changes_direction_at_rest():
    """Closed die to ρ_x = 0.85, then the lateral walls in to 0.85: the loading time split by the
    fastest wall's travel, each stage ramped up from rest and the first ramped down to rest."""
    mesh = octant_mesh(radius=R, n=2, m=1)
    scene = triaxial(PLASTIC, mesh, rates=[(1, 0, 0), (0, 1, 1)], to=[0.85, 0.85], loading_periods=20, ramp_periods=2)
    walls, T1 = scene.walls, scene.period
    h = 1e-6 * T1

    def velocity(t):
        return (walls.position(t + h) - walls.position(t - h)) / (2 * h)

    assert walls.position(10 * T1) / R == pytest.approx([0.85, 1.0, 1.0], rel=1e-12)
    assert walls.position(20 * T1) / R == pytest.approx([0.85, 0.85, 0.85], rel=1e-12)
    assert np.abs(velocity(10 * T1)).max() < 1e-5 * np.abs(velocity(5 * T1)).max()  # at rest at the switch
    assert velocity(5 * T1)[1:].tolist() == [0.0, 0.0] and velocity(15 * T1)[0] == 0.0
    # equal travels, equal times: the last stage has no ramp-down, so it cruises at (10 − 2)/(10 − 1) the speed
    assert velocity(15 * T1)[1] == pytest.approx(8 / 9 * velocity(5 * T1)[0], rel=1e-6)
    assert Scene.from_parameters(scene.parameters()).parameters() == scene.parameters()
    with pytest.raises(ValueError, match="one final position per stage"):
        triaxial(PLASTIC, mesh, rates=[(1, 0, 0), (0, 1, 1)], to=0.85)
    with pytest.raises(ValueError, match=r"to\[1\] must be in"):
        triaxial(PLASTIC, mesh, rates=[(1, 0, 0), (1, 1, 1)], to=[0.85, 0.9])  # x is at 0.85 already
    with pytest.raises(ValueError, match="leaves no constant-rate part"):
        triaxial(PLASTIC, mesh, rates=[(1, 0, 0), (0, 1, 1)], to=[0.85, 0.85], loading_periods=6, ramp_periods=2)


def test_cli_runs_a_two_stage_triaxial_path(tmp_path):
    out = tmp_path / "die_then_sides"
    argv = ["triaxial", "--rates", "1,0,0/0,1,1", "--to", "0.92/0.92", "--nu", "0.3", "--yield-stress", "100e6",
            "--n", "3", "--loading-periods", "12", "--outputs", "12", "--out", str(out)]
    assert main(argv) == 0
    h = io.read_history(out)
    half = len(h["time"]) // 2
    assert h["relative_position_x"][half] == pytest.approx(0.92, abs=1e-6)  # the stop ramp ends at rest
    assert h["relative_position_y"][half] == 1.0 and h["relative_position_y"][-1] == pytest.approx(0.92, abs=2e-3)
    assert h["force_y"][-1] > h["force_y"][half] > 0  # the lateral walls held the die's sides, then moved
    assert main(["triaxial", "--rates", "1,0,0/0,1", "--nu", "0.3", "--out", str(tmp_path / "bad")]) == 2
