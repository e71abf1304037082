"""The R_eq-reduced mechanistic contact law of Frenning (2015), as a DEM plug-in (model.md §7, §9).

A particle of initial radius R_p0 loses volume elastically, V = 4 pi R_eq^3 / 3 with
P = p(J), J = (R_eq / R_p0)^3 (S-4); its plastic shape is that of a rigid-plastic particle of radius
R_eq, whose face force is F = R_eq^2 sigma_y f(r / R_eq) (the master curve, §6). Two variants:

``variant="hydrostatic"`` (default, stateless)
    Each contact side is solved as the particle of the hydrostatic cell at its plane distance r:
    the self-consistent R_eq of (M-31) gives F = sigma_y R_p0^2 Phi(rho), rho = r / R_p0, a function
    of the material only. This is what the numpy methods return, and what :func:`tabulate` tables.
``variant="particle"`` (per-particle R_eq)
    Option L of §9.4 with each particle's own R_eq, updated by the engine from the particle's
    contact virial (:func:`dem_contact.engine.equivalent_radius_update`). Side force
    R_eq^2 sigma_y f(r / R_eq), pair force the mean of the two sides.

Near full density the hardening branch diverges like ln(1/(1 - D)); the self-consistent porosity
of stiff particles is then far below machine epsilon. The law therefore switches to the fully
dense bulk branch (M-33) at porosity 1 - D = ``full_density_porosity`` (epsilon): continuous, and
monotone in overlap, for any overlap. Replacing the exact branch there moves the contact distance
at which a force is reached by at most epsilon/3 relative (the cube r^3 differs by the factor
1 - epsilon from the exactly dense one), so the force at fixed rho differs by at most about
kappa epsilon (4 r^2); both figures are printed by ``validation/benchmarks/bench_dem_contact.py``.
"""

from collections import namedtuple

import numpy as np

from densecontact import checks

from . import _frenning_kernels as kernels
from . import _frenning_layout as layout
from . import bulk, engine, hydrostatic
from ._arrays import finite as _finite
from ._arrays import side_arguments
from ._geometry_kernels import R_BAR_FULL_DENSITY
from .laws import ScaledForceLaw

VARIANTS = ("hydrostatic", "particle")

HydrostaticState = namedtuple("HydrostaticState", "radius_ratio r_bar scaled_force scaled_slope")
HydrostaticState.__doc__ = """Self-consistent hydrostatic solution at rho = r / R_p0.

radius_ratio : R_eq / R_p0; r_bar : r / R_eq; scaled_force : Phi = F / (sigma_y R_p0^2);
scaled_slope : dPhi/drho.
"""


