# slender_reentry: A slender 10-degree-class re-entry cone (1000 kg, 0.7 m base, 3 m long), low drag and
# strong pitch damping: k1 < 0 in descent, so the envelope shrinks all the way down
# (no critical altitude).
#
# sigma = m L^2 / I = 1.3764, mu0 = rho0 S L / (2 m) = 0.000165069
# Coasting constants (Eqs 11-14) at gamma0 = -60.0 deg, rho0 = 1.225 kg/m^3,
# beta = 1/7000 1/m:
#   k1 = -14.9282, k2 = 18179.9, k3 = 79.2816, delta0 = -1.90605, k1 + k2 = 18165
#   descent critical altitude: none (k1 <= 0)
# In a coasting ascent at gamma0 = +60.0 deg: k1 = 14.9282, k2 = 18172.3, critical altitude 79939 m
# Derivatives per radian; C_m_q and C_m_alphadot per rate group qL/V (rate_reference).
/**:
  ros__parameters:
    vehicle:
      name: "slender_reentry"
      mass: 1000.0
      pitch_inertia: 356.0
      reference_area: 0.385
      reference_length: 0.7
      CL_alpha: 2.0
      CD: 0.1
      Cm_alpha: -0.6
      Cm_alphadot: -2.0
      Cm_q: -8.0
      rate_reference: "L/V"
