# reentry_probe: a blunt high-drag probe entering the atmosphere (the default demo).
#
# What it shows: entry at 120 km, 6500 m/s, 20 deg down, with a 0.1 rad (5.7 deg) attitude
# error. The pitch envelope shrinks through the upper atmosphere (c grows fast), reaches its
# minimum at the envelope-growth altitude of the Sonin-Polya criterion
# (docs/equations.md section 5: y* = ln(X*)/beta, 27.6 km for gamma0 = -20 deg and about 26 km
# for the -23 deg the path has steepened to by then: the probe's C_D exceeds
# C_L_alpha - sigma (C_m_alphadot + C_m_q), so
# k1 > 0 in descent) and then grows as the probe keeps descending and decelerating, until
# gravity takes over near 18 km (the speed falls towards the terminal speed, the path
# steepens towards vertical and the coasting theory no longer holds).
#
# With the vehicle file as shipped the growth is modest (about +13 % from 26 km to 18 km):
# the speed ratio at y* is fixed by the shape, ln(V*/V_E) = C_D / (2 (C_L_alpha - C_D -
# sigma (C_m_alphadot + C_m_q))), and the probe is near its terminal speed about one scale
# height below y*. bags/README.md has the numbers measured on the flight.
#
# 100 s of flight, ending near 11 km. The time to the critical altitude at the sink rate
# falls below 30 s (the default warn_time_s) about 10 s after the start.
name: reentry_probe
description: >-
  High-drag entry probe from 120 km at 6500 m/s, 20 deg down: the pitch envelope shrinks,
  turns near 26 km (the envelope-growth altitude) and grows below it.
vehicle: reentry_probe
initial:
  V0: 6500.0
  altitude0: 120000.0
  gamma0_deg: -20.0
  alpha0: 0.1
  q0: 0.0
atmosphere:
  model: exponential
  rho0: 1.225
  scale_height: 7000.0
thrust:
  law: zero
gravity: true
duration: 100.0
seed: 7
sensors:
  velocity: {rate_hz: 50.0, noise_std: 0.5}
  altitude: {rate_hz: 50.0, noise_std: 3.0}
  density: {rate_hz: 50.0, noise_relative: 0.005}
  thrust: {rate_hz: 50.0}
  truth_alpha: {rate_hz: 100.0}
