# Ablation of the main job: the kinematic law (13)-(14) alone, its desired velocity
# nu_d = P^-1 eta tracked by a fixed-gain velocity loop F = -K (nu - nu_d) with the same K.
name: mujoco-circle-kinematic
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
  dynamics: kinematic                        # F = -K (nu - nu_d), no model, no (18)-(19)
expect: {after: 50.0, formation_error_below: 0.05, centroid_error_below: 0.1}
