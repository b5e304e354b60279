# The envelope's two further cases (docs/envelope.md, "Corners and gusts") on a smaller grid:
# 90 deg corners of the waypoints trajectory (rounded by trajectory_publisher's blend) and a
# hover in rotorpy's Dryden gusts. 4 x 5 x 2 x 2 = 80 flights of 5 s:
#   dftc_campaign docs/envelope_corners_gusts.yaml --out results/envelope_corners_gusts
# (results: docs/envelope/corners_gusts.csv)
plant: rotorpy
params_file: rotorpy_helix.yaml
t_final: 5.0
grid:
  fts_controller.dt: [0.01, 0.02, 0.05, 0.1]
  fts_controller.p: [1.1, 1.2, 1.3, 1.5, 1.8]
  rotorpy_plant.vehicle: [hummingbird, crazyflie]
cases:
  corners: {trajectory_publisher.type: waypoints, trajectory_publisher.speed: 0.5,
            trajectory_publisher.waypoints: [0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 1.0, 1.0, 0.0,
                                             0.0, 1.0, 0.5],
            rotorpy_plant.initial_position: [0.0, 0.0, 0.0]}
  hover_gusts: {trajectory_publisher.type: hover, trajectory_publisher.centre: [0.0, 0.0, 0.0],
                rotorpy_plant.initial_position: [0.0, 0.0, 0.0],
                rotorpy_plant.wind: dryden}
