# How much an imperfect network the consensus of the main job tolerates: every message
# between neighbours is lost with probability graph.packet_loss, and arrives graph.delays
# seconds late plus a uniform extra delay of up to graph.jitter (out of order: the newest by
# send time wins; docs/network.md). On the main job as shipped every robot's own damping
# (mu = 0.1 in (14)) holds it to its slot and the network hardly matters (README, "Imperfect
# networks"), so here only robot 0 keeps mu = 0.1: the other four robots learn where their
# slots are only through their neighbours' broadcasts.
# 5 x 4 x 3 = 60 points of 60 s simulated; success = the base's expect (formation < 5 cm,
# centroid < 10 cm from 50 s on).
#   coopmj sweep scenarios/sweeps/network.yaml          # -> runs/sweeps/network/
#   python benchmarks/network_heatmap.py runs/sweeps/network --out docs/network.png
base: ../mujoco_circle.yaml
name: network
description: packet loss x delay x jitter on the main job, damping mu on robot 0 only (5 MuJoCo robots, ring, 60 s)
set:
  controller.mu: [0.1, 0.0, 0.0, 0.0, 0.0]
axes:
  graph.packet_loss: [0.0, 0.5, 0.8, 0.9, 0.95]
  graph.delays: [0.0, 0.25, 0.5, 1.0]
  graph.jitter: [0.0, 0.25, 0.5]
convergence:                     # the base's expect bounds, stated here for the reader
  formation_error_below: 0.05
  centroid_error_below: 0.1
