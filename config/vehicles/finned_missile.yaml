# finned_missile: A large finned rocket after burnout (V-2 class: 4000 kg, 1.65 m diameter, 14 m long),
# with a small static margin (about 0.015 calibre: C_m_alpha = -0.05 per rad on the
# diameter). Reference length = diameter, reference area = base area. A stiffer (more
# stable) missile has a larger k2 and an ascent critical altitude of 60-90 km; this one
# is chosen to lose its pitch oscillation within the simulated climb.
#
# sigma = m L^2 / I = 0.167538, mu0 = rho0 S L / (2 m) = 0.000540684
# Coasting constants (Eqs 11-14) at gamma0 = +60.0 deg, rho0 = 1.225 kg/m^3,
# beta = 1/7000 1/m:
#   k1 = 15.7789, k2 = 100.745, k3 = 169.989, delta0 = 2.64867, k1 + k2 = 116.524
#   ascent critical altitude (Eq 17): exact 44586 m, paper (factor 5) 44573 m
# In a coasting descent at gamma0 = -60.0 deg: k1 = -15.7789, k2 = 116.637, critical altitude none
# Derivatives per radian; C_m_q and C_m_alphadot per rate group qL/V (rate_reference).
/**:
  ros__parameters:
    vehicle:
      name: "finned_missile"
      mass: 4000.0
      pitch_inertia: 65000.0
      reference_area: 2.14
      reference_length: 1.65
      CL_alpha: 3.0
      CD: 0.3
      Cm_alpha: -0.05
      Cm_alphadot: -5.0
      Cm_q: -50.0
      rate_reference: "L/V"
