# Beyond the paper: the figure-eight whose estimates converge (mujoco_figure8_estimates.yaml)
# with a 1 kg payload put on robot 1 at 30 s (and 0.01 kg m^2 of yaw inertia with it), in
# the compiled model itself (MuJoCo's mj_setConst re-derives the rest). The controller is
# not told: its mass estimate must move to the new effective mass, which the recorded
# params_true series (and metrics.json's per_robot.mass_effective, at the end) follow.
name: mujoco-payload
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
formation: {shape: wedge, radius: 0.8}
graph: {topology: ring, weight: 1.0}
trajectory: {type: figure8, radius: 3.0, rate: 0.3, center: [0.0, 0.0]}
controller:
  law: corrected
  k: 1.0
  mu: 1.0
  K: [10.0, 1.0]
  Gamma: [20.0, 2.0]
  initial_estimates: {mass: 1.0, inertia: 0.01}
  adapt: true
payload:
  - {robot: 1, at: 30.0, mass: 1.0, inertia: 0.01}
expect: {after: 50.0, formation_error_below: 0.005, centroid_error_below: 0.03}
