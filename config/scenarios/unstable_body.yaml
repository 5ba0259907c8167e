# unstable_body: a statically unstable body (C_m_alpha > 0) falling through the upper air.
#
# What it shows: from 70 km at 2000 m/s, 60 deg down, a 0.001 rad disturbance grows without
# any oscillation (c < 0: k1 + k2 < 0, the (I0, K0) branch of Eq 15) until alpha reaches
# 0.5 rad after about 11 s, where the flight stops (stop.max_alpha: constant derivatives
# mean nothing at larger angles). The first part of the growth is the path bending under
# gravity (the body cannot follow it); the exponential divergence takes over below 60 km.
name: unstable_body
description: >-
  Statically unstable body (C_m_alpha > 0) from 70 km at 2000 m/s, 60 deg down: alpha
  diverges without oscillating; the flight stops at alpha = 0.5 rad (about 11 s).
vehicle: unstable_body
initial:
  V0: 2000.0
  altitude0: 70000.0
  gamma0_deg: -60.0
  alpha0: 0.001
atmosphere:
  model: exponential
  rho0: 1.225
  scale_height: 7000.0
thrust:
  law: zero
gravity: true
duration: 30.0
stop:
  max_alpha: 0.5
seed: 13
sensors:
  velocity: {rate_hz: 50.0, noise_std: 0.5}
  altitude: {rate_hz: 50.0, noise_std: 3.0}
  density: {rate_hz: 50.0, noise_relative: 0.005}
  thrust: {rate_hz: 50.0}
  truth_alpha: {rate_hz: 100.0}
