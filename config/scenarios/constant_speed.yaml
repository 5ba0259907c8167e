# constant_speed: level flight at constant speed, thrust = drag (Eq 8 with A = 0).
#
# What it shows: a slender cone cruising at 600 m/s at 15 km. The pitch oscillation from a
# 0.03 rad disturbance decays as e^(-b1 t / 2) (Eq 30) with a damping ratio of about 0.04:
# damped, but lightly ("marginal" below 0.05). A pitch kick at t = 15 s shows the same decay
# again.
#
# Gravity is off (g = 0), as for constant_acceleration: level flight needs a lift equal to
# the weight, which a model trimmed at alpha = 0 cannot give; Eqs 30-31 neglect gravity too.
name: constant_speed
description: >-
  Slender cone cruising at 600 m/s at 15 km (thrust = drag, g = 0): the pitch oscillation
  decays as exp(-b1 t/2) (Eq 30), lightly damped.
vehicle: slender_reentry
initial:
  V0: 600.0
  altitude0: 15000.0
  gamma0_deg: 0.0
  alpha0: 0.03
  alpha_dot0: 0.0
atmosphere:
  model: exponential
  rho0: 1.225
  scale_height: 7000.0
thrust:
  law: constant_acceleration
  A: 0.0
gravity: false
disturbances:
  kicks:
    - {time: 15.0, delta_q: 0.1}
duration: 30.0
seed: 9
sensors:
  velocity: {rate_hz: 50.0, noise_std: 0.5}
  altitude: {rate_hz: 50.0, noise_std: 3.0}
  density: {rate_hz: 50.0, noise_relative: 0.005}
  thrust: {rate_hz: 50.0, noise_relative: 0.005}
  truth_alpha: {rate_hz: 100.0}
