"""The particle-state law: a particle's contacts seen together, not each on its own (docs/model.md §9.5).

The state is the **particle**: its k contact planes (radical planes for pairs (M-38), the plane
itself for walls) bound its cell; the particle is a ball of free radius R clipped by that cell,
with R set by volume conservation over all contacts at once (M-47) and the volume by the elastic
equivalent radius R_eq (S-4). Per contact j:

- the contact area A_j is the cell facet's part inside the ball (a rounded polygon once contacts
  impinge), exact (:mod:`dem_contact.cell_geometry`);
- the contact pressure is the state-dependent pressure (P-1) for a contact made by indentation,
  and c_b sigma_y plus the cell's normal stress for one made by the particle bulging against it
  (a closed-die side wall), blended by the contact's indentation share (M-50, M-51); where the
  contacts leave a direction free (their fabric, M-54) the indentation pressure goes over to the
  free-flow pressure sigma_y with the contact's share of the particle's section (M-55);
- the confinement is the porous cell's stress on the facet: Gurson's yield surface at the cell
  porosity (the hollow sphere (M-27) of (P-1) when the strain is isotropic), at the point that
  normality picks for the cell's strain, carried in proportion to the facet's contact coverage
  (M-48, M-49, M-53);
- a full cell is the fully dense branch: the volumetric pressure plus the yield deviator (M-52).

For six equal walls every one of these reduces to the default :class:`dem_contact.FrenningLaw`
(the pressure branch is (P-1) exactly; after impingement its confinement branch carries the force,
and the facet stress is (P-1)'s Sigma_G): ``tests/test_dem_contact_particle_state.py`` holds the
two to round-off.
"""

import functools
import json
from importlib import resources

import numpy as np

from densecontact import checks

from . import _cell_kernels as cell_kernels
from . import _particle_state_kernels as kernels
from . import _particle_state_layout as layout
from . import bulk, cell_geometry, engine
from ._geometry_kernels import CORNER_COEFFICIENT, R_BAR_FULL_DENSITY
from .frenning import FrenningLaw, calibrated_parameters

REFERENCE_NODES = 4097
"""Nodes of the stage-2 reference curves in the law's table (:func:`hydrostatic_reference`)."""
BOX_NORMALS = np.array([[1.0, 0, 0], [-1.0, 0, 0], [0, 1.0, 0], [0, -1.0, 0], [0, 0, 1.0], [0, 0, -1.0]])
"""Outward normals of six walls about a particle (x, -x, y, -y, z, -z)."""
STATE_DEFAULTS_FILE = "particle_state_defaults.json"
"""The calibrated bulge pressure, in ``dem_contact/data/`` (``python -m validation.state_law --write``)."""
DEFAULT_SHARE_ONSET = 0.5
"""sigma_c: a contact with less than half the indentation share of the simple-cubic contact at the
same r / R_eq counts progressively as a bulge (M-50)."""
DEFAULT_FREE_FABRIC = 1.0 / 6.0
"""lambda_c of (M-54): a direction is fully free when no contact normal has a component along it
and not free at all once the contact fabric's eigenvalue along it is half the isotropic 1/3."""
DEFAULT_FREE_RAMP = 0.05
"""a_0 of (M-54): a contact constrains its direction fully once a_bar = 0.05 (a smoothing of
"touching or not", so that the forces stay continuous when a plane is first reached)."""


@functools.lru_cache(maxsize=1)
def calibrated_bulge_pressure():
    """c_b of (M-51) fitted on the closed-die FEM path (read from :data:`STATE_DEFAULTS_FILE`)."""
    record = json.loads(resources.files(__package__).joinpath("data", STATE_DEFAULTS_FILE).read_text())
    return float(record["parameters"]["bulge_pressure"])


