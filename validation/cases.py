"""The validation cases: the paper's eight hydrostatic cases and the training/held-out split.

E = 10 GPa and R_p0 = 0.5 mm throughout (docs/model.md §8.1); ν ∈ {0.3, 0.4, 0.45, 0.49} × σy ∈
{100, 200} MPa. The split keeps both members of each κ/σy pair of docs/model.md §8.2 on the same side
((0.3, 100) ≡ (0.4, 200) held out, (0.4, 100) ≡ (0.45, 200) for training), so that the held-out
errors are not those of a training curve in disguise, and each side spans all four ν and both σy.
"""

from dataclasses import dataclass

from dem_contact import bulk

YOUNGS_MODULUS = 10e9
"""E [Pa] of every case."""
RADIUS = 0.5e-3
"""Initial particle radius R_p0 [m] of every case."""
ERROR_WINDOW = (0.78, 0.98)
"""Range of ρ = w/R_p0 over which force errors are reported: that of the accuracy goal (5 % median
and 10 % maximum force error on held-out cases)."""
DENSE = 0.9
"""Relative density D above which the law must beat every baseline (the accuracy goal): the
regime where independent-contact laws fail and the R_eq-reduced law is meant to hold."""


@dataclass(frozen=True)
class Case:
    """One particle material: E, ν, σy and R_p0 (SI units)."""

    nu: float
    yield_stress: float
    E: float = YOUNGS_MODULUS
    radius: float = RADIUS

    @property
    def name(self):
        """File stem used by the FEM dataset, e.g. ``hydrostatic_nu0.30_sy100``."""
        return f"hydrostatic_nu{self.nu:.2f}_sy{self.yield_stress / 1e6:g}"

    @property
    def label(self):
        """Short human label, e.g. ``ν=0.30, σy=100``."""
        return f"ν={self.nu:.2f}, σy={self.yield_stress / 1e6:g}"

    @property
    def bulk_modulus(self):
        """κ = E / (3(1 − 2ν)) [Pa]."""
        return bulk.bulk_modulus(self.E, self.nu)

    @property
    def modulus_ratio(self):
        """E*/σy with E* = E/(1 − ν²), the contact modulus against a rigid wall."""
        return self.E / (1.0 - self.nu**2) / self.yield_stress

    @property
    def bulk_ratio(self):
        """κ/σy, the one number that sets F/(σy R_p0²)(ρ) in the model (docs/model.md §8.2)."""
        return self.bulk_modulus / self.yield_stress

    @property
    def force_scale(self):
        """σy R_p0² [N], the natural force unit."""
        return self.yield_stress * self.radius**2


HYDROSTATIC_CASES = tuple(Case(nu, sy * 1e6) for nu in (0.3, 0.4, 0.45, 0.49) for sy in (100, 200))
"""The paper's eight hydrostatic cases."""

TRAINING = tuple(c for c in HYDROSTATIC_CASES if (c.nu, c.yield_stress) in
                 {(0.3, 200e6), (0.4, 100e6), (0.45, 200e6), (0.49, 100e6)})
"""Cases the law parameters are calibrated on."""
HELD_OUT = tuple(c for c in HYDROSTATIC_CASES if c not in TRAINING)
"""Cases the errors are reported on."""

TRIAXIAL_PATHS = {"closed_die": (1.0, 0.0, 0.0), "1-0.5-0.5": (1.0, 0.5, 0.5), "1-1-0.5": (1.0, 1.0, 0.5)}
"""Triaxial wall-rate ratios of the dataset (ν = 0.3, σy = 100 MPa); closed die runs to ρ_x = 0.6."""
TRIAXIAL_CASE = Case(0.3, 100e6)


def triaxial_case_name(path):
    """File stem of the triaxial path ``path`` (a key of ``TRIAXIAL_PATHS``) in the dataset."""
    return f"triaxial_{path}_nu0.30_sy100"


NEW_TRIAXIAL_PATHS = {"plates_1-1-0": 0.78, "1-0.2-0.2": 0.65, "closed_die_then_lateral": 0.78}
"""The triaxial paths of the simple-cubic cell added for issue 21 (ν = 0.3, σy = 100 MPa, n = 16)
and the final ρ of their fastest wall: plates (walls x, y at equal rates, z never touches), a
strongly deviatoric path, and the closed die followed by its lateral walls (two stages). They are
read from the dataset only (no mode reruns them); all are held out."""


def triaxial_final_position(path):
    """ρ = w/R_p0 of the fastest wall at the end of the triaxial path ``path``: 0.6 for the closed
    die (its lateral walls hold, so it needs a longer stroke to densify), the value of
    :data:`NEW_TRIAXIAL_PATHS` for those, else 0.78."""
    return 0.6 if path == "closed_die" else NEW_TRIAXIAL_PATHS.get(path, 0.78)


def case_by_name(name):
    """The hydrostatic case whose :attr:`Case.name` is ``name``."""
    for case in HYDROSTATIC_CASES:
        if case.name == name:
            return case
    raise ValueError(f"name must be one of {[c.name for c in HYDROSTATIC_CASES]}, got {name!r}")


def mesh_shell_divisions(n):
    """Radial shell divisions m = round(2n/3) used with n inner-cube divisions (fem_reference's CLI rule)."""
    return max(1, round(2 * n / 3))
