# Validation part "Gear 2" (paper, Table I): a smaller gear with the training gear's ring
# structure at another diameter.
name: gear_2
title: Gear 2 (m1.5, z34)
role: validation
shape:
  kind: gear
  module_mm: 1.5
  teeth: 34            # pitch diameter 51 mm, tip diameter 54 mm
  face_width_mm: 12
  bore_mm: 20
  keyway_mm: 6
  hub_mm: 32
  rim_inner_mm: 42
  web_recess_mm: 1.5
  chamfer_mm: 0.4
material:
  name: steel, oiled
  mu: 0.18
  kinetic_ratio: 0.7
  adhesion_n_per_mm2: 0.015
  trial_sigma: 0.04
faces:
  face:
    y_mm: [-6, 6]
    z_mm: [13, 23]
    theta_deg: [-45, 45]
    y_step_mm: 2
    z_step_mm: 2
  lateral:
    y_mm: [-4, 4]
    z_mm: [-4, 4]
    theta_deg: [-45, 45]
    y_step_mm: 2
    z_step_mm: 2