def hydrostatic_reference(nodes=REFERENCE_NODES):
    """The stage-2 reference curves of the simple-cubic cell with the clipped-sphere geometry: ``table``.

    A ball of volume 4 pi/3 between six walls at r_bar after impingement (r_bar_d <= r_bar < r_bar_1):
    the facet coverage chi_h = A_bar/(4 r_bar^2) and the indentation share
    s_hyd = (1 - r_bar)/(R_bar - r_bar), at ``nodes`` values of v = sqrt(1 - (phi/c)^(1/3)) uniform
    on [0, 1] (phi = 1 - pi/(6 r_bar^3)); before impingement both have closed forms in the kernels.
    Layout [chi_h | s_hyd]. Linear interpolation in v is within 2e-8 of the exact curves.
    """
    v = np.linspace(0.0, 1.0, nodes)
    phi = CORNER_COEFFICIENT * (1.0 - v * v) ** 3
    polygons, counts, scratch, bases, inner = cell_kernels.work_arrays(6)
    areas, omegas = np.empty(6), np.empty(6)
    share, coverage = np.empty(nodes), np.empty(nodes)
    for k, porosity in enumerate(phi):
        r = R_BAR_FULL_DENSITY / np.cbrt(1.0 - porosity)
        distances = np.full(6, r)
        if porosity <= 0.0:  # the cube is exactly full: the ball covers it
            free, areas[0] = np.sqrt(3.0) * r, 4.0 * r * r
        else:
            cell_kernels.build_facets(BOX_NORMALS, distances, 6, polygons, counts, scratch, bases, inner)
            free = cell_kernels.free_radius(polygons, counts, inner, distances, 6, 4.0 * np.pi / 3.0, np.sqrt(3.0) * r,
                                            areas, omegas)
        share[k] = (1.0 - r) / (free - r)
        coverage[k] = areas[0] / (4.0 * r * r)
    return np.concatenate([coverage, share])


def box_planes(wall_distances):
    """The six planes of walls at distances (w_x, w_y, w_z) [m]: (normals (6, 3), distances (6,))."""
    w = np.asarray(wall_distances, dtype=np.float64).reshape(3)
    return BOX_NORMALS.copy(), np.repeat(w, 2)


