# Training part "Axle Long" (paper, Table I): a stepped shaft with a keyway.
name: axle_long
title: Long axle, d25 with keyway
role: train
shape:
  kind: shaft
  sections:
    - {length_mm: 40, diameter_mm: 20, chamfer_mm: 1.0}
    - {length_mm: 120, diameter_mm: 25, chamfer_mm: 0.5}
    - {length_mm: 40, diameter_mm: 20, chamfer_mm: 1.0}
  keyways:
    - {start_mm: 70, length_mm: 40, width_mm: 8, depth_mm: 4, side: left}
material:
  name: turned steel (C45), lightly oiled
  mu: 0.15
  kinetic_ratio: 0.7
  adhesion_n_per_mm2: 0.012
  lay_anisotropy: 0.15
  lay_deg: 90          # turning marks run round the shaft, across its axis
  trial_sigma: 0.05
faces:
  lateral:   # y: position along the axis from the shaft's end; z across it
    y_mm: [30, 110]
    z_mm: [-4, 4]
    theta_deg: [-45, 45]
    y_step_mm: 4
    z_step_mm: 2
