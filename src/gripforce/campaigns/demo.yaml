# The demo's campaign (gripforce demo): the paper's six parts of Table I, twelve generated
# training parts (docs/simulator.md, "Generated parts": three training parts teach a model
# three geometries), and one unseen part from a mesh with the default material. 2,400
# training and 400 unseen-part trials drawn from the paper's grid, rendered at 128 x 96:
# about three minutes on a 2-core CPU.
name: demo
rig:
  kind: simulated
  seed: 0
  image_size: [128, 96]
  sim:
    materials: shared   # every part drawn from one material prior: unseen-part errors measure geometry (docs/simulator.md)
  generated_parts: {count: 12, seed: 0}
  part_files: [parts/hex_nut_m24.yaml]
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
