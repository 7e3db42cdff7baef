# The default outdoor map (domains/outdoor, 0.5 m/cell) with an unknown patch on the last
# stretch before the goal: the optimal route (and the cheapest corridor sequence) passes there;
# the cheapest one avoiding it passes just north of the patch and takes about 1.7 s more
# (oracle: 269.6 s with the patch blocked, seed 2, against 268.0 s through it, seed 0).
name: outdoor-west-of-building
description: default outdoor map, the best route passes a patch of unknown state
map: ../outdoor/outdoor.png
classes: ../outdoor/outdoor_classes.txt
resolution: 0.5
margin: 10%
robots:
  rover: {kind: rover, start: [20, 279]}
  uav: {kind: uav, start: [20, 279], speed: 8.0, survey_time: 5.0}
goal: {robot: rover, at: [379, 20]}
uncertain:
  - {name: east-patch, rect: [306, 58, 322, 76], p_blocked: 0.4}
