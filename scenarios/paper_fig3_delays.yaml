# Theorem 2 on the paper's example: the same five robots, pentagon, ring and reference as
# paper_fig3.yaml, but each robot's broadcast (z1 + Delta, z2 and their rates) reaches its
# neighbours late, by a constant delay per sender of 20-100 ms (laws 20-21). The ideal
# plant's solver step is capped at the shortest delay so every delayed value comes from the
# stored history (method of steps).
name: paper-fig3-delays
seed: 0
plant: ideal
duration: 20.0
control_dt: 0.001
robots:
  count: 5
  mass: {nominal: 4.0, spread: 0.5}
  inertia: {nominal: 0.08, spread: 0.5}
  initial: {position_spread: 0.3, heading_spread: 0.0, velocity: reference}
formation: {shape: polygon, radius: 5.0}
graph: {topology: ring, weight: 1.0, delays: [0.02, 0.04, 0.06, 0.08, 0.1]}
trajectory: {type: circle, radius: 40.0, rate: 2.0, center: [0.0, 0.0]}
controller:
  law: corrected
  k: 1.0
  mu: 1.0
  K: [20.0, 2.0]
  gain_frame: body
  Gamma: [5.0, 0.5]
  initial_estimates: {mass: 1.0, inertia: 0.01}
  adapt: true
integrator: {method: DOP853, rtol: 1.0e-9, atol: 1.0e-11}
expect: {after: 18.0, formation_error_below: 0.001, centroid_error_below: 0.001}
