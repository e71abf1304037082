"""Layout of the float64 ``params`` array of the particle-state law (engine id ``PARTICLE_STATE``).

Pressures and stresses are in units of the yield stress. Slots:

==  =====================  ==============================================================
 0  ``YIELD_STRESS``       sigma_y [Pa]
 1  ``BULK_RATIO``         kappa / sigma_y
 2  ``VOLUMETRIC``         volumetric energy id (0 quadratic, 1 simo_hughes, 2 logarithmic)
 3  ``MODULUS_RATIO``      E* / sigma_y, E* = E / (1 - nu^2)
 4  ``HARDNESS``           h of the softened hardness p_s = h [1 - exp(-k a_bar^-m)] (P-1)
 5  ``SOFTENING``          k of p_s
 6  ``EXPONENT``           m of p_s
 7  ``BETA``               beta: the porous cell's flow stress Y = beta sigma_y (M-27, M-49)
 8  ``LOG_REFERENCE``      ln phi_0 = ln(1 - D_0): the cell's reference porosity (P-1, M-49)
 9  ``BULGE_PRESSURE``     c_b: mean pressure / sigma_y of a contact made by bulging (M-51)
10  ``SHARE_ONSET``        sigma_c: indentation share below which a contact counts as bulging (M-50)
11  ``SWITCH_POROSITY``    epsilon: cell porosity at which the fully dense branch takes over (M-52)
12  ``N_SHARE``            number of nodes of each stage-2 reference curve in ``table``
13  ``FREE_FABRIC``        lambda_c: contact-fabric eigenvalue below which a direction counts as free (M-54)
14  ``FREE_RAMP``          a_0: contact size a_bar at which a contact fully constrains its direction (M-54)
==  =====================  ==============================================================

``table`` holds the two reference curves of the simple-cubic cell with the clipped-sphere
geometry after impingement (:func:`dem_contact.particle_state.hydrostatic_reference`): the facet
coverage chi_h = A_bar / (4 r_bar^2) and the indentation share s_hyd = (1 - r_bar)/(R_bar - r_bar)
at ``N_SHARE`` nodes of v = sqrt(1 - (phi / c)^(1/3)) uniform on [0, 1]; layout [chi_h | s_hyd].
"""

YIELD_STRESS = 0
BULK_RATIO = 1
VOLUMETRIC = 2
MODULUS_RATIO = 3
HARDNESS = 4
SOFTENING = 5
EXPONENT = 6
BETA = 7
LOG_REFERENCE = 8
BULGE_PRESSURE = 9
SHARE_ONSET = 10
SWITCH_POROSITY = 11
N_SHARE = 12
FREE_FABRIC = 13
FREE_RAMP = 14
N_PARAMS = 15
