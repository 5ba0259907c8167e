# Node defaults of pitchstab_monitor: every parameter of pitchstab_ros.monitor.PARAMETERS.
# Generated from that table: python -m pitchstab_ros.ros.params > config/pitchstab.yaml
#
#   pitchstab_monitor --ros-args --params-file config/pitchstab.yaml \
#       --params-file config/vehicles/reentry_probe.yaml [-p use_sim_time:=true]
#
# "/**" applies to the node whatever its name or namespace (-r __node:=... -r __ns:=...).
# Later files win. The vehicle is not set here (its keys are shown commented out): load a vehicle
# file (config/vehicles/*.yaml) after this one; the first file that describes a vehicle must give
# all its keys, later files may change single ones. Without one the node runs on the table's
# default vehicle (the finned missile) and says so. Doubles are written with a decimal point
# (ROS 2 parameters are typed: 7 is an integer, refused for a double). inputs.<name>.type is
# read-only (it fixes the subscription at start-up); everything else can be changed at run time with
# `ros2 param set` and is validated as a whole (a rejected value keeps the old one).
# Input QoS (best effort, keep last 10) can be overridden here too, e.g.
#   qos_overrides:
#     /velocity:
#       subscription:
#         reliability: reliable
/**:
  ros__parameters:
    # vehicle:
    #   # vehicle name (for reports and the status text)
    #   name: "finned_missile"
    #   # mass m, kg (> 0)
    #   mass: 4000.0
    #   # pitch moment of inertia I about the c.g., kg m^2 (> 0)
    #   pitch_inertia: 65000.0
    #   # aerodynamic reference area S, m^2 (> 0)
    #   reference_area: 2.14
    #   # reference length L of the rate groups qL/V, m (> 0)
    #   reference_length: 1.65
    #   # lift-curve slope C_L_alpha, 1/rad
    #   CL_alpha: 3.0
    #   # drag coefficient C_D (>= 0)
    #   CD: 0.3
    #   # static pitch-moment derivative C_m_alpha, 1/rad (< 0 statically stable)
    #   Cm_alpha: -0.05
    #   # C_m_alphadot per rate group (see vehicle.rate_reference), 1/rad
    #   Cm_alphadot: -5.0
    #   # pitch damping C_m_q per rate group (see vehicle.rate_reference), 1/rad
    #   Cm_q: -50.0
    #   # rate group of Cm_q and Cm_alphadot: 'L/V' (this package) or 'c/2V' (JSBSim, DATCOM; halved
    #   # on load, L = c)
    #   rate_reference: "L/V"
    #   tolerance:
    #     # relative 1-sigma uncertainty of vehicle.CL_alpha (0.1 = 10 %; >= 0): the 5-95 % band of
    #     # the critical altitude flies the vehicle with each coefficient times (1 + tolerance z), z
    #     # standard normal; 0 for every coefficient: no band
    #     CL_alpha: 0.0
    #     # relative 1-sigma uncertainty of vehicle.CD (0.1 = 10 %; >= 0): the 5-95 % band of the
    #     # critical altitude flies the vehicle with each coefficient times (1 + tolerance z), z
    #     # standard normal; 0 for every coefficient: no band
    #     CD: 0.0
    #     # relative 1-sigma uncertainty of vehicle.Cm_alpha (0.1 = 10 %; >= 0): the 5-95 % band of
    #     # the critical altitude flies the vehicle with each coefficient times (1 + tolerance z), z
    #     # standard normal; 0 for every coefficient: no band
    #     Cm_alpha: 0.0
    #     # relative 1-sigma uncertainty of vehicle.Cm_alphadot (0.1 = 10 %; >= 0): the 5-95 % band of
    #     # the critical altitude flies the vehicle with each coefficient times (1 + tolerance z), z
    #     # standard normal; 0 for every coefficient: no band
    #     Cm_alphadot: 0.0
    #     # relative 1-sigma uncertainty of vehicle.Cm_q (0.1 = 10 %; >= 0): the 5-95 % band of the
    #     # critical altitude flies the vehicle with each coefficient times (1 + tolerance z), z
    #     # standard normal; 0 for every coefficient: no band
    #     Cm_q: 0.0
    #     # the deviations of Cm_q and Cm_alphadot share one draw (each with its own tolerance): true
    #     # when the damping is known as the sum Cm_q + Cm_alphadot (ballistic range, free flight),
    #     # false: independent
    #     correlated_damping: false
    flight:
      # steady flight-path angle gamma0, rad, positive up: 'auto' (from climb rate = V sin gamma0)
      # or a fixed value in [-pi/2, pi/2]
      flight_path_angle: "auto"
      # time constant of the low-pass on the estimated sin(gamma0) (auto only; 0 = none), s: a
      # straight path has a constant gamma0, and the climb-rate noise would enter every k
      gamma_filter_s: 1.0
    atmosphere:
      # where rho comes from: 'density' (input), 'pressure_temperature' (rho = p/(R T)), 'standard'
      # (standard atmosphere at the measured altitude)
      source: "density"
      # density scale height 1/beta, m: 'auto' (fitted to the density seen; 7000 m when the fit is
      # degenerate) or a fixed value
      scale_height: "auto"
      # altitude window of the (rho0, beta) fit of the exponential atmosphere, m
      fit_window_m: 5000.0
    forecast:
      # forecast horizon of the |alpha| envelope, s (> 0)
      horizon_s: 10.0
      # points of the predicted envelope over the horizon
      points: 200
      # forecast ticks per second of sim time (tick k at t = k / rate_hz), Hz (> 0)
      rate_hz: 10.0
    warnings:
      # WARN when a critical altitude is reached within this time at the present climb or sink rate,
      # s
      warn_time_s: 30.0
      # WARN when the effective damping ratio r/sqrt(c) is below this
      warn_damping_ratio: 0.02
      # the status text says 'marginal' below this effective damping ratio (>= warn_damping_ratio)
      marginal_damping_ratio: 0.05
      # WARN when the predicted envelope at the horizon exceeds this ratio to now (>= 1)
      warn_ratio: 2.0
      # ERROR when the predicted envelope at the horizon exceeds this ratio to now (>= warn_ratio)
      error_ratio: 5.0
      # the envelope-growth condition (c_dot + 2bc < 0) must hold this long before ERROR, and be
      # clear this long before it is released, s
      debounce_s: 0.5
      # a level comes down only after its cause has been clear, by a margin (ratios /
      # regime.hysteresis, damping + (hysteresis - 1) * warn_damping_ratio), for this long; a raise
      # is immediate; 0: no hysteresis, s
      hold_s: 2.0
    inputs:
      # a required input older than this makes the level STALE, s (> 0)
      stale_timeout_s: 1.0
      # window of the local polynomial fit that gives filtered values and rates, s (> 0)
      filter_window_s: 1.0
      # degree of the local polynomial fit (1: rates lag by half the window; 2: no lag up to
      # quadratic signals, and second derivatives for c_dot)
      filter_degree: 2
      # a stamp this far before its input's last stamp is a sim reset (state cleared); a smaller
      # step back is rejected as out of order, s (> 0)
      reset_jump_s: 1.0
      thrust:
        # thrust is an input (ticks wait for it, STALE without it); false: unpowered vehicle, T = 0
        # and thrust samples are not used
        required: true
        # message type of the thrust input (fixed at start-up); one of std_msgs/msg/Float64,
        # geometry_msgs/msg/WrenchStamped
        type: "std_msgs/msg/Float64"
      alpha:
        # use measured alpha to scale the envelope (rad) and score the forecast; ticks wait for it,
        # but a silent alpha never makes the level STALE
        enabled: false
        # message type of the alpha input (fixed at start-up); one of std_msgs/msg/Float64
        type: "std_msgs/msg/Float64"
      velocity:
        # message type of the velocity input (fixed at start-up); one of std_msgs/msg/Float64,
        # geometry_msgs/msg/TwistStamped, geometry_msgs/msg/Vector3Stamped, nav_msgs/msg/Odometry
        type: "std_msgs/msg/Float64"
      altitude:
        # message type of the altitude input (fixed at start-up); one of std_msgs/msg/Float64,
        # geometry_msgs/msg/PointStamped, sensor_msgs/msg/NavSatFix, nav_msgs/msg/Odometry
        type: "std_msgs/msg/Float64"
      density:
        # message type of the density input (fixed at start-up); one of std_msgs/msg/Float64
        type: "std_msgs/msg/Float64"
      pressure:
        # message type of the pressure input (fixed at start-up); one of
        # sensor_msgs/msg/FluidPressure, std_msgs/msg/Float64
        type: "sensor_msgs/msg/FluidPressure"
      temperature:
        # message type of the temperature input (fixed at start-up); one of
        # sensor_msgs/msg/Temperature, std_msgs/msg/Float64
        type: "sensor_msgs/msg/Temperature"
      pitch_rate:
        # use the measured pitch rate q (rad/s, positive nose up) in the in-flight identification
        # (its moment equation, Eq 3); ticks wait for it, but a silent pitch_rate never makes the
        # level STALE
        enabled: false
        # message type of the pitch_rate input (fixed at start-up); one of std_msgs/msg/Float64,
        # sensor_msgs/msg/Imu
        type: "std_msgs/msg/Float64"
    regime:
      # coasting when thrust/drag is below this (left above it times regime.hysteresis)
      coasting_thrust_ratio: 0.05
      # the coasting forms (Eq 10) need |gamma0| above this (left below it divided by
      # regime.hysteresis): near level flight delta0 blows up, rad
      min_climb_angle: 0.05
      # constant-acceleration forms (Eqs 19-31) when |gamma0| is below this (left above it times
      # regime.hysteresis), rad
      level_angle: 0.02
      # factor between the thresholds that enter and leave a regime (>= 1)
      hysteresis: 1.5
    identification:
      # identify C_m_alpha and C_m_q + C_m_alphadot from the measured alpha (needs
      # inputs.alpha.enabled), check the vehicle file against them (WARN model_mismatch) and
      # forecast with the identified vehicle too once converged
      enabled: false
      # weight the data keep per pitch cycle of age (exponential forgetting; memory 1/(-ln f)
      # cycles), in (0, 1)
      forgetting_factor: 0.8
      # model_mismatch when the identified frequency or damping is more than this many of its bounds
      # (1 sigma with the linear theory's error floor) from the vehicle file's (> 0)
      k_sigma: 3.0
      # the mismatch must hold (and clear) for this long before it is set (reset), s (>= 0)
      debounce_s: 0.5
      # identify nothing below this excitation: RMS of alpha's oscillation in the band of the pitch
      # frequency over the memory (trim and noise share removed) / the noise of the alpha used
      # (estimated from its third differences; the fused alpha's with pitch_rate) (> 0)
      min_excitation: 4.0
