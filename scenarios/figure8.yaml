# Five robots in a wedge follow a figure-eight (lemniscate of Gerono, 8 m x 4 m, one lap in
# 21 s, up to 1.3 m/s) on the paper's reduced model. Unlike the circle, w1 = theta_d' changes sign and
# w1' is not zero, so every term of laws (13)-(14) and of the exact eta' is exercised.
name: figure8
seed: 1
plant: ideal
duration: 60.0
control_dt: 0.005
robots:
  count: 5
  mass: {nominal: 4.0, spread: 0.5}
  inertia: {nominal: 0.08, spread: 0.5}
  initial: {position_spread: 0.3, heading_spread: 0.1, velocity: reference}
formation: {shape: wedge, radius: 1.0}
graph: {topology: line, weight: 1.0}
trajectory: {type: figure8, radius: 4.0, rate: 0.3, center: [0.0, 0.0]}
controller:
  law: corrected
  k: 1.0
  mu: 1.0
  K: [20.0, 2.0]
  Gamma: [5.0, 0.5]
  initial_estimates: {mass: 1.0, inertia: 0.01}
# Convergence is slower than on the circle: where w1 passes through zero the z3 dynamics
# (-k3 w1^2 z3) are not excited, so errors shrink in bursts, once per lobe.
expect: {after: 50.0, formation_error_below: 0.02, centroid_error_below: 0.05}
