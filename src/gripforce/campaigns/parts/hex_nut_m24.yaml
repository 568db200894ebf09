# An unseen part from a mesh, with the default material: an ISO 4032 M24 hex nut (36 mm across
# flats, 21.5 mm thick, 30-degree chamfers meeting the faces at 34 mm), gripped across its flats.
# hex_nut_m24.stl is its convex hull, sampled from the flats and the chamfer cone (the bore lies
# along the nut's axis, out of the jaws' view).
name: hex_nut_m24
title: Hex nut M24 (ISO 4032), from a mesh
role: validation
shape:
  kind: mesh
  path: hex_nut_m24.stl
  view: y            # the flats face +-y: the jaws close on them
faces:
  face:              # y: across the flat (mesh x), z: along the nut's axis (mesh z)
    y_mm: [-6, 6]
    z_mm: [-3, 3]
    theta_deg: [-45, 45]
    y_step_mm: 2
    z_step_mm: 1
