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

import functools
import json
from collections import namedtuple
from importlib import resources

import numpy as np

from densecontact import checks

from . import _frenning_kernels as kernels
from . import _frenning_layout as layout
from . import bulk, engine, hydrostatic
from ._arrays import finite as _finite
from ._arrays import side_arguments
from ._geometry_kernels import CORNER_COEFFICIENT, R_BAR_FULL_DENSITY
from .laws import ScaledForceLaw

VARIANTS = ("hydrostatic", "particle")

HydrostaticState = namedtuple("HydrostaticState", "radius_ratio r_bar scaled_force scaled_slope")
HydrostaticState.__doc__ = """Self-consistent hydrostatic solution at rho = r / R_p0.

radius_ratio : R_eq / R_p0; r_bar : r / R_eq; scaled_force : Phi = F / (sigma_y R_p0^2);
scaled_slope : dPhi/drho.
"""


DEFAULTS_FILE = "frenning_defaults.json"
"""The calibrated parameters of the default law, in ``dem_contact/data/`` (written by
``python -m validation.default_law --write`` from the committed FEM dataset)."""

STATE_PARAMETERS = ("hardness", "softening", "exponent", "beta", "onset_density")
"""The parameters of the state-dependent pressure (P-1) that the defaults file holds."""


@functools.lru_cache(maxsize=1)
def calibrated_parameters():
    """The shipped calibration of the state-dependent pressure (P-1): a dict of its parameters.

    Read from :data:`DEFAULTS_FILE`; the file also records the training cases, the fit's error and
    the command that wrote it (``python -m validation.default_law``, which refits the committed FEM
    dataset; ``tests/test_validation_default_law.py`` checks that the refit gives these values).
    """
    text = resources.files(__package__).joinpath("data", DEFAULTS_FILE).read_text()
    record = json.loads(text)
    missing = [name for name in STATE_PARAMETERS if name not in record.get("parameters", {})]
    if missing:
        raise ValueError(f"{DEFAULTS_FILE} lacks the parameters {missing}")
    return {name: float(record["parameters"][name]) for name in STATE_PARAMETERS}


