# The real-rig campaign of real-rig.yaml with two GelSight Minis instead of the R1.5s
# (docs/sensors.md): each Mini found by its camera's serial, cropped and resized as the maker's
# software does, recorded at the maker's 320 x 240. Replace the serials with your units' (the
# end of their /dev/v4l/by-id names); then `gripforce rig check` this file.
name: real-gear-mini
rig:
  kind: real
  arm:
    host: 192.168.1.10
    surfaces:                      # reference TCP poses [x, y, z, rx, ry, rz]: m, rad, base frame
      gear:
        face: [0.412, -0.135, 0.208, 3.1416, 0.0, 0.0]
        lateral: [0.455, -0.135, 0.190, 2.2214, 2.2214, 0.0]
    approach_mm: 30
    retreat_mm: 50
    joint_speed_deg_s: 30
    move_speed_mm_s: 100
    approach_speed_mm_s: 10
  sensor: gelsight_mini
  image_size: [320, 240]
  gripper_host: 192.168.1.20
  gripper_port: 1000
  grip_widths_mm:                  # each part's nominal width between the jaws (GCL GRIP takes it)
    gear:
      face: 16.0                   # across the face width
      lateral: 84.0                # across the teeth: the tip diameter
  width_tolerance_mm: 3.0          # the opening after GRIP may differ from it by this much
  left_sensor:
    source: 2BG8-8F6N                # the camera's serial: found under /dev/v4l/by-id
    calibration: {output_size: [320, 240], flip: none}
  right_sensor:
    source: 2BKR-XY12
    calibration: {output_size: [320, 240], flip: none}
parts:
  - name: gear
grip:
  forces_n: [20, 25, 30, 35, 40, 45, 50, 55, 60]
  opening_mm: 110                  # the jaws open to this before every approach (wider than every part)
profile: {f0_n: 2.0, df_n: 1.0, dt_s: 0.2}
limits: {force_cap_n: 50.0, abort_force_n: 70.0, dz_mm: 2.0, abort_z_mm: 5.0, speed_limit_mm_s: 50.0}
on_fault: stop
