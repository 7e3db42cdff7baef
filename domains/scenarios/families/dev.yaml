# Development copy of default.yaml: the same ranges, another seed, for trying the strategies out
# while the default family is kept for the reported runs (docs/results.md).
name: dev
description: >-
  Random queries on the DFKI track, two MovingAI maps and generated outdoor terrains; 1-10
  uncertain square patches over the near-optimal region, half of them on the optimal route;
  one UAV whose speed, survey time, budget and miss rate vary.
worlds: 60
seed: 12
maps:
  - {map: dfki, weight: 1}
  - {map: AcrosstheCape, weight: 1}
  - {map: rmtst01, weight: 1}
  - {map: generated, weight: 1}
min_distance: 0.35          # start-goal straight distance, share of the map's diagonal
margin: [0.10, 0.25]        # corridor margin, share of the optimum
patches:
  count: [1, 10]
  on_route: 0.5             # chance a patch is centred on the optimal route
  size: [0.5, 1.5]          # half-side, x the near-optimal region's half-width there
  p_blocked: [0.1, 0.9]
uavs:
  speed: [0.5, 4.0]         # x the rover's mean speed on its optimal route
  survey_time: [2.0, 10.0]  # seconds over a patch
  budget: [0.2, 1.5]        # seconds of flight and survey, x the optimal mission time
  unlimited: 0.25           # chance the budget is unlimited
  miss_rate: [0.0, 0.3]
noise: [0.0, 0.05]          # travel-time noise, lognormal sigma
sensing_range: 2.0          # metres
control: true               # every world also without its patches (the overhead check)
