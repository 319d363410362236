# The main job (mujoco_circle.yaml) with robots dropping out (docs/network.md), beyond
# the paper. At 20 s robot 1 stops broadcasting (it still drives on what it hears; the
# others drop it once its newest message is older than max_age, 0.5 s); at 30 s robot 3 is
# removed (its links go down and it is braked to rest, parked off its slot). The
# complete graph keeps the three that remain (0, 2, 4) connected, and they keep their
# slots: errors and expect count only them.
name: mujoco-dropout
seed: 0
plant: mujoco
duration: 60.0
control_dt: 0.01
physics_dt: 0.002
robots:
  count: 5
  mass: {nominal: 4.0, spread: 0.5}
  inertia: {nominal: 0.08, spread: 0.5}
  initial: {position_spread: 0.5, heading_spread: 0.3, velocity: reference}
  torque_limit: 0.5
formation: {shape: polygon, radius: 1.0}
graph:
  topology: complete
  weight: 0.05
  max_age: 0.5
faults:
  - {robot: 1, at: 20.0, kind: stop_broadcasting}
  - {robot: 3, at: 30.0, kind: remove}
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
