# An example of dftc_campaign (README, "dftc_campaign"): the discrete law on the paper's point
# mass, Δt against the exponent p, from two initial offsets; 2 x 3 x 2 = 12 flights of 5 s.
#   dftc_campaign docs/campaign_example.yaml --out results/campaign
# Every key of `grid` and `cases` is NODE.PARAMETER of the run's nodes (the README's parameter
# tables); NODE.dt sets the Δt of all three nodes, as dftc_sim --dt does.
plant: lgvi                      # or rotorpy (rotorpy_plant: the quadrotor)
params_file: paper_dt0p01.yaml   # a bundled config's name or a path, as dftc_sim takes it
t_final: 5.0                     # s
grid:                            # every combination of these values
  fts_controller.dt: [0.01, 0.05]
  fts_controller.p: [1.1, 1.2, 1.5]
cases:                           # each case crossed with the grid: {NODE.PARAMETER: value}
  offset_1m: {}
  offset_2m_moving: {lgvi_plant.initial_position: [2.0, 0.0, 0.0],
                     lgvi_plant.initial_velocity: [0.0, 0.5, 0.0]}
plot: {value: max_error, x: fts_controller.dt, y: fts_controller.p}
