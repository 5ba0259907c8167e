# unstable_body: A finless 0.15 m body (50 kg) with its centre of pressure ahead of the c.g.:
# C_m_alpha > 0, statically unstable. k1 + k2 < 0: no oscillation at all (the (I0, K0)
# branch of Eq 15); alpha diverges.
#
# sigma = m L^2 / I = 0.28125, mu0 = rho0 S L / (2 m) = 3.25238e-05
# Coasting constants (Eqs 11-14) at gamma0 = -45.0 deg, rho0 = 1.225 kg/m^3,
# beta = 1/7000 1/m:
#   k1 = -8.29069, k2 = -19915.4, k3 = 60.1826, delta0 = -2.14646, k1 + k2 = -19923.7
#   descent critical altitude: none (k1 <= 0)
# In a coasting ascent at gamma0 = +45.0 deg: k1 = 8.29069, k2 = -19926.2, critical altitude none (k1 + k2 <= 0)
# Derivatives per radian; C_m_q and C_m_alphadot per rate group qL/V (rate_reference).
/**:
  ros__parameters:
    vehicle:
      name: "unstable_body"
      mass: 50.0
      pitch_inertia: 4.0
      reference_area: 0.0177
      reference_length: 0.15
      CL_alpha: 2.5
      CD: 0.4
      Cm_alpha: 0.5
      Cm_alphadot: 0.0
      Cm_q: -20.0
      rate_reference: "L/V"
