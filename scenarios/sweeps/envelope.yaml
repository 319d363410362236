# The operating envelope of the main job with the paper's law as printed (no projection, no
# command limits): consensus gain (b = mu), velocity-loop gain K, initial offset, actuator
# and reference (torque limit, circle radius and rate), three seeds each.
# 3 x 2 x 3 x 3 x 3 = 162 points of 60 s simulated; success = the base's expect (formation < 5 cm,
# centroid < 10 cm from 50 s on).
#   coopmj sweep scenarios/sweeps/envelope.yaml          # -> runs/sweeps/envelope/
# scenarios/sweeps/envelope_robust.yaml is the same grid with the robust options on.
base: ../mujoco_circle.yaml
name: envelope
description: operating envelope of the main job, the paper's law (b = mu, K, offset, limit, reference, seed)
zip:
  - {graph.weight: [0.1, 0.3, 1.0], controller.mu: [0.1, 0.3, 1.0]}
  - {controller.K: [[10.0, 1.0], [20.0, 2.0]]}
  - {robots.initial.position_spread: [0.5, 1.0, 1.5]}
  - robots.torque_limit: [0.5, 1.0, 0.5]
    trajectory.radius: [4.0, 4.0, 2.0]
    trajectory.rate: [0.25, 0.25, 0.5]
  - {seed: [0, 1, 2]}
convergence:
  formation_error_below: 0.05
  centroid_error_below: 0.1
