# The real-rig campaign of real-rig.yaml on a UR5e with a Robotiq 2F-85 on its tool flange,
# driven through the Robotiq URCap's socket on the UR controller (docs/rig.md, "Robotiq 2F-85 /
# 2F-140"). For the gripper on an RS-485 adapter instead: link: modbus-rtu, serial_port:
# /dev/ttyUSB0. Its force setting is a register, not newtons: without a measured force_map the
# grip forces go through the datasheet's 20-235 N line, and the dataset records that it was
# uncalibrated. Then `gripforce rig check` this file.
name: real-gear-robotiq
rig:
  kind: real
  arm:
    host: 192.168.1.10
    surfaces:                      # reference TCP poses [x, y, z, rx, ry, rz]: m, rad, base frame
      gear:
        face: [0.412, -0.135, 0.208, 3.1416, 0.0, 0.0]
    approach_mm: 30
    retreat_mm: 50
    joint_speed_deg_s: 30
    move_speed_mm_s: 100
    approach_speed_mm_s: 10
  gripper:
    kind: robotiq
    model: 2f-85
    link: urcap-socket
    host: 192.168.1.10             # the UR controller: the URCap serves port 63352
    open_count: 0                  # the position counts rig check reads fully open and closed
    closed_count: 230
    # force_map:                   # a measured table (a gauge between the fingertips), once you have one
    #   registers: [0, 64, 128, 192, 255]
    #   newtons: [22.0, 71.0, 122.0, 176.0, 229.0]
    #   source: "gauge FG-3005, 2026-12-01, pads on"
  grip_widths_mm:                  # each part's nominal width between the fingers
    gear:
      face: 16.0
  width_tolerance_mm: 3.0          # the opening read after the grip may differ from it by this much
  left_sensor:
    source: http://192.168.1.31:8080/?action=stream
    calibration: {crop: [40, 20, 560, 440], output_size: [640, 480]}
  right_sensor:
    source: /dev/v4l/by-id/usb-GelSight_R1.5_0002-video-index0
    calibration: {crop: [40, 20, 560, 440], output_size: [640, 480]}
parts:
  - name: gear
    surfaces: [face]
grip:
  forces_n: [20, 25, 30, 35, 40, 45, 50, 55, 60]
  opening_mm: 60                   # within the 2F-85's 85 mm stroke, wider than every part
profile: {f0_n: 2.0, df_n: 1.0, dt_s: 0.2}
limits: {force_cap_n: 50.0, abort_force_n: 70.0, dz_mm: 2.0, abort_z_mm: 5.0, speed_limit_mm_s: 50.0}
on_fault: stop
