# reentry_probe: A blunt high-drag entry probe (300 kg, 1.0 m diameter capsule), dynamically
# unstable in pitch as blunt capsules often are (C_m_q > 0): C_D > C_L_alpha -
# sigma*(C_m_alphadot + C_m_q), so k1 > 0 in descent and the pitch envelope grows below the
# critical altitude, and keeps growing as the probe slows down.
#
# sigma = m L^2 / I = 8.33333, mu0 = rho0 S L / (2 m) = 0.00160271
# Coasting constants (Eqs 11-14) at gamma0 = -45.0 deg, rho0 = 1.225 kg/m^3,
# beta = 1/7000 1/m:
#   k1 = 12.825, k2 = 130894, k3 = -203.062, delta0 = -15.866, k1 + k2 = 130907
#   descent critical altitude: exact (Sonin root X*) 27564 m, Eq 18 27564 m, Allen ln(4 k1) 27564 m
# In a coasting ascent at gamma0 = +45.0 deg: k1 = -12.825, k2 = 130882, critical altitude 93753 m
# Derivatives per radian; C_m_q and C_m_alphadot per rate group qL/V (rate_reference).
/**:
  ros__parameters:
    vehicle:
      name: "reentry_probe"
      mass: 300.0
      pitch_inertia: 36.0
      reference_area: 0.785
      reference_length: 1.0
      CL_alpha: 0.4
      CD: 1.6
      Cm_alpha: -0.1
      Cm_alphadot: 0.0
      Cm_q: 0.05
      rate_reference: "L/V"
