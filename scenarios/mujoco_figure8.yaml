# Five MuJoCo robots in a wedge on a figure-eight (6 m x 3 m, one lap in 21 s, up to
# 1.3 m/s and 0.5 m/s^2). Here the robots accelerate all the time, so the model terms of
# (18) matter: with the estimates frozen, or with the kinematic law behind a fixed-gain
# velocity loop, the formation error over the last 10 s is several times larger (README,
# "What laws 18-19 buy").
name: mujoco-figure8
seed: 0
plant: mujoco
duration: 60.0
control_dt: 0.01
physics_dt: 0.002
robots:
  count: 5
  mass: {nominal: 4.0, spread: 0.5}          # 2-6 kg
  inertia: {nominal: 0.08, spread: 0.5}      # 0.04-0.12 kg m^2
  initial: {position_spread: 0.5, heading_spread: 0.3, velocity: reference}
  torque_limit: 0.5                          # N m per wheel: traction limit of a 2 kg robot (mu g m R / 2)
formation: {shape: wedge, radius: 0.8}
graph: {topology: ring, weight: 1.0}
trajectory: {type: figure8, radius: 3.0, rate: 0.3, center: [0.0, 0.0]}
controller:
  law: corrected
  k: 1.0
  mu: 1.0
  K: [10.0, 1.0]
  Gamma: [5.0, 0.5]
  initial_estimates: {mass: 1.0, inertia: 0.01}
  adapt: true
expect: {after: 50.0, formation_error_below: 0.05, centroid_error_below: 0.1}
