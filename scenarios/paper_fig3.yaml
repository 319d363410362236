# Dong & Farrell (2009), section 4: five robots with unknown mass and inertia come into a
# formation whose centroid tracks (40 sin 2t, -40 cos 2t, 2t), on the paper's reduced model.
#
# The paper's Figs. 1-2 (pattern and graph) are not in its text: we choose a regular
# pentagon of circumradius 5 m and a ring graph 0-1-2-3-4-0 with unit weights.
#
# Initial offsets: each robot starts U(-0.3, 0.3) m off its slot in x and y (up to 0.42 m),
# with the reference heading and speed. This example is very stiff (the chained coordinates
# are centred on the origin 40 m away, so the law's gains grow with that lever arm). With
# 0.3 m the ideal plant's DOP853 integrator is accurate: tightening rtol from 1e-9 to 1e-10
# changes the final errors by under 0.01 %. Larger offsets change the outcome, not the
# numerics: at 0.5 m five solvers agree within 0.07 % on a slower convergence (14 mm at
# 20 s), at 0.7 m they agree on a run that leaves the basin of attraction (7.6 m at 20 s).
name: paper-fig3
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
graph: {topology: ring, weight: 1.0, delays: 0.0}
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
