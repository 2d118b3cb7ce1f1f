# Pipeline file: the Panda simulated by synth, with its D435-like camera looking at the
# plates from 0.5-1 m. Perception (`perceive`) and replay (`replay`) read it; every key is documented in
# src/pipeline/mod.rs. Any value can be overridden with `--set KEY=VALUE`, e.g.
# `--set sync.rgbd_tolerance_ns=5000000`. Units are in the key names (_m, _ns, _deg, _s).

# Format version of this file; this build reads 1.
schema_version: 1
# The arm whose /joint_states and kinematics the recording holds (ur5 or panda).
robot: panda
# The gripper on the flange: the Franka Hand of the Panda (TCP offset, sizes, joint mapping
# from src/robot/gripper.rs).
gripper: panda_hand

# Where each stream was recorded: the RealSense ROS driver's and ros2_control's defaults,
# which synth also writes.
topics:
  # Colour images (rgb8/bgr8/rgba8 Image, or a JPEG/PNG CompressedImage).
  color: /camera/color/image_raw
  # The colour camera's CameraInfo (intrinsics and distortion).
  color_info: /camera/color/camera_info
  # Depth aligned to colour (16UC1 mm, 32FC1 m or compressedDepth).
  depth: /camera/aligned_depth_to_color/image_raw
  # The aligned depth's CameraInfo.
  depth_info: /camera/aligned_depth_to_color/camera_info
  # Arm and gripper joint positions.
  joint_states: /joint_states
  # Dynamic transforms (base -> tool0 while the arm moves).
  tf: /tf
  # Static transforms: base -> camera and base -> plates, where synth placed them.
  tf_static: /tf_static
  # The state machine's step and phase events; optional, replay infers phases without it.
  event: /assembly/event

# TF frame names poses are looked up between.
frames:
  # Robot base: z up, the table top at z = 0; every reported pose is in this frame.
  base: base
  # The flange; the TCP is tool0 composed with the gripper's TCP offset.
  tool0: tool0
  # The colour camera's optical frame (x right, y down, z forward).
  camera: camera_color_optical_frame
  # The plate the target spec's coordinates are given in.
  assembly_plate: assembly_plate
  # The plate loose bricks are picked from.
  pick_plate: pick_plate

# Time alignment of the streams.
sync:
  # Largest colour-depth header-stamp difference of an RGB-D pair (10 ms): synth stamps a
  # pair alike, but the same 10 ms as on the real camera keeps the file usable on recordings
  # of a real Panda cell, and is under a third of a 30 Hz frame period, so a frame never
  # pairs with the neighbour of its partner.
  rgbd_tolerance_ns: 10000000
  # How far past the first or last /tf sample a lookup still takes that sample (4 ms): one
  # period of the Panda's 250 Hz joint states, so a camera frame stamped just after the last
  # arm sample is still answered, and never more than one sample's motion is assumed.
  tf_extrapolation_ns: 4000000
  # Which CameraInfo gives a frame its intrinsics: the nearest in stamp (nearest), or the
  # latest at or before it (latest_before). Synth publishes one per frame, so nearest.
  intrinsics: nearest

# Perception's tolerances, for a D435 at 0.5-1 m (640x480, fx about 615 px: one pixel is
# 0.8-1.6 mm on the plates; depth noise sigma about 0.0015 m * z^2, 1.5 mm at 1 m).
perception:
  # Nearest depth used (0.2 m): below the D435's minimum range (about 0.2-0.3 m by
  # resolution) readings are invalid; the plates are never that near.
  depth_min_m: 0.2
  # Farthest depth used (1.5 m): there sigma is about 3.4 mm, close to replay's 4 mm |dz|
  # threshold, so farther depth cannot tell a seated brick from a raised one; the plates are
  # at most about 1 m away.
  depth_max_m: 1.5
  # A point within 5 mm of a plate plane is on it (RANSAC inlier): 3 sigma of the depth noise
  # at 1 m, and far under a brick's 19.2 mm height, so a brick's top is never plate.
  plane_inlier_m: 0.005
  # RANSAC iterations per plane (1000): with as few as 20 % of the points on a plate, 1000
  # three-point samples miss an all-inlier sample with probability under 0.04 %.
  plane_ransac_iterations: 1000
  # A point at least 8 mm above a plate plane belongs to a brick: above the plane's 5 mm
  # inlier band with margin, and under half a brick's 19.2 mm height, so a brick's top face
  # is always above it; a green brick on the green plate is found by this, not its hue.
  brick_min_height_m: 0.008
  # Largest CIE76 colour difference (Delta E*ab in CIELAB) from a palette colour that still
  # names a region by it (18): the closest palette pair (yellow and orange) is 38.5 apart,
  # so no region is within reach of two colours, while shading and white balance move a
  # brick's colour well under that.
  color_max_delta_e: 18.0
  # Largest difference (6 mm) between a top face's oriented box side and a catalog side that
  # still fits that type: about two pixels of mask error per edge at 1 m, and under half the
  # 16 mm stud pitch, so neighbouring sizes never both fit.
  box_size_tolerance_m: 0.006
  # Window (2 s) over which a track's poses are fused (median translation, mean rotation):
  # 30 frames at 15 Hz, enough to bring a 2 mm single-frame error under 1 mm, and short
  # against the seconds a brick rests between steps.
  fusion_window_s: 2.0

# Replay's thresholds: the reference benchmark's per-brick test and its matching cost.
replay:
  # A brick is placed when its xy position error is at most 6 mm (the benchmark's value).
  placed_xy_m: 0.006
  # ... and its |dz| at most 4 mm (the benchmark's value; a brick not pressed down sits
  # higher).
  placed_dz_m: 0.004
  # ... and its yaw error, modulo the type's symmetry, at most 8 degrees (the benchmark's).
  placed_yaw_deg: 8.0
  # Success also needs the carried brick to move at most 2 mm relative to the TCP while
  # carried (the benchmark's in-hand slip bound).
  slip_xy_m: 0.002
  # ... and to turn at most 3 degrees relative to the TCP (the benchmark's).
  slip_yaw_deg: 3.0
  # Realized-to-target matching cost is xy / 6 mm + |dz| / 4 mm + yaw / 8 degrees, as in the
  # benchmark's code: its scale of the xy error.
  match_xy_scale_m: 0.006
  # The matching cost's scale of the |dz| error.
  match_dz_scale_m: 0.004
  # The matching cost's scale of the yaw error.
  match_yaw_scale_deg: 8.0
