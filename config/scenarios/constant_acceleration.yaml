# constant_acceleration: level flight at constant acceleration, thrust from Eq 8.
#
# What it shows: a slender cone at 10 km accelerating at 20 m/s^2 from 300 m/s to 1100 m/s in
# 40 s. The thrust follows Eq 8 with the local density, T = m A + drag, so V = V0 + A t.
# A 0.03 rad initial disturbance and a pitch kick at t = 20 s both damp out, faster as the
# speed grows: the envelope follows Eq 29, |alpha|/alpha0 = u^-1 exp(-(u^2 - 1) b0/4) with
# u = V/V0 (exactly the Coulomb solution, Eq 23, for the first 20 s).
#
# Gravity is off (g = 0): level flight needs a lift equal to the weight, which a model
# trimmed at alpha = 0 cannot give; the paper's Eqs 19-31 neglect gravity too.
name: constant_acceleration
description: >-
  Slender cone accelerating at 20 m/s^2 in level flight at 10 km (Eq 8 thrust, g = 0): the
  pitch oscillation damps faster and faster (Eqs 23, 29).
vehicle: slender_reentry
initial:
  V0: 300.0
  altitude0: 10000.0
  gamma0_deg: 0.0
  alpha0: 0.03
  alpha_dot0: 0.0
atmosphere:
  model: exponential
  rho0: 1.225
  scale_height: 7000.0
thrust:
  law: constant_acceleration
  A: 20.0
  gravity_compensation: false
gravity: false
disturbances:
  kicks:
    - {time: 20.0, delta_q: 0.3}
duration: 40.0
seed: 5
sensors:
  velocity: {rate_hz: 50.0, noise_std: 0.5}
  altitude: {rate_hz: 50.0, noise_std: 3.0}
  density: {rate_hz: 50.0, noise_relative: 0.005}
  thrust: {rate_hz: 50.0, noise_relative: 0.005}
  truth_alpha: {rate_hz: 100.0}
