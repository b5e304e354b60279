# The paper's helix on rotorpy's AscTec Hummingbird (0.5 kg, ENU, gravity -9.81 along z),
# from b0 = (1, 0, 0) m at rest, 10 s, at the paper's dt = 0.01 s (docs/comparison.md).
# The helix needs no scaling on this vehicle: 5.9 m/s^2 sideways (31 deg of tilt), 5.7 N of
# the 50.1 N its rotors give (4 k_eta omega_max^2: rotorpy's hummingbird_params).
# Gains: the paper's beta = 0.01, kappa = 0.009 at this dt. At another dt the gains that
# keep their meaning in seconds are beta = 1.0*dt, kappa = 4.18*dt^(3 - 2/p) (p = 1.2:
# dt^1.333), dftc_ros.sim.quadrotor.PerSecondGains; the core's kappa_rate (kappa = rate*dt)
# does not keep the l-loop's rate (docs/comparison.md).
# The lgvi_plant section stands for the plant's common settings (mass, dt, initial state,
# t_final); rotorpy's own (vehicle, integration step, wind) are the rotorpy plant's.
/**/lgvi_plant:
  ros__parameters:
    use_sim_time: false
    mass: 0.5
    dt: 0.01
    gravity: [0.0, 0.0, -9.81]
    initial_position: [1.0, 0.0, 0.0]
    initial_velocity: [0.0, 0.0, 0.0]
    t_final: 10.0
    mode: lockstep
    clock_decimation: 10
/**/fts_controller:
  ros__parameters:
    use_sim_time: true
    scheme: discrete
    mass: 0.5
    dt: 0.01
    gravity: [0.0, 0.0, -9.81]
    P: [4.0]
    beta: 0.01
    kappa: 0.009
    p: 1.2
    max_thrust: 50.13        # the hummingbird's 4 rotors at 1500 rad/s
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
