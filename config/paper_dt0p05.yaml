# Paper case dt = 0.05 s, t_final = 10 s (Sec. V, Table I): m = 4 kg, helix, b0 = (1, 0, 0), v0 = 0.
# Paper convention: gravity along +e3 (the world z axis points down, hence the _ned frame
# names of REP-103/105), so the helix that "climbs" along +e3 descends. F = -phi.
# Usage: dftc_sim --params-file config/paper_dt0p05.yaml    or, for one node,
#        fts_controller --ros-args --params-file config/paper_dt0p05.yaml
/**/lgvi_plant:
  ros__parameters:
    use_sim_time: false  # the plant is the clock: it publishes /clock
    mass: 4.0
    dt: 0.05
    gravity: [0.0, 0.0, 9.81]
    initial_position: [1.0, 0.0, 0.0]
    initial_velocity: [0.0, 0.0, 0.0]
    t_final: 10.0
    mode: lockstep
    clock_decimation: 10  # /clock every 10th step: the other nodes take t_k from the stamps
    world_frame: odom_ned
    body_frame: base_link_frd
/**/fts_controller:
  ros__parameters:
    use_sim_time: true
    scheme: discrete
    mass: 4.0
    dt: 0.05
    gravity: [0.0, 0.0, 9.81]
    P: [4.0]
    beta: 0.01
    kappa: 0.009
    beta_rate: 0.0             # the paper's raw β, κ per step (Table I)
    kappa_rate: 0.0
    p: 1.2
    P_r: [5.0]
    kappa_t: 0.8
    max_thrust: 0.0          # 0: thrust_to_weight (default 2, 78.5 N) limits ‖F‖
    max_tilt: 0.0            # the paper's law: no tilt limit, no least thrust (the
    min_thrust: 0.0          # defaults 45 deg, 0.1 leave Table I as it is, byte for byte)
    world_frame: odom_ned
/**/trajectory_publisher:
  ros__parameters:
    use_sim_time: true
    type: helix
    dt: 0.05
    radius_x: 0.4
    radius_y: 0.6
    omega: 3.141592653589793
    climb_rate: 0.4
    centre: [0.0, 0.0, 0.0]
    preview_points: 50
    world_frame: odom_ned
