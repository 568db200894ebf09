# The demo's campaign on the per-part material track (docs/calibration.md, "What it buys,
# measured"): the same parts, grid and sample, each part drawing its own material. From a
# source checkout (the mesh part is the package's own file).
name: demo-per-part
rig:
  kind: simulated
  seed: 0
  image_size: [128, 96]
  sim:
    materials: per-part   # each part its own material: the material-shift track (docs/simulator.md)
  generated_parts: {count: 12, seed: 0}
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
  train: 2400
  validation: 400
sample_seed: 0
on_fault: continue
