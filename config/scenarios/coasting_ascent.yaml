# coasting_ascent: a finned missile coasting up through its ascent critical altitude.
#
# What it shows: after burnout at 15 km (1700 m/s, 80 deg climb) the pitch oscillation slows
# as the air thins; above the critical altitude of Eq 17 (about 42.9 km for gamma0 = 80 deg,
# exponential atmosphere rho0 = 1.225 kg/m^3, 1/beta = 7000 m) alpha stops oscillating and
# grows slowly (the body keeps its attitude while the path bends: tumbling, not an
# exponential divergence).
#
# The initial alpha and alpha_dot put the oscillation on the Y0 branch (the solution of Eq 10
# that tends to Allen's E*Y0(z) high up, docs/equations.md section 4), whose last zero is
# Eq 17's altitude. They come from
#   pitchstab_ros.sim.analysis.y0_branch_initial_state(vehicle, 1.225, 1/7000,
#       radians(80), 15000.0, 1700.0, amplitude=0.1)
# (recompute them if the vehicle file changes; test_sim_scenario checks they match). Allen's
# E*Y0 evaluated at 15 km would not do: it solves Eq 10 only when k3 = k1^2 (here k3 - k1^2 =
# -61), and its J0 admixture puts the last zero 1.55 km high. Any other phase moves the last
# zero of alpha somewhere between the second Y0 zero (about 21 km below the critical altitude) and
# shortly above it (Sturm separation, docs/equations.md section 5), so "where alpha stops
# oscillating" is only as sharp as the phase allows.
#
# Gravity is on: the path bends by about 2 deg over the flight; gravity (+0.25 km) and the
# nonlinear terms at |alpha| ~ 0.1 rad (-0.37 km) move the last zero slightly from Eq 17.
name: coasting_ascent
description: >-
  Finned missile coasting from 15 km at 1700 m/s, climbing at 80 deg, through its ascent
  critical altitude (about 43 km): alpha stops oscillating above it.
vehicle: finned_missile
initial:
  V0: 1700.0
  altitude0: 15000.0
  gamma0_deg: 80.0
  alpha0: -0.0754095859949138
  alpha_dot0: -0.05130702423721991
atmosphere:
  model: exponential
  rho0: 1.225
  scale_height: 7000.0
thrust:
  law: zero
gravity: true
duration: 45.0
seed: 11
sensors:
  velocity: {rate_hz: 50.0, noise_std: 0.5}
  altitude: {rate_hz: 50.0, noise_std: 3.0}
  density: {rate_hz: 50.0, noise_relative: 0.005}
  thrust: {rate_hz: 50.0}
  truth_alpha: {rate_hz: 100.0}
