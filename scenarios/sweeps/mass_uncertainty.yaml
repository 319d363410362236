# How much mass uncertainty the adaptive law (19) absorbs on the MuJoCo circle: the true
# masses are drawn per robot from U(4 (1 - spread), 4 (1 + spread)) kg (hidden from the
# controller), and every robot's estimate starts at m_hat(0), from a 16x underestimate of the
# nominal 4 kg to an 8x overestimate; 4 seeds each (different masses and starting poses).
# 5 x 6 x 4 = 120 points of 60 s simulated: about 2 min wall on 2 cores (0.3-5 s a point).
#   coopmj sweep scenarios/sweeps/mass_uncertainty.yaml      # -> runs/sweeps/mass-uncertainty/
base: ../mujoco_circle.yaml
name: mass-uncertainty
description: true mass spread x initial mass estimate on the MuJoCo circle (5 robots, 60 s)
axes:
  robots.mass.spread: [0.0, 0.25, 0.5, 0.75, 0.9]
  controller.initial_estimates.mass: [0.25, 1.0, 4.0, 8.0, 16.0, 32.0]
  seed: [0, 1, 2, 3]
convergence:                     # the base's expect bounds, stated here for the reader
  formation_error_below: 0.05
  centroid_error_below: 0.1