class FrenningLaw(ScaledForceLaw):
    """Frenning's R_eq-reduced contact law for elastoplastic spheres at high relative density.

    The numpy methods (``force``, ``stiffness``, ``wall_force``, ``wall_stiffness``,
    ``equivalent_radius``) return the hydrostatic solution for either variant; ``local_force`` and
    ``update_equivalent_radius`` expose the per-particle kernels.

    Master curve (model.md §6): Model A, F_bar = p A_bar (M-24), or Model A+G with geometrical
    hardening after impingement, F_bar = max(p A_bar, beta (8/3) r_bar^2 ln(1/(1 - D))) (M-29); p is
    alpha sigma_y (``pressure="hardness"``, M-23) or an elastic-plastic transition saturating at
    alpha (``pressure="cavity"``, see :func:`dem_contact.hydrostatic.contact_pressure`). Elastic
    volume change through R_eq (S-5, M-31) with the volumetric energy ``volumetric``
    (:mod:`dem_contact.bulk`); fully dense bulk branch (M-33) past the switch porosity.

    Parameters
    ----------
    E, nu, yield_stress : float
        The particle material: Young's modulus [Pa] > 0, Poisson's ratio in (-1, 0.5) and the
        von Mises yield stress sigma_y [Pa] > 0 (no hardening).
    radius : float
        Initial particle radius R_p0 [m], > 0, used by the numpy methods (the engine kernels take
        each particle's radius).
    alpha : float
        p / sigma_y of the hardness branch (> 0), default 3 (M-23).
    beta : float
        Geometrical-hardening factor (>= 0), default 1 (M-29).
    hardening : bool
        Model A+G (True, default) or Model A.
    volumetric : str
        ``"quadratic"`` (S-4, default), ``"simo_hughes"`` or ``"logarithmic"``.
    pressure : str
        ``"hardness"`` (default) or ``"cavity"``.
    variant : str
        ``"hydrostatic"`` (default) or ``"particle"``: what the engine computes (module docstring).
    full_density_porosity : float
        Porosity epsilon in (0, 0.01] at which the bulk branch takes over, default 1e-6.

    Attributes
    ----------
    bulk_modulus : float
        kappa = E / (3 (1 - 2 nu)) [Pa].
    full_density_distance : float
        Wall distance [m] below which the hydrostatic solution is on the bulk branch.
    max_stiffness : float
        Largest wall stiffness dF/d(delta) [N/m] the engine kernels of this variant produce for a
        particle of radius ``radius`` (it scales with the radius; a pair of equal particles: at
        most the same). Engines need it for the critical time step.
    """

    def __init__(
        self,
        E,
        nu,
        yield_stress,
        radius,
        alpha=3.0,
        beta=1.0,
        hardening=True,
        *,
        volumetric="quadratic",
        pressure="hardness",
        variant="hydrostatic",
        full_density_porosity=1e-6,
    ):
        self.E = checks.positive("E", E)
        self.nu = checks.in_range("nu", nu, -1.0, 0.5)
        self.yield_stress = checks.positive("yield_stress", yield_stress)
        self.radius = checks.positive("radius", radius)
        self.alpha = checks.positive("alpha", alpha)
        self.beta = checks.non_negative("beta", beta)
        if not isinstance(hardening, (bool, np.bool_)):
            raise ValueError(f"hardening must be True or False, got {hardening!r}")
        self.hardening = bool(hardening)
        self.volumetric = checks.choice("volumetric", volumetric, bulk.VOLUMETRIC_FUNCTIONS)
        self.pressure = checks.choice("pressure", pressure, layout.PRESSURE_MODELS)
        self.variant = checks.choice("variant", variant, VARIANTS)
        self.full_density_porosity = checks.in_range(
            "full_density_porosity", full_density_porosity, 0.0, 0.01, high_open=False
        )
        self.bulk_modulus = bulk.bulk_modulus(self.E, self.nu)
        self.law_id = engine.FRENNING_PARTICLE if variant == "particle" else engine.FRENNING_HYDROSTATIC
        self.uses_equivalent_radius = variant == "particle"
        super().__init__(self._build_params())
        self.full_density_distance = self.params[layout.SWITCH_DISTANCE] * self.radius
        self.max_stiffness = self.yield_stress * self.radius * self._max_scaled_stiffness()

    def _build_params(self):
        params = np.zeros(layout.N_PARAMS)
        sigma, epsilon = self.yield_stress, self.full_density_porosity
        modulus_ratio = self.E / (1.0 - self.nu**2) / sigma
        beta = self.beta if self.hardening else 0.0
        params[layout.YIELD_STRESS], params[layout.BULK_RATIO] = sigma, self.bulk_modulus / sigma
        params[layout.ALPHA], params[layout.BETA] = self.alpha, beta
        params[layout.VOLUMETRIC] = bulk.volumetric_id(self.volumetric)
        params[layout.PRESSURE_MODEL] = layout.PRESSURE_MODELS.index(self.pressure)
        params[layout.MODULUS_RATIO] = modulus_ratio
        params[layout.HARDENING_OFFSET] = hydrostatic.hardening_offset(
            self.alpha, beta, self.pressure, modulus_ratio
        )
        params[layout.SWITCH_POROSITY] = epsilon
        r_switch = R_BAR_FULL_DENSITY / np.cbrt(1.0 - epsilon)
        params[layout.SWITCH_RADIUS] = r_switch
        switch = kernels.master_curves(params, np.array([r_switch]), np.array([epsilon]))
        params[layout.SWITCH_FORCE], params[layout.SWITCH_SLOPE] = switch[0][0], switch[1][0]
        switch_pressure = 1.5 / np.pi * r_switch * params[layout.SWITCH_FORCE]
        if switch_pressure >= bulk.cauchy_pressure(
            layout.FLOOR_VOLUME_RATIO, params[layout.BULK_RATIO], self.volumetric
        ):
            raise ValueError(
                f"yield_stress must be small against the bulk modulus {self.bulk_modulus:g} Pa: at "
                f"{sigma:g} Pa the fully dense switch pressure {switch_pressure * sigma:g} Pa would "
                f"compress the particle below the volume floor J = {layout.FLOOR_VOLUME_RATIO}"
            )
        J_switch = bulk.volume_ratio_from_pressure(
            switch_pressure, params[layout.BULK_RATIO], self.volumetric
        )
        params[layout.SWITCH_DISTANCE] = r_switch * np.cbrt(J_switch)
        params[layout.FLOOR_DISTANCE] = r_switch * np.cbrt(layout.FLOOR_VOLUME_RATIO)
        floor = kernels.bulk_scaled_forces(params, np.array([params[layout.FLOOR_DISTANCE]]))
        params[layout.FLOOR_FORCE], params[layout.FLOOR_SLOPE] = floor[0][0], floor[1][0]
        return params

    def _max_scaled_stiffness(self):
        """max |dF/dr| / (sigma_y R_p0) over every overlap, on a dense grid plus the branch ends."""
        p = self.params
        floor, top = p[layout.FLOOR_DISTANCE], p[layout.SWITCH_RADIUS]
        bulk_rho = np.linspace(floor, top, 2001)
        largest = max(np.abs(kernels.bulk_scaled_forces(p, bulk_rho)[1]).max(), abs(p[layout.FLOOR_SLOPE]))
        if self.variant == "hydrostatic":
            t = np.linspace(0.0, np.sqrt(1.0 - floor), 8001)
            rho = np.concatenate(
                [1.0 - t * t, p[layout.SWITCH_DISTANCE] * (1.0 + np.array([-1e-12, 0.0, 1e-12]))]
            )
            return max(largest, np.abs(kernels.hydrostatic_states(p, rho)[2]).max())
        u = np.linspace(np.log(p[layout.SWITCH_POROSITY]), np.log(1.0 - np.pi / 6.0), 8001)[:-1]
        phi = np.exp(u)
        r_bar = R_BAR_FULL_DENSITY / np.cbrt(1.0 - phi)
        return max(largest, np.abs(kernels.master_curves(p, r_bar, phi)[1]).max())

    def hydrostatic_state(self, rho):
        """The self-consistent hydrostatic solution at ``rho`` = r / R_p0 (any finite values).

        Returns a :data:`HydrostaticState` of arrays shaped like ``rho``.
        """
        rho = np.asarray(_finite("rho", rho), dtype=np.float64)
        ratio, scaled, slope = kernels.hydrostatic_states(self.params, np.ascontiguousarray(rho.ravel()))
        with np.errstate(invalid="ignore"):
            r_bar = np.where(rho.ravel() >= 1.0, rho.ravel(), rho.ravel() / ratio)
        shape = rho.shape
        return HydrostaticState(
            ratio.reshape(shape), r_bar.reshape(shape), scaled.reshape(shape), slope.reshape(shape)
        )

    def _scaled(self, rho):
        state = self.hydrostatic_state(rho)
        return state.scaled_force, state.scaled_slope

    def equivalent_radius(self, wall_distance):
        """Equivalent radius R_eq [m] of the particle in the hydrostatic cell at ``wall_distance``."""
        return (
            self.radius
            * self.hydrostatic_state(_finite("wall_distance", wall_distance) / self.radius).radius_ratio
        )

    def local_force(self, plane_distance, equivalent_radius, radius=None):
        """One contact side under the per-particle law: (F, dF/dr, dF/dR_eq) arrays [N, N/m, N/m].

        ``plane_distance`` r [m] from the centre to the contact plane, the particle's current
        ``equivalent_radius`` R_eq [m] and initial ``radius`` R_p0 (default ``self.radius``).
        """
        flat, shape = side_arguments(plane_distance, equivalent_radius, self.radius if radius is None else radius)
        return tuple(out.reshape(shape) for out in kernels.particle_sides(self.params, *flat))

    def update_equivalent_radius(self, virial, equivalent_radius, dvirial_dreq=0.0, radius=None):
        """New R_eq [m] from the contact ``virial`` S = sum F_c r_c [N m] (engine update, vectorised).

        Solves 4 pi R_p0^3 J p(J) = S + S' (x - R_eq) for x, safeguarded (see
        :func:`dem_contact.engine.equivalent_radius_update`); ``dvirial_dreq`` = S' [N].
        """
        arrays = np.broadcast_arrays(
            _finite("virial", virial),
            _finite("equivalent_radius", equivalent_radius),
            _finite("dvirial_dreq", dvirial_dreq),
        )
        radius = self.radius if radius is None else checks.positive("radius", radius)
        virial, req, slope = (np.ascontiguousarray(a.ravel(), dtype=np.float64) for a in arrays)
        out = kernels.equivalent_radius_updates(
            self.params, np.full(virial.shape, radius), req, virial, slope
        )
        return out.reshape(arrays[0].shape)


