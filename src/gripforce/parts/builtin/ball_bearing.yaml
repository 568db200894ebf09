# Training part "Ball Bearing" (paper, Table I): a 6206 deep groove ball bearing, shielded.
name: ball_bearing
title: Ball bearing 6206-2Z
role: train
shape:
  kind: bearing
  outer_mm: 62
  bore_mm: 30
  width_mm: 16
  outer_ring_mm: 6
  inner_ring_mm: 5
  shield_recess_mm: 0.4
  edge_radius_mm: 1.0
material:
  name: polished bearing steel (100Cr6)
  mu: 0.17
  kinetic_ratio: 0.8
  adhesion_n_per_mm2: 0.022
  trial_sigma: 0.04
faces:
  face:
    y_mm: [-8, 8]
    z_mm: [16, 26]
    theta_deg: [-45, 45]
    y_step_mm: 2
    z_step_mm: 2
  lateral:
    y_mm: [-5, 5]
    z_mm: [-4, 4]
    theta_deg: [-45, 45]
    y_step_mm: 2
    z_step_mm: 2
