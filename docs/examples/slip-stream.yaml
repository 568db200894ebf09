# Tactile video of simulated pulls on a GelSight Mini with a marker gel: the streams
# `gripforce bench slip-time` scores the slip monitors on (docs/monitor.md, "In the pull experiment").
name: slip-stream
rig:
  kind: simulated
  seed: 0
  sensor: gelsight_mini
  image_size: [320, 240]
  marker_gel: true
  sim:
    materials: shared
    pull: {torque_noise_nm: 0.005}
  part_files: [../../src/gripforce/campaigns/parts/hex_nut_m24.yaml]
parts:
  - {name: gear}
  - {name: ball_bearing}
  - {name: axle_long}
  - {name: gear_1}
  - {name: gear_2}
  - {name: pinion_shaft}
  - {name: hex_nut_m24}
grip:
  forces_n: [20, 25, 30, 35, 40, 45, 50, 55, 60]
sample:
  train: 20
  validation: 10
sample_seed: 5
pull:
  directions: [z, y, twist]
  stream: {rate_hz: 25, size: [320, 240]}