class FrenningLaw(ScaledForceLaw):
    """Frenning's R_eq-reduced contact law for elastoplastic spheres at high relative density.

    The numpy methods (``force``, ``stiffness``, ``wall_force``, ``wall_stiffness``,
    ``equivalent_radius``) return the hydrostatic solution for either variant; ``local_force`` and
    ``update_equivalent_radius`` expose the per-particle kernels.

    Master curve (docs/model.md §6): F_bar = max(p A_bar, G), the mean contact pressure p on the
    volume-conserving contact area A_bar (M-10, M-16) or the confinement branch G.

    ``pressure="state"`` (default): the state-dependent pressure (P-1), calibrated on the committed
    FEM dataset (:func:`calibrated_parameters`): p = min(p_c(x), p_s(a_bar)), the elastic-plastic
    onset of a small contact (x = (E*/sigma_y) a_bar) against the softened hardness of a flattened
    one, p_s = h [1 - exp(-k a_bar^-m)], and G = beta (8/3) r_bar^2 ln[(1 - D_0)/(1 - D)] for
    D > D_0. It meets the held-out accuracy goal on the FEM dataset (validation/REPORT.md §1).
    ``pressure="hardness", alpha=3.0, beta=1.0``: the paper's Model A+G (M-23, M-29), p = alpha
    sigma_y and G = beta (8/3) r_bar^2 ln(1/(1 - D)) after impingement; ``hardening=False`` gives
    Model A. ``pressure="cavity"``: an elastic-plastic transition saturating at alpha
    (:func:`dem_contact.hydrostatic.contact_pressure`). Elastic volume change through R_eq (S-5,
    M-31) with the volumetric energy ``volumetric`` (:mod:`dem_contact.bulk`); fully dense bulk
    branch (M-33) past the switch porosity.

    Parameters
    ----------
    E, nu, yield_stress : float
        The particle material: Young's modulus [Pa] > 0, Poisson's ratio in (-1, 0.5) and the
        von Mises yield stress sigma_y [Pa] > 0 (no hardening).
    radius : float
        Initial particle radius R_p0 [m], > 0, used by the numpy methods (the engine kernels take
        each particle's radius).
    alpha : float, optional
        p / sigma_y of the ``"hardness"`` pressure, its cap for ``"cavity"`` (> 0), default 3
        (M-23). Not used by ``"state"`` (an error if given).
    beta : float, optional
        Confinement factor (>= 0): default 1 (M-29) for ``"hardness"``/``"cavity"``, calibrated for
        ``"state"``.
    hardening : bool
        With the confinement branch (True, default) or without (Model A: beta = 0).
    volumetric : str
        ``"quadratic"`` (S-4, default), ``"simo_hughes"`` or ``"logarithmic"``.
    pressure : str
        ``"state"`` (default), ``"hardness"`` or ``"cavity"``.
    hardness, softening, exponent : float, optional
        h > 0, k > 0, m > 0 of the softened hardness (``"state"`` only; default calibrated).
    onset_density : float, optional
        D_0 in [pi/6, 1) where the confinement branch starts (P-1). Default: calibrated for
        ``"state"``; at impingement, continuous through the offset of (M-29), for the others.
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
        alpha=None,
        beta=None,
        hardening=True,
        *,
        volumetric="quadratic",
        pressure="state",
        hardness=None,
        softening=None,
        exponent=None,
        onset_density=None,
        variant="hydrostatic",
        full_density_porosity=1e-6,
    ):
        self.E = checks.positive("E", E)
        self.nu = checks.in_range("nu", nu, -1.0, 0.5)
        self.yield_stress = checks.positive("yield_stress", yield_stress)
        self.radius = checks.positive("radius", radius)
        self.pressure = checks.choice("pressure", pressure, layout.PRESSURE_MODELS)
        given = {"hardness": hardness, "softening": softening, "exponent": exponent}
        if self.pressure == "state":
            if alpha is not None:
                raise ValueError("alpha applies to pressure='hardness' or 'cavity'; the default pressure "
                                 "'state' has hardness, softening and exponent (pass pressure='hardness', "
                                 "alpha=3.0, beta=1.0 for the paper's Model A+G)")
            chosen = {**given, "beta": beta, "onset_density": onset_density}
            if any(value is None for value in chosen.values()):
                chosen = {name: calibrated_parameters()[name] if value is None else value
                          for name, value in chosen.items()}
            hardness, softening, exponent = chosen["hardness"], chosen["softening"], chosen["exponent"]
            beta, onset_density = chosen["beta"], chosen["onset_density"]
            self.hardness = checks.positive("hardness", hardness)
            self.softening = checks.positive("softening", softening)
            self.exponent = checks.positive("exponent", exponent)
        else:
            unused = [name for name, value in given.items() if value is not None]
            if unused:
                raise ValueError(f"{', '.join(unused)} apply to pressure='state' only, got pressure={pressure!r}")
            self.hardness = self.softening = self.exponent = None
            alpha = checks.positive("alpha", 3.0 if alpha is None else alpha)
            beta = 1.0 if beta is None else beta
        self.alpha = alpha
        self.beta = checks.non_negative("beta", beta)
        self.onset_density = (None if onset_density is None else checks.in_range(
            "onset_density", onset_density, np.pi / 6.0, 1.0, low_open=False))
        if not isinstance(hardening, (bool, np.bool_)):
            raise ValueError(f"hardening must be True or False, got {hardening!r}")
        self.hardening = bool(hardening)
        self.volumetric = checks.choice("volumetric", volumetric, bulk.VOLUMETRIC_FUNCTIONS)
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

    @property
    def arguments(self):
        """The constructor arguments that rebuild this law: ``FrenningLaw(**law.arguments)``."""
        state = {"hardness": self.hardness, "softening": self.softening, "exponent": self.exponent}
        return {"E": self.E, "nu": self.nu, "yield_stress": self.yield_stress, "radius": self.radius,
                "alpha": self.alpha, "beta": self.beta, "hardening": self.hardening, "volumetric": self.volumetric,
                "pressure": self.pressure, "onset_density": self.onset_density, "variant": self.variant,
                "full_density_porosity": self.full_density_porosity,
                **(state if self.pressure == "state" else {})}

    @property
    def pressure_options(self):
        """The keywords of :func:`dem_contact.hydrostatic.scaled_force` that give this law's master curve."""
        options = {"alpha": self.alpha, "beta": self.beta, "hardening": self.hardening,
                   "pressure": self.pressure, "modulus_ratio": self.params[layout.MODULUS_RATIO],
                   "onset_density": self.onset_density}
        if self.pressure == "state":
            options.update(hardness=self.hardness, softening=self.softening, exponent=self.exponent)
        return options

    def _build_params(self):
        params = np.zeros(layout.N_PARAMS)
        sigma, epsilon = self.yield_stress, self.full_density_porosity
        modulus_ratio = self.E / (1.0 - self.nu**2) / sigma
        beta = self.beta if self.hardening else 0.0
        params[layout.YIELD_STRESS], params[layout.BULK_RATIO] = sigma, self.bulk_modulus / sigma
        params[layout.ALPHA], params[layout.BETA] = (0.0 if self.alpha is None else self.alpha), beta
        params[layout.VOLUMETRIC] = bulk.volumetric_id(self.volumetric)
        params[layout.PRESSURE_MODEL] = layout.PRESSURE_MODELS.index(self.pressure)
        params[layout.MODULUS_RATIO] = modulus_ratio
        state = {}
        if self.pressure == "state":
            state = {"hardness": self.hardness, "softening": self.softening, "exponent": self.exponent}
            params[layout.HARDNESS], params[layout.SOFTENING] = self.hardness, self.softening
            params[layout.EXPONENT] = self.exponent
        params[layout.HARDENING_OFFSET] = hydrostatic.hardening_offset(
            self.alpha, beta, self.pressure, modulus_ratio, **state, onset_density=self.onset_density
        )
        if self.onset_density is None:
            params[layout.ONSET_POROSITY], params[layout.LOG_REFERENCE] = CORNER_COEFFICIENT, 0.0
        else:
            params[layout.ONSET_POROSITY] = 1.0 - self.onset_density
            params[layout.LOG_REFERENCE] = np.log1p(-self.onset_density)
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
