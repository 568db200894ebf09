# Grips of the same parts (another draw) held at a low cap (6 N, 0.02 N m) for 3 s: grips that do
# not slip, on which every SLIP is a false alarm (docs/monitor.md, "In the pull experiment").
name: slip-stream-holds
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
sample_seed: 6
pull:
  directions: [z, y, twist]
  stream: {rate_hz: 25, size: [320, 240]}
  twist: {limits: {torque_cap_nm: 0.02, abort_torque_nm: 0.1, hold_at_cap_s: 3.0}}
limits: {force_cap_n: 6.0, abort_force_n: 30.0, hold_at_cap_s: 3.0}
