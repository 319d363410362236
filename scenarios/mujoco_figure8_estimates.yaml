# The estimates converge: mujoco_figure8.yaml with 4x its adaptation gains Gamma.
# On the figure-eight the robots accelerate and turn faster or slower all the time, so the
# regressor Y = diag(v_d', omega_d') of (18)-(19) is persistently exciting (metrics.json:
# per_robot.excitation_*) and (19) identifies the effective mass and inertia (those of the
# reduced model, wheel spin inertia included): within 10 % of them at the end, every robot
# (per_robot.estimate_error_*; tests/test_shipped_scenarios.py). On a steady circle Y tends to
# zero and the estimates stop wherever they are (mujoco_circle.yaml).
# A larger inertia gain does not help: Gamma = (20, 5) ends 8-9 % off, (20, 10) 15 %,
# (50, 20) 20 %, most likely because the yaw channel also carries torques the reduced model
# lacks (the wheels' torsional contact friction and creep), which a faster update follows
# instead of averaging out. Measured: mass within 0.5 %, inertia within 3-4 % at 60 s.
name: mujoco-figure8-estimates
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
expect: {after: 50.0, formation_error_below: 0.005, centroid_error_below: 0.03}
