# The main job (mujoco_circle.yaml, same robots, gains and start) with creep adaptation,
# beyond the paper (docs/creep.md): each robot estimates the sideways creep of its wheels,
# d_j = w1 theta_j, and cancels it in the kinematic law. MuJoCo's wheels creep outward at
# 0.48 mm/s on this circle (docs/contact.md), which leaves the paper's law a steady centroid
# bias of 6.2 mm; with the estimate it tends to zero. limit: theta = v x (creep per unit
# lateral acceleration, 1.9 ms with these contacts) is 1.9 mm at the 1 m/s every robot runs;
# 3 mm holds it.
# Run to 120 s: over 50-60 s the law's own transient at these gains is 9.8 mm of centroid
# and 18 mm of formation error even on the ideal plant; over 110-120 s it is below 0.1 mm,
# so what is left there is what the plant adds.
name: mujoco-circle-creep
seed: 0
plant: mujoco
duration: 120.0
control_dt: 0.01
physics_dt: 0.002
robots:
  count: 5
  mass: {nominal: 4.0, spread: 0.5}          # 2-6 kg
  inertia: {nominal: 0.08, spread: 0.5}      # 0.04-0.12 kg m^2
  initial: {position_spread: 0.5, heading_spread: 0.3, velocity: reference}
  torque_limit: 0.5                          # N m per wheel: traction limit of a 2 kg robot (mu g m R / 2)
formation: {shape: polygon, radius: 1.0}
graph: {topology: ring, weight: 0.1}
trajectory: {type: circle, radius: 4.0, rate: 0.25, center: [0.0, 0.0]}
controller:
  law: corrected
  k: 1.0
  mu: 0.1
  K: [10.0, 1.0]
  Gamma: [5.0, 0.5]
  initial_estimates: {mass: 1.0, inertia: 0.01}
  adapt: true
  creep_adaptation: {gain: 1.0, limit: 0.003}
expect: {after: 110.0, formation_error_below: 0.01, centroid_error_below: 0.005}