def equivalent_radius_from_virial(virial, radius, bulk_modulus, volumetric="quadratic"):
    """Equivalent radius from known contact forces, the explicit force-control root (M-36).

    .. math:: R_{eq}^3 = \\frac{R_{p0}^3}{2}\\left[1 + \\sqrt{1 - \\frac{S}{\\pi\\kappa R_{p0}^3}}\\right],
              \\qquad S = \\sum_c F_c r_c

    for the quadratic energy (S-4); J = sqrt(1 - 2s/kappa) and exp(-s/kappa) with
    s = S/(4 pi R_p0^3) for the other two (:func:`dem_contact.bulk.volume_ratio_from_kirchhoff`).

    Parameters
    ----------
    virial : array_like
        S = sum over the particle's contacts of F_c r_c [N m] (M-35).
    radius : float
        Initial radius R_p0 [m], > 0.
    bulk_modulus : float
        kappa [Pa], > 0.
    volumetric : str
        One of :data:`dem_contact.bulk.VOLUMETRIC_FUNCTIONS`.
    """
    radius = checks.positive("radius", radius)
    kirchhoff = _finite("virial", virial) / (4.0 * np.pi * radius**3)
    return radius * np.cbrt(bulk.volume_ratio_from_kirchhoff(kirchhoff, bulk_modulus, volumetric))
