# The main job (mujoco_circle.yaml) on a switching graph (docs/network.md), beyond the
# paper. The ring of five loses links on a schedule: from 15 s to 30 s the graph alternates
# every 2.5 s between two halves, {0-1, 1-2} + {3-4} and {2-3, 3-4, 4-0}, neither connected
# on its own but connected together (jointly connected over any 5 s window); from 30 s on
# a line 0-1-2-3-4 (connected); the ring comes back at 40 s. Messages are delayed 20 ms on
# every link.
name: mujoco-link-failures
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
  topology: ring
  weight: 0.1
  delays: [[0, 1, 0.02], [1, 2, 0.02], [2, 3, 0.02], [3, 4, 0.02], [0, 4, 0.02]]
  switching:
    - {at: 15.0, edges: [[0, 1], [1, 2], [3, 4]]}
    - {at: 17.5, edges: [[2, 3], [3, 4], [0, 4]]}
    - {at: 20.0, edges: [[0, 1], [1, 2], [3, 4]]}
    - {at: 22.5, edges: [[2, 3], [3, 4], [0, 4]]}
    - {at: 25.0, edges: [[0, 1], [1, 2], [3, 4]]}
    - {at: 27.5, edges: [[2, 3], [3, 4], [0, 4]]}
    - {at: 30.0, edges: [[0, 1], [1, 2], [2, 3], [3, 4]]}
    - {at: 40.0, edges: [[0, 1], [1, 2], [2, 3], [3, 4], [0, 4]]}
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
