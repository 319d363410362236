# The main job: five MJCF robots of 2-6 kg in MuJoCo, driven by wheel torques, come into a
# pentagon whose centroid follows a 4 m circle at 0.25 rad/s (1 m/s). The controller starts
# believing every robot weighs 1 kg and learns through (19); the true masses and inertias
# exist only in the compiled model. Robots start up to 0.5 m (per axis) and 0.3 rad off
# their slots. Gains are lowered from the paper's (docs/math.md section 6): with b = mu = 1 and
# K = (20, 2) the commanded forces exceed wheel traction from such starts.
name: mujoco-circle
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
expect: {after: 50.0, formation_error_below: 0.05, centroid_error_below: 0.1}