class ParticleStateLaw:
    """The particle-state law (module docstring) for one material.

    In a DEM engine it travels as ``law_id`` (:data:`dem_contact.engine.PARTICLE_STATE`),
    ``params`` and ``table`` into a per-particle pass (:func:`dem_contact.engine.particle_state_forces`).
    Its pair methods (``force``, ``stiffness``, ``wall_force``, ``max_stiffness``) are those of
    ``hydrostatic``, the default :class:`dem_contact.FrenningLaw` of the same material, which this
    law reproduces for six equal walls.

    Parameters
    ----------
    E, nu, yield_stress : float
        Young's modulus [Pa] > 0, Poisson's ratio in (-1, 0.5), von Mises yield stress [Pa] > 0.
    radius : float
        Initial particle radius R_p0 [m] > 0 of the numpy methods.
    hardness, softening, exponent, beta, onset_density : float, optional
        The state-dependent pressure (P-1) and the cell's reference porosity 1 - D_0; default the
        shipped calibration of the default :class:`dem_contact.FrenningLaw`.
    bulge_pressure : float, optional
        c_b > 0 of (M-51), default :func:`calibrated_bulge_pressure`.
    share_onset : float, optional
        sigma_c in (0, 1] of (M-50), default :data:`DEFAULT_SHARE_ONSET`.
    volumetric : str
        Volumetric energy of :mod:`dem_contact.bulk`.
    full_density_porosity : float
        Cell porosity epsilon in (0, 0.01] below which the cell is fully dense (M-52).
    free_fabric, free_ramp : float
        lambda_c in (0, 1/3] and a_0 > 0 of the free-direction measure (M-54), default
        :data:`DEFAULT_FREE_FABRIC` and :data:`DEFAULT_FREE_RAMP`.
    """

    def __init__(self, E, nu, yield_stress, radius, *, hardness=None, softening=None, exponent=None, beta=None,
                 onset_density=None, bulge_pressure=None, share_onset=None, volumetric="quadratic",
                 full_density_porosity=1e-6, free_fabric=DEFAULT_FREE_FABRIC, free_ramp=DEFAULT_FREE_RAMP):
        self.E = checks.positive("E", E)
        self.nu = checks.in_range("nu", nu, -1.0, 0.5)
        self.yield_stress = checks.positive("yield_stress", yield_stress)
        self.radius = checks.positive("radius", radius)
        shipped = calibrated_parameters()
        given = {"hardness": hardness, "softening": softening, "exponent": exponent, "beta": beta,
                 "onset_density": onset_density}
        chosen = {name: shipped[name] if value is None else value for name, value in given.items()}
        self.hardness = checks.positive("hardness", chosen["hardness"])
        self.softening = checks.positive("softening", chosen["softening"])
        self.exponent = checks.positive("exponent", chosen["exponent"])
        self.beta = checks.positive("beta", chosen["beta"])
        self.onset_density = checks.in_range("onset_density", chosen["onset_density"], np.pi / 6.0, 1.0,
                                             low_open=False)
        self.bulge_pressure = checks.positive(
            "bulge_pressure", calibrated_bulge_pressure() if bulge_pressure is None else bulge_pressure)
        self.share_onset = checks.in_range("share_onset", DEFAULT_SHARE_ONSET if share_onset is None else share_onset,
                                           0.0, 1.0, high_open=False)
        self.free_fabric = checks.in_range("free_fabric", free_fabric, 0.0, 1.0 / 3.0, high_open=False)
        self.free_ramp = checks.positive("free_ramp", free_ramp)
        self.volumetric = checks.choice("volumetric", volumetric, bulk.VOLUMETRIC_FUNCTIONS)
        self.full_density_porosity = checks.in_range("full_density_porosity", full_density_porosity, 0.0, 0.01,
                                                     high_open=False)
        self.bulk_modulus = bulk.bulk_modulus(self.E, self.nu)
        self.params = self._build_params()
        self.table = hydrostatic_reference()
        for array in (self.params, self.table):
            array.setflags(write=False)
        self.hydrostatic = FrenningLaw(self.E, self.nu, self.yield_stress, self.radius, pressure="state",
                                       hardness=self.hardness, softening=self.softening, exponent=self.exponent,
                                       beta=self.beta, onset_density=self.onset_density, volumetric=self.volumetric,
                                       full_density_porosity=self.full_density_porosity)
        self.max_stiffness = self.hydrostatic.max_stiffness

    def _build_params(self):
        params = np.zeros(layout.N_PARAMS)
        params[layout.YIELD_STRESS] = self.yield_stress
        params[layout.BULK_RATIO] = self.bulk_modulus / self.yield_stress
        params[layout.VOLUMETRIC] = bulk.volumetric_id(self.volumetric)
        params[layout.MODULUS_RATIO] = self.E / (1.0 - self.nu**2) / self.yield_stress
        params[layout.HARDNESS], params[layout.SOFTENING] = self.hardness, self.softening
        params[layout.EXPONENT], params[layout.BETA] = self.exponent, self.beta
        params[layout.LOG_REFERENCE] = np.log1p(-self.onset_density)
        params[layout.BULGE_PRESSURE], params[layout.SHARE_ONSET] = self.bulge_pressure, self.share_onset
        params[layout.SWITCH_POROSITY] = self.full_density_porosity
        params[layout.N_SHARE] = REFERENCE_NODES
        params[layout.FREE_FABRIC], params[layout.FREE_RAMP] = self.free_fabric, self.free_ramp
        return params

    law_id = engine.PARTICLE_STATE
    has_history = False
    uses_equivalent_radius = True
    name = "particle_state"

    def force(self, overlap):
        """Pair force [N] of two equal particles at ``overlap`` [m] in a hydrostatic neighbourhood."""
        return self.hydrostatic.force(overlap)

    def stiffness(self, overlap):
        """Pair tangent stiffness [N/m] of :meth:`force`."""
        return self.hydrostatic.stiffness(overlap)

    def equivalent_radius(self, wall_distance):
        """R_eq [m] of the particle between six equal walls at ``wall_distance``."""
        return self.hydrostatic.equivalent_radius(wall_distance)

    def __setattr__(self, name, value):
        if name in self.__dict__:
            raise AttributeError(f"{type(self).__name__} is immutable; build a new law instead")
        super().__setattr__(name, value)

    @property
    def arguments(self):
        """The constructor arguments that rebuild this law: ``ParticleStateLaw(**law.arguments)``."""
        names = ("E", "nu", "yield_stress", "radius", "hardness", "softening", "exponent", "beta", "onset_density",
                 "bulge_pressure", "share_onset", "volumetric", "full_density_porosity",
                 "free_fabric", "free_ramp")
        return {name: getattr(self, name) for name in names}

    def cell_forces(self, normals, distances, radius=None):
        """The self-consistent state of one particle between k frictionless planes (monotonic loading).

        Parameters
        ----------
        normals : array_like (k, 3)
            Unit outward normals of the contact planes.
        distances : array_like (k,)
            Distances [m] of the planes from the particle centre (> 0: the centre is inside the cell).
        radius : float, optional
            Initial radius R_p0 [m] (default ``self.radius``).

        Returns
        -------
        dict with ``force`` (k,) [N] (compressive normal force of each plane), ``area`` (k,) [m^2]
        (contact area; the facet area when fully dense), ``facet_area`` (k,) [m^2], ``free_radius``
        R [m] (inf when fully dense), ``equivalent_radius`` R_eq [m], ``porosity`` 1 - V_p/V_cell
        (1 for an open cell, 0 when fully dense) and ``dense`` (bool).
        """
        normals, distances = _planes(normals, distances)
        radius = self.radius if radius is None else checks.positive("radius", radius)
        count = distances.size
        work = kernels.work_arrays(count)
        forces = np.empty(count)
        req, free, porosity, dense = kernels.solve_cell(self.params, self.table, normals, distances, count, radius,
                                                         *work, forces)
        return {"force": forces, "area": work[5][:count].copy(), "facet_area": work[7][:count].copy(),
                "free_radius": free, "equivalent_radius": req, "porosity": porosity, "dense": bool(dense)}

    def box_forces(self, wall_distances, radius=None):
        """:meth:`cell_forces` of walls at (w_x, w_y, w_z) [m]: the force on one wall per axis (3,)."""
        normals, distances = box_planes(wall_distances)
        return self.cell_forces(normals, distances, radius)["force"][::2]

    def wall_force(self, wall_distance):
        """Force [N] on one of six equal walls at ``wall_distance`` [m] from the centre (array_like)."""
        w = np.asarray(checks.finite_array("wall_distance", wall_distance), dtype=np.float64)
        out = np.zeros(w.size)
        for k, distance in enumerate(w.ravel()):
            if distance < self.radius:
                out[k] = self.box_forces(np.full(3, distance))[0]
        return out.reshape(w.shape)


