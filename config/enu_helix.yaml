# The paper's helix flown in REP-103 ENU (z up, gravity -9.81 along z): it climbs.
# Peak thrust is higher than in the paper (54.8 N instead of 45.9 N) because the vehicle
# now works against gravity while it climbs.
/**/lgvi_plant:
  ros__parameters:
    use_sim_time: false  # the plant is the clock: it publishes /clock
    mass: 4.0
    dt: 0.01
    gravity: [0.0, 0.0, -9.81]
    initial_position: [1.0, 0.0, 0.0]
    initial_velocity: [0.0, 0.0, 0.0]
    t_final: 5.0
    mode: lockstep
    clock_decimation: 10  # /clock every 10th step: the other nodes take t_k from the stamps
/**/fts_controller:
  ros__parameters:
    use_sim_time: true
    scheme: discrete
    mass: 4.0
    dt: 0.01
    gravity: [0.0, 0.0, -9.81]
    P: [4.0]
    beta_rate: 1.0           # per second: beta = 0.01, kappa = 0.009 at dt = 0.01 s
    kappa_rate: 4.18
    p: 1.2
/**/trajectory_publisher:
  ros__parameters:
    use_sim_time: true
    type: helix
    dt: 0.01
