# The main job (mujoco_circle.yaml) on an imperfect network (docs/network.md), beyond the
# paper: every message is lost with probability 0.2 and delayed by up to 50 ms more
# (uniform jitter: messages arrive out of order, the newest by send time wins), and each
# link of the ring fails at random, 0.05 times per second, for 2 s (down about 9 % of the
# time). Receivers hold the last value they got. Issue 14's target: formation error below
# 5 cm after 50 s.
name: mujoco-lossy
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
  torque_limit: 0.5
formation: {shape: polygon, radius: 1.0}
graph:
  topology: ring
  weight: 0.1
  packet_loss: 0.2
  jitter: 0.05
  switching: {link_failure_rate: 0.05, dwell: 2.0}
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
