# The demo's campaign twisted instead of pulled, on 72 generated training parts (the demo has 12)
# and 9,600 training trials (docs/campaign.md, "More generated parts"): the twist's capacity is
# short of training parts, not of pixels or of model. The wrist's torque noise is a stated
# assumption (a 0.005 N m F/T sensor; the UR5e's own is refused: "The twist"). About 15 minutes
# on a 2-core CPU as two shards. From a source checkout (the mesh part is the package's own file).
# The same grips pulled along z or y: `pull: {directions: [z]}` (or [y]); all three in one campaign,
# `[z, y, twist]`, is 30,000 trials.
name: demo-twist-72
rig:
  kind: simulated
  seed: 0
  image_size: [128, 96]
  sim:
    pull: {torque_noise_nm: 0.005}
    materials: shared   # every part drawn from one material prior: unseen-part errors measure geometry (docs/simulator.md)
  generated_parts: {count: 72, seed: 0}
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
  train: 9600
  validation: 400
sample_seed: 0
on_fault: continue
pull: {directions: [twist]}
