# Training part "Gear" (paper, Table I): a spur gear with a recessed web.
name: gear
title: Gear (m2, z40)
role: train
shape:
  kind: gear
  module_mm: 2.0
  teeth: 40            # pitch diameter 80 mm, tip diameter 84 mm
  face_width_mm: 16
  bore_mm: 25
  keyway_mm: 8
  hub_mm: 45
  rim_inner_mm: 66
  web_recess_mm: 2.0
  chamfer_mm: 0.5
  phase_deg: 0
material:
  name: case-hardened steel, ground faces
  mu: 0.21
  kinetic_ratio: 0.75
  adhesion_n_per_mm2: 0.020
  trial_sigma: 0.04
faces:
  face:      # jaws on both flat faces; y, z: pad centre in the face, from the axis
    y_mm: [-8, 8]
    z_mm: [22, 36]
    theta_deg: [-45, 45]
    y_step_mm: 2
    z_step_mm: 2
  lateral:   # jaws on the teeth across the diameter; y along the axis, z across it
    y_mm: [-6, 6]
    z_mm: [-4, 4]
    theta_deg: [-45, 45]
    y_step_mm: 2
    z_step_mm: 2