# -- numpy twins of the kernels (docs/model.md §9.5), for the tests -------------------------------

def strain_measures(normals, distances, radius, areas=None):
    """Twin of the kernel: E (3, 3) fitted to n . E . n = ln(R_p0 / r) in least squares (M-48) over
    the planes in contact (``areas`` > 0; all if None), eps_v = tr E and eps_eq = sqrt(2/3 e:e);
    unconstrained directions at their minimum norm."""
    normals, distances = np.asarray(normals, float), np.asarray(distances, float)
    if areas is not None:
        normals, distances = normals[np.asarray(areas) > 0], distances[np.asarray(areas) > 0]
    rows = np.column_stack([normals[:, 0] ** 2, normals[:, 1] ** 2, normals[:, 2] ** 2, 2 * normals[:, 0] * normals[:, 1],
                            2 * normals[:, 0] * normals[:, 2], 2 * normals[:, 1] * normals[:, 2]])
    e = np.linalg.lstsq(rows, np.log(radius / distances), rcond=1e-9)[0]
    tensor = np.array([[e[0], e[3], e[4]], [e[3], e[1], e[5]], [e[4], e[5], e[2]]])
    deviator = tensor - np.trace(tensor) / 3.0 * np.eye(3)
    return tensor, float(np.trace(tensor)), float(np.sqrt(2.0 / 3.0 * np.sum(deviator * deviator)))


