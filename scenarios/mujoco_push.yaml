# Beyond the paper: the main job (mujoco_circle.yaml) pushed once it has settled. At 40 s
# robot 2 is shoved sideways (10 N for 0.3 s, 3 N s: about 1 m/s for its 2.3 kg), at 45 s
# robot 4 is spun (0.5 N m of yaw torque for 0.5 s). The controller is not told; the
# formation must come back before the expect window at 55 s. The pushes act through
# MuJoCo's xfrc_applied at the chassis' centre of mass (the axle midpoint), world frame.
name: mujoco-push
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
  torque_limit: 0.5                          # N m per wheel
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
disturbances:
  - {robot: 2, at: 40.0, duration: 0.3, force: [10.0, 0.0], torque: 0.0}
  - {robot: 4, at: 45.0, duration: 0.5, force: [0.0, 0.0], torque: 0.5}
expect: {after: 55.0, formation_error_below: 0.05, centroid_error_below: 0.1}
