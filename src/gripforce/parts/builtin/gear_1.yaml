# Validation part "Gear 1" (paper, Table I): a larger gear whose web has lightening holes,
# structures no training part shows.
name: gear_1
title: Gear 1 (m2.5, z48, web holes)
role: validation
shape:
  kind: gear
  module_mm: 2.5
  teeth: 48            # pitch diameter 120 mm, tip diameter 125 mm
  face_width_mm: 20
  bore_mm: 35
  keyway_mm: 10
  hub_mm: 0            # a flat disc: the holes lie in the gripped face
  rim_inner_mm: 0
  web_recess_mm: 0
  holes: 6
  hole_mm: 14
  hole_circle_mm: 80
  chamfer_mm: 0.8
  phase_deg: 3.75      # half a pitch: a tooth gap faces the left jaw
material:
  name: steel, black oxide finish
  mu: 0.22
  kinetic_ratio: 0.75
  adhesion_n_per_mm2: 0.018
  trial_sigma: 0.05
faces:
  face:
    y_mm: [-8, 8]
    z_mm: [30, 54]
    theta_deg: [-45, 45]
    y_step_mm: 2
    z_step_mm: 2
  lateral:
    y_mm: [-8, 8]
    z_mm: [-4, 4]
    theta_deg: [-45, 45]
    y_step_mm: 2
    z_step_mm: 2
