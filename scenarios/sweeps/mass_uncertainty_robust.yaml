# mass_uncertainty.yaml with the robust options of envelope_robust.yaml, the same set: (19)
# projected onto a box of estimates, and stopped in the components that would drive a wheel
# at the 0.5 N m torque limit further into it (directional conditional integration,
# docs/robust_adaptation.md), soft command limits on nu_d (docs/command_limits.md), creep
# adaptation (docs/creep.md), on motors with a speed limit (back-EMF, no-load speed 60 rad/s,
# docs/motor_speed_limit.md; a plant option: it changes the robot, not the law). The box must
# hold every initial estimate of the axis (0.25-32 kg) and the effective parameters (true
# mass 0.4-7.6 kg plus the wheels' spin inertia), so it is wide; what it removes is the
# negative and runaway estimates. Same 120 points as the plain sweep. Measured: 120/120 (also
# 120/120 with box + directional stop + motors alone; the earlier pair, box +
# adapt_when_saturated: false on unlimited motors: 98/120; docs/robust_adaptation.md).
#   coopmj sweep scenarios/sweeps/mass_uncertainty_robust.yaml  # -> runs/sweeps/mass-uncertainty-robust/
base: ../mujoco_circle.yaml
name: mass-uncertainty-robust
description: the mass-uncertainty sweep with the robust options of envelope_robust.yaml (projection, directional conditional integration, command limits, creep adaptation, speed-limited motors)
set:
  controller.estimate_bounds: {mass: [0.2, 40.0], inertia: [0.005, 0.5]}
  controller.adapt_when_saturated: directional
  robots.no_load_speed: 60.0
  controller.command_limits: {speed: 1.5, rate: 1.0}
  controller.creep_adaptation: {gain: 1.0, limit: 0.003}
axes:
  robots.mass.spread: [0.0, 0.25, 0.5, 0.75, 0.9]
  controller.initial_estimates.mass: [0.25, 1.0, 4.0, 8.0, 16.0, 32.0]
  seed: [0, 1, 2, 3]
convergence:
  formation_error_below: 0.05
  centroid_error_below: 0.1
