# The second half of docs/model.md's "The residual at hover": p near 1.12 against beta_rate, on
# rotorpy's hummingbird (kappa_rate 4.18). 2 x 3 x 3 x 2 = 36 flights of 8 s:
#   dftc_campaign docs/hover_tradeoff_beta.yaml --out results/hover_tradeoff_beta
# (results: docs/hover_tradeoff/p_beta_rate.csv)
plant: rotorpy
params_file: rotorpy_helix.yaml
t_final: 8.0
grid:
  fts_controller.dt: [0.01, 0.05]
  fts_controller.p: [1.11, 1.12, 1.13]
  fts_controller.beta_rate: [1.0, 1.25, 1.5]
cases:
  step_1m: {trajectory_publisher.type: hover, trajectory_publisher.centre: [0.0, 0.0, 0.0],
            rotorpy_plant.initial_position: [1.0, 0.0, 0.5]}
  helix_off_track: {}
