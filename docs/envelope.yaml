# The flight envelope of the discrete law on rotorpy (issue 18, docs/envelope.md): the exponent
# p against Δt, on both of rotorpy's vehicles, in three cases that are not the paper's helix
# alone; the default per-second gains (beta_rate 1.0, kappa_rate 4.18) and limits (2 x the
# weight, 45 deg); the vehicle axis sets the controller's mass to the vehicle's.
# 6 x 5 x 2 x 3 = 180 flights of 5 s:
#   dftc_campaign docs/envelope.yaml --out results/envelope
plant: rotorpy
params_file: rotorpy_helix.yaml
t_final: 5.0
grid:
  fts_controller.dt: [0.002, 0.005, 0.01, 0.02, 0.05, 0.1]
  fts_controller.p: [1.1, 1.2, 1.3, 1.5, 1.8]    # 1.2: the default
  rotorpy_plant.vehicle: [hummingbird, crazyflie]
cases:
  helix_off_track: {}                       # 0.6 m off the helix's start, at rest
  helix_at_rest: {rotorpy_plant.initial_position: [0.4, 0.0, 0.0]}   # on it, 2 m/s too slow
  step_1m: {trajectory_publisher.type: hover, trajectory_publisher.centre: [0.0, 0.0, 0.0],
            rotorpy_plant.initial_position: [1.0, 0.0, 0.5]}          # a 1 m / 0.5 m step
plot: {value: final_error, x: fts_controller.dt, y: fts_controller.p}