def gurson_point(f, ratio):
    """Twin of the kernel (M-49): (Sigma_m / Y, Sigma_eq / Y) on Gurson's surface where normality
    gives eps_eq / eps_v = ``ratio``, by bisection on x = 3 Sigma_m / (2 Y) in [0, ln(1/f)]."""
    from scipy.optimize import brentq

    top = -np.log(f)
    if ratio <= 0.0:
        return 2.0 / 3.0 * top, 0.0
    c = 1.5 * ratio * f
    g = lambda x: (c * np.sinh(x)) ** 2 + 2 * f * np.cosh(x) - 1 - f * f  # noqa: E731
    x = brentq(g, 0.0, top, xtol=1e-15, rtol=1e-15) if g(top) > 0 else top
    return 2.0 / 3.0 * x, c * np.sinh(x)


def twin_side_forces(law, normals, distances, req, radius):
    """Numpy twin of the kernel ``side_forces``: the contact forces [N] at a given R_eq, on
    :mod:`dem_contact.cell_geometry`; returns (forces, areas, free radius, porosity)."""
    normals, distances = _planes(normals, distances)
    volume = 4.0 * np.pi * req**3 / 3.0
    polygons, _, open_cell = cell_geometry.facets(normals, distances)
    facet = np.array([cell_geometry._polygon_area(p) for p in polygons])
    cell = np.inf if open_cell else float(np.sum(distances * facet) / 3.0)
    epsilon, sigma = law.full_density_porosity, law.yield_stress

    def strains(areas):
        tensor, volumetric, equivalent = strain_measures(normals, distances, radius, areas)
        deviator = tensor - volumetric / 3.0 * np.eye(3)
        return volumetric, equivalent, np.einsum("ki,ij,kj->k", normals, deviator, normals)

    def stress(porosity):
        f = porosity / (1.0 - law.onset_density)
        if volumetric <= 0.0 or f >= 1.0:
            return 0.0, 0.0
        mean, eq = gurson_point(f, equivalent / volumetric)
        return law.beta * mean, law.beta * (2.0 / 3.0 * eq / equivalent if equivalent > 0 else 0.0)

    if cell * (1.0 - epsilon) <= volume:
        volumetric, equivalent, normal_strain = strains(facet)
        J = max((1.0 - epsilon) * cell / (4.0 * np.pi * radius**3 / 3.0), 0.5)
        mean, scale = stress(epsilon)
        pressure = bulk.cauchy_pressure(J, law.bulk_modulus, law.volumetric) / sigma
        dev = scale * normal_strain if mean > 0 else 0.0
        return sigma * (1.0 - epsilon) * facet * np.maximum(pressure + dev, 0.0), facet, np.inf, 0.0
    free, state = cell_geometry.free_radius(normals, distances, volume)
    areas = state["areas"]
    volumetric, equivalent, normal_strain = strains(areas)
    porosity = 1.0 if open_cell else 1.0 - volume / cell
    mean, scale = stress(porosity)
    coverage = _twin_reference_coverage(law, porosity)
    freedom, fabric = free_direction(law, normals, areas, req)
    areas = areas.copy()
    forces = np.zeros(distances.size)
    ratio = law.E / (1.0 - law.nu**2) / sigma
    for j in np.flatnonzero(areas > 0.0):
        if freedom > 0.0:  # (M-56)
            constraint = min(1.0, 3.0 * normals[j] @ fabric @ normals[j])
            radius_j = free - freedom * constraint * (free - req)
            areas[j] = cell_geometry.contact_patch(state["facets"][j], distances[j], radius_j)[0]
            if areas[j] <= 0.0:
                continue
        normal_stress = mean + scale * normal_strain[j] if mean > 0 else 0.0
        a_bar = np.sqrt(areas[j] / np.pi) / req
        x = ratio * a_bar
        local = max((2.0 / 3.0) * (1.0 + np.log(x / 3.0)), min(4.0 * x / (3.0 * np.pi), 1.1))
        softened = law.hardness * -np.expm1(-law.softening * a_bar ** (-law.exponent))
        indentation = min(local, softened)
        indentation += freedom * min(a_bar * a_bar, 1.0) * (1.0 - indentation)
        share = max(req - distances[j], 0.0) / (free - distances[j])
        weight = min(1.0, share / (_twin_reference_share(law, distances[j] / req) * law.share_onset))
        pressure = weight * indentation + (1.0 - weight) * (min(local, law.bulge_pressure) + max(normal_stress, 0.0))
        force = pressure * areas[j]
        if normal_stress > 0.0:
            carried = facet[j] if coverage <= 0 else min(facet[j], areas[j] / (coverage * (1.0 - 1e-6)))
            force = max(force, normal_stress * carried)
        forces[j] = sigma * force
    return forces, areas, free, porosity


