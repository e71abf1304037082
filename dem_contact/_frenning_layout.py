"""Layout of the float64 ``params`` array of the Frenning laws (ids ``FRENNING_*`` of the engine).

Pressures and scaled forces are stored in units of the yield stress, so that one array (and one
table) serves every particle size of a material. Slots:

==  =====================  ==============================================================
 0  ``YIELD_STRESS``       sigma_y [Pa]
 1  ``BULK_RATIO``         kappa / sigma_y
 2  ``ALPHA``              hardness ratio alpha = p / sigma_y of Model A (M-23); unused by ``state``
 3  ``BETA``               confinement factor beta of (M-29) and (P-1); 0 = no confinement branch
 4  ``VOLUMETRIC``         volumetric energy id (0 quadratic, 1 simo_hughes, 2 logarithmic)
 5  ``PRESSURE_MODEL``     contact-pressure model id (0 hardness, 1 cavity, 2 state)
 6  ``MODULUS_RATIO``      E* / sigma_y with E* = E / (1 - nu^2) (cavity and state models)
 7  ``HARDENING_OFFSET``   shift g of the confinement branch, in F_bar / sigma_y (0 when it starts continuously)
 8  ``SWITCH_POROSITY``    epsilon: porosity 1 - D at which the bulk branch takes over
 9  ``SWITCH_RADIUS``      r_bar_sw = r_bar at porosity epsilon
10  ``SWITCH_FORCE``       f(r_bar_sw) / sigma_y, the master curve at the switch
11  ``SWITCH_DISTANCE``    rho_sw: wall distance / R_p0 below which the hydrostatic solution is fully dense
12  ``FLOOR_DISTANCE``     rho_floor = r_bar_sw J_floor^(1/3): below it the force continues linearly
13  ``FLOOR_FORCE``        Phi(rho_floor) = F / (sigma_y R_p0^2) there
14  ``FLOOR_SLOPE``        dPhi/drho there (< 0)
15  ``SWITCH_SLOPE``       df/dr_bar at r_bar_sw (< 0); the per-particle law continues f linearly below it
16  ``HARDNESS``           h of the softened hardness p_s = h [1 - exp(-k a_bar^-m)] (state model, P-1)
17  ``SOFTENING``          k of p_s (state model)
18  ``EXPONENT``           m of p_s (state model)
19  ``ONSET_POROSITY``     phi_on: the confinement branch acts where the porosity phi < phi_on
20  ``LOG_REFERENCE``      ln phi_ref of the confinement branch beta (8/3) r_bar^2 ln(phi_ref / phi) - g
==  =====================  ==============================================================

The confinement branch covers both laws: Model A+G (M-29) has phi_on = c (the porosity at
impingement), phi_ref = 1 and the offset g of :func:`dem_contact.hydrostatic.hardening_offset`; the
state-dependent pressure (P-1) has phi_on = phi_ref = 1 - D_0 and g = 0, so that it starts at zero
at the onset density D_0.
"""

YIELD_STRESS = 0
BULK_RATIO = 1
ALPHA = 2
BETA = 3
VOLUMETRIC = 4
PRESSURE_MODEL = 5
MODULUS_RATIO = 6
HARDENING_OFFSET = 7
SWITCH_POROSITY = 8
SWITCH_RADIUS = 9
SWITCH_FORCE = 10
SWITCH_DISTANCE = 11
FLOOR_DISTANCE = 12
FLOOR_FORCE = 13
FLOOR_SLOPE = 14
SWITCH_SLOPE = 15
HARDNESS = 16
SOFTENING = 17
EXPONENT = 18
ONSET_POROSITY = 19
LOG_REFERENCE = 20
N_PARAMS = 21

CONSTANT, CAVITY, STATE = 0, 1, 2
PRESSURE_MODELS = ("hardness", "cavity", "state")

FLOOR_VOLUME_RATIO = 0.5
"""J_floor: the bulk branch is exact down to J = V/V0 = 1/2 and continues linearly below.

At J = 1/2 the quadratic energy's Kirchhoff pressure kappa J (1 - J) peaks (no larger contact
virial can be carried), and the quadratic force 4 r^2 kappa (1 - J) would stop growing with overlap
at J = 2/5; a linear continuation keeps the force finite and strictly monotone for any overlap.
"""
