# Validation part "Pinion Shaft" (paper, Table I): a shaft with a short toothed section.
name: pinion_shaft
title: Pinion shaft (z12, m2)
role: validation
shape:
  kind: shaft
  sections:
    - {length_mm: 30, diameter_mm: 20, chamfer_mm: 1.0}
    - {length_mm: 26, diameter_mm: 28, teeth: 12, module_mm: 2.0}   # tip diameter 28 mm
    - {length_mm: 80, diameter_mm: 25, chamfer_mm: 0.5}
    - {length_mm: 30, diameter_mm: 20, chamfer_mm: 1.0}
material:
  name: ground steel (16MnCr5)
  mu: 0.16
  kinetic_ratio: 0.75
  adhesion_n_per_mm2: 0.02
  lay_anisotropy: 0.1
  lay_deg: 90
  trial_sigma: 0.04
faces:
  lateral:
    y_mm: [34, 110]
    z_mm: [-4, 4]
    theta_deg: [-45, 45]
    y_step_mm: 4
    z_step_mm: 2
