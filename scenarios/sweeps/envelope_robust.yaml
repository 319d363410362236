# The grid of envelope.yaml (the paper's law) with the robust options beyond the paper on:
# projection of (19) onto a box that holds every robot's effective mass and inertia, (19)
# stopped in the components that would drive a wheel at the torque limit further into it
# (directional conditional integration, docs/robust_adaptation.md), soft command limits on
# nu_d (docs/command_limits.md), and motors with a speed limit (back-EMF, no-load speed
# 60 rad/s, docs/motor_speed_limit.md): a plant option, so unlike the others it changes the
# robot, not the law; without it 26 points went unstable with the wheels spinning free; and
# creep adaptation (docs/creep.md), which estimates the wheels' sideways creep and also speeds
# up the kinematic law's slow lateral mode, which the points from 1.5 m on the 4 m circle wait on.
# Measured: 160/162 (99 %). Without creep adaptation: 143/162 (88 %), all 19 failures from
# 1.5 m on the 4 m circle, converging 0.04-3.2 s after the window opens. The two left (b = mu
# = 1, K = (10, 1), 1.5 m, 4 m circle, seed 0, at both torque limits) settle below 5 cm at
# 50.10 and 50.16 s (docs/robust_adaptation.md).
# 3 x 2 x 3 x 3 x 3 = 162 points of 60 s simulated; success = the base's expect (formation < 5 cm,
# centroid < 10 cm from 50 s on).
#   coopmj sweep scenarios/sweeps/envelope_robust.yaml   # -> runs/sweeps/envelope-robust/
base: ../mujoco_circle.yaml
name: envelope-robust
description: the operating envelope of envelope.yaml with projection, directional conditional integration, command limits, creep adaptation and speed-limited motors
set:
  controller.estimate_bounds: {mass: [0.2, 40.0], inertia: [0.005, 0.5]}
  controller.command_limits: {speed: 1.5, rate: 1.0}
  controller.adapt_when_saturated: directional
  robots.no_load_speed: 60.0
  controller.creep_adaptation: {gain: 1.0, limit: 0.003}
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
