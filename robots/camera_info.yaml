# The camera platform's camera: its calibration in ROS's camera_info YAML format (the
# format camera_calibration writes and camera_info_manager reads), and its mount on the
# floor robot's camera frame (`camera_mount`, not part of camera_info).
#
# These are the nominal figures of a 640x480 camera with a 60 degree horizontal field of
# view (fx = 320 / tan(30 deg)), no distortion, mounted on the camera frame itself. Replace
# them with the real camera's calibration when commissioning (docs/video.md, "Calibration").
image_width: 640
image_height: 480
camera_name: camera_platform
camera_matrix:
  rows: 3
  cols: 3
  data: [554.2563, 0.0, 320.0, 0.0, 554.2563, 240.0, 0.0, 0.0, 1.0]
distortion_model: plumb_bob
distortion_coefficients:
  rows: 1
  cols: 5
  data: [0.0, 0.0, 0.0, 0.0, 0.0]
rectification_matrix:
  rows: 3
  cols: 3
  data: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
projection_matrix:
  rows: 3
  cols: 4
  data: [554.2563, 0.0, 320.0, 0.0, 0.0, 554.2563, 240.0, 0.0, 0.0, 0.0, 1.0, 0.0]
# The optical frame (x right, y down, z along the optical axis) in the FR's camera frame:
# translation [m] and roll, pitch, yaw [deg] (as the URDF's rpy).
camera_mount:
  xyz: [0.0, 0.0, 0.0]
  rpy_deg: [0.0, 0.0, 0.0]