def free_direction(law, normals, areas, req):
    """Twin of the kernel (M-54): (eta, N) with eta = 1 - lambda_min(N) / lambda_c (clipped to [0, 1])
    of the contact fabric N = sum_j w_j n_j n_j / sum_j w_j, w_j = min(1, a_bar_j / a_0), over the
    contacts (``areas`` > 0)."""
    touching = np.asarray(areas) > 0.0
    if not np.any(touching):
        return 0.0, np.zeros((3, 3))
    weights = np.minimum(1.0, np.sqrt(np.asarray(areas)[touching] / np.pi) / (req * law.free_ramp))
    n = np.asarray(normals)[touching]
    fabric = np.einsum("k,ki,kj->ij", weights, n, n) / weights.sum()
    return float(np.clip(1.0 - np.linalg.eigvalsh(fabric)[0] / law.free_fabric, 0.0, 1.0)), fabric


def _twin_reference_share(law, r_bar):
    """s_hyd(r_bar) of the simple-cubic cell, solved directly on :mod:`dem_contact.cell_geometry`."""
    if r_bar >= 1.0:
        return 1.0
    r = max(r_bar, R_BAR_FULL_DENSITY * (1 + 1e-12))
    free, _ = cell_geometry.free_radius(BOX_NORMALS, np.full(6, r), 4.0 * np.pi / 3.0)
    return (1.0 - r) / (free - r)


def _twin_reference_coverage(law, porosity):
    """chi_h(phi) of the simple-cubic cell, solved directly on :mod:`dem_contact.cell_geometry`."""
    if porosity >= 1.0 - np.pi / 6.0:
        return 0.0
    r = R_BAR_FULL_DENSITY / np.cbrt(1.0 - porosity)
    free, state = cell_geometry.free_radius(BOX_NORMALS, np.full(6, r), 4.0 * np.pi / 3.0)
    return state["areas"][0] / (4.0 * r * r)


def _planes(normals, distances):
    normals = np.ascontiguousarray(checks.finite_array("normals", normals), dtype=np.float64)
    distances = np.ascontiguousarray(checks.finite_array("distances", distances), dtype=np.float64).ravel()
    if normals.ndim != 2 or normals.shape[1] != 3 or normals.shape[0] != distances.size:
        raise ValueError(f"normals must have shape (k, 3) with k = distances.size = {distances.size}, "
                         f"got {normals.shape}")
    if not 1 <= distances.size <= cell_kernels.MAX_PLANES:
        raise ValueError(f"distances must hold 1 to {cell_kernels.MAX_PLANES} planes, got {distances.size}")
    lengths = np.linalg.norm(normals, axis=1)
    if np.any(np.abs(lengths - 1.0) > 1e-9):
        raise ValueError(f"normals must be unit vectors (|n| = 1 within 1e-9), got lengths {lengths.min():.6g}"
                         f"..{lengths.max():.6g}")
    if np.any(distances <= 0.0):
        raise ValueError("distances must be > 0 (every plane with the particle centre on its inner side), "
                         f"got min {distances.min():g}")
    return normals, distances


__all__ = ["BOX_NORMALS", "ParticleStateLaw", "box_planes", "calibrated_bulge_pressure", "cell_geometry",
           "hydrostatic_reference"]
