# Hover against helix (issue 18, part 4; docs/model.md "The residual at hover"): the exponent p
# and kappa_rate, on rotorpy's hummingbird, the hover after a 1 m step and the helix, at the
# two Δt of the targets. 6 x 3 x 2 x 2 = 72 flights of 8 s; errors over their second half:
#   dftc_campaign docs/hover_tradeoff.yaml --out results/hover_tradeoff
# (results: docs/hover_tradeoff/p_kappa_rate.csv)
plant: rotorpy
params_file: rotorpy_helix.yaml
t_final: 8.0
grid:
  fts_controller.dt: [0.01, 0.05]
  fts_controller.p: [1.1, 1.12, 1.14, 1.16, 1.18, 1.2]
  fts_controller.kappa_rate: [2.09, 4.18, 8.36]
cases:
  step_1m: {trajectory_publisher.type: hover, trajectory_publisher.centre: [0.0, 0.0, 0.0],
            rotorpy_plant.initial_position: [1.0, 0.0, 0.5]}
  helix_off_track: {}
plot: {value: rms_error, x: fts_controller.p, y: fts_controller.kappa_rate}
