# slender_reentry: a slender, well-damped re-entry cone that stays damped all the way down.
#
# What it shows: entry at 85 km, 6000 m/s, 60 deg down, alpha0 = 0.05 rad. Low drag and
# strong pitch damping make k1 < 0 in descent: the envelope shrinks monotonically and there
# is no critical altitude (docs/equations.md section 5). The pitch frequency rises from about
# 0.5 Hz to about 6 Hz as the cone descends.
#
# The atmosphere is the U.S. Standard Atmosphere 1976 (not exponential), so a monitor that
# fits an exponential model to the measured density is exercised on real-shaped data.
# The flight stops at 12 km (before the pitch frequency outruns the 200 Hz truth sampling).
name: slender_reentry
description: >-
  Slender cone from 85 km at 6000 m/s, 60 deg down, standard atmosphere: the pitch envelope
  shrinks all the way down (k1 < 0, no critical altitude).
vehicle: slender_reentry
initial:
  V0: 6000.0
  altitude0: 85000.0
  gamma0_deg: -60.0
  alpha0: 0.05
atmosphere:
  model: standard
thrust:
  law: zero
gravity: true
duration: 30.0
stop:
  altitude: 12000.0
seed: 3
sensors:
  velocity: {rate_hz: 50.0, noise_std: 0.5}
  altitude: {rate_hz: 50.0, noise_std: 3.0}
  density: {rate_hz: 50.0, noise_relative: 0.005}
  thrust: {rate_hz: 50.0}
  truth_alpha: {rate_hz: 200.0}
