# The grid of envelope.yaml, the paper's law as printed, on motors with a speed limit
# (back-EMF, no-load speed 60 rad/s, docs/motor_speed_limit.md), the motors of
# envelope_robust.yaml: it separates what the plant option does from what the control
# options do. Measured: 109/162 (67 %; unlimited motors, envelope.yaml: 82/162; with the
# robust control options too, envelope_robust.yaml: 160/162). No point goes unstable; 46 of
# the 53 failures never converge, most with the wheels at the limit on over half of the
# control periods (b = mu = 1: 22 % pass), 7 converge after 50 s (docs/robust_adaptation.md).
#   coopmj sweep scenarios/sweeps/envelope_motor.yaml    # -> runs/sweeps/envelope-motor/
base: ../mujoco_circle.yaml
name: envelope-motor
description: operating envelope of the main job, the paper's law, on speed-limited motors
set:
  robots.no_load_speed: 60.0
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
