# The paper's helix on rotorpy's AscTec Hummingbird (0.5 kg, ENU, gravity -9.81 along z),
# from b0 = (1, 0, 0) m at rest, 10 s, at the paper's dt = 0.01 s (docs/comparison.md):
#   dftc_sim --plant rotorpy --params rotorpy_helix.yaml --out results/rotorpy
# The helix needs no scaling on this vehicle: 5.9 m/s^2 sideways (31 deg of tilt), 5.7 N of
# the 50.1 N its rotors give (4 k_eta omega_max^2: rotorpy's hummingbird_params).
# The plant runs in lockstep (simulated time on /clock, deterministic); the controller samples
# on its own timer under that clock (sampling: timer), from odometry at 500 Hz that it
# predicts to each tick. Gains per second: beta = beta_rate*dt, kappa = kappa_rate*dt^(3 - 2/p)
# (docs/model.md), the paper's 0.01 and 0.009 at dt = 0.01 s, so changing dt alone keeps
# tracking (-p dt:=0.002 ... 0.01: 7.0-7.9 mm RMS). Limits (the defaults, written out): at
# most 2 x the weight (9.81 N, not the 50.1 N the rotors could give), 45 deg of tilt, at least
# 0.1 x the weight against gravity.
/**/rotorpy_plant:
  ros__parameters:
    use_sim_time: false
    vehicle: hummingbird
    dt: 0.01
    step: 0.002
    odom_rate: 500.0
    initial_position: [1.0, 0.0, 0.0]
    initial_velocity: [0.0, 0.0, 0.0]
    t_final: 10.0
    mode: lockstep
    command: accel
/**/fts_controller:
  ros__parameters:
    use_sim_time: true
    sampling: timer
    scheme: discrete
    mass: 0.5
    dt: 0.01
    gravity: [0.0, 0.0, -9.81]
    P: [4.0]
    beta_rate: 1.0
    kappa_rate: 4.18
    p: 1.2
    thrust_to_weight: 2.0
    max_tilt: 45.0
    min_thrust: 0.1
/**/trajectory_publisher:
  ros__parameters:
    use_sim_time: true
    type: helix
    dt: 0.01
    radius_x: 0.4
    radius_y: 0.6
    omega: 3.141592653589793
    climb_rate: 0.4
    centre: [0.0, 0.0, 0.0]
    preview_points: 50
