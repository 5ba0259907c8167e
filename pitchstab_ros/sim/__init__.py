"""The simulator: the nonlinear Eqs (1)-(3) with gravity, scenarios, sensors, sample bags.

Pure core (numpy/scipy, no ROS):

- :mod:`.dynamics` — all of the following in one import: :mod:`.state` (state vector, initial
  state, kicks), :mod:`.atmospheres`, :mod:`.thrust` (thrust laws), :mod:`.equations` (the
  right-hand side of Eqs 1-3), :mod:`.trajectory` (the dense solution) and :mod:`.integrate`
  (:func:`simulate`);
- :mod:`.sensors` — per-signal sample rates and seeded Gaussian noise;
- :mod:`.scenario` — ``config/scenarios/*.yaml``: load and validate (each block read by
  :mod:`.scenario_blocks`, each key by :mod:`.scenario_keys`);
- :mod:`.timeline` — what is published in which order, and recording (``pitchstab_ros.bag``);
- :mod:`.analysis` — truth and theory facts of a flight (for ``bags/README.md``);
- :mod:`.make_bags` — ``python -m pitchstab_ros.sim.make_bags`` regenerates ``bags/``.

Shell: :mod:`.cli` (``pitchstab_sim``; :mod:`.node` is its old name), with the rclpy node in
:mod:`.publisher` (imported only when publishing, so ``--record --no-publish`` never loads
rclpy).
"""
