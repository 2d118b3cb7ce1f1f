# Pipeline file: the Panda as synth records it, with a D435-like camera looking at the
# plates from 0.5-1 m. Perception (`perceive`) and replay (`replay`) read it; every key is
# documented in src/pipeline/mod.rs. Its perception tolerances are the real camera's (as in
# ur5-realsense.yaml), not tuned to synth's cleaner depth, so that what works here works on
# recordings from a real cell. Any value can be overridden with `--set KEY=VALUE`, e.g.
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

# Perception's tolerances, for a D435 at 0.5-1 m: 640x480 colour with fx about 615 px, so
# one pixel is 0.8-1.6 mm on the plates; depth RMS error by Intel's formula
# z^2 * 0.08 px / (f * 50 mm baseline) about 0.9 mm at 0.5 m and 3.6 mm at 1 m (848x480).
perception:
  # Nearest depth used (0.2 m): nearer, the D435 gives no reliable depth (its minimum range
  # is about 0.28 m at 1280x720 and shrinks with resolution); the plates are never that near.
  depth_min_m: 0.2
  # Farthest depth used (1.5 m): the plates are at most about 1 m away, so farther readings
  # are the floor or the room, and there the RMS error (about 8 mm) is no use for a 19.2 mm
  # brick.
  depth_max_m: 1.5
  # A point within 6 mm of a plate or table level is on it (its inlier band): about 2.5 sigma of the
  # depth error at 0.8 m, and under a third of a brick's 19.2 mm height, so a brick's top is
  # never taken for plate.
  plane_inlier_m: 0.006
  # RANSAC iterations per plane (1000), for the fallback where the patches agree on no up
  # direction (src/perception/levels.rs): with as few as 20 % of the points on a plate, 1000
  # three-point samples miss an all-inlier sample with probability under 0.04 %.
  plane_ransac_iterations: 1000
  # A point at least 10 mm above a plate plane belongs to a brick: above the plane's 6 mm
  # inlier band, and a brick's top face (19.2 mm up) still clears it by 2.5 sigma at 1 m; a
  # green brick on the green plate is found by this, not by its hue.
  brick_min_height_m: 0.010
  # Largest CIE76 colour difference (Delta E*ab in CIELAB, after perception's shading and
  # white-balance correction) from a palette colour that still names a region by it (18):
  # the closest pair of the catalog's palette (yellow and orange) is 38.5 apart, so under
  # half of that no region is within reach of two colours.
  color_max_delta_e: 18.0
  # Largest difference (6 mm) between a top face's oriented box side and a catalog side that
  # still fits that type: about two pixels of mask error per edge at 1 m, and under half the
  # 16 mm stud pitch, so neighbouring sizes never both fit.
  box_size_tolerance_m: 0.006
  # Window (2 s) over which a track's poses are fused (median translation, mean rotation):
  # 30 frames at 15 Hz, whose median has under a quarter of one frame's error (2 mm single
  # frame, under 1 mm fused), while a brick moved is seen in its new pose within 2 s.
  fusion_window_s: 2.0
  # A detection joins a track of its colour and type within 25 mm of the track's last
  # position: over ten times the 2 mm single-frame error, so a resting brick's noise never
  # breaks its track, and under the 32 mm between the centres of two touching bricks (two
  # stud pitches), so a still brick's detection is never taken by its neighbour's track. A
  # brick held or carried is compared in the TCP frame: the arm's 0.5 m/s (33 mm a frame at
  # 15 Hz) in free space does not count against the gate, only slip in the gripper does.
  track_gate_m: 0.025
  # A track unseen for 1 s ends: the forearm (about 0.1 m wide) crossing the camera's view of
  # a brick at the real UR5's 0.25 m/s hides it for about 0.4 s, so a hidden brick keeps its
  # track; a brick gone longer (taken away, knocked off) ends, and whatever stands there later
  # is a new track.
  track_timeout_s: 1.0
  # A brick not flagged as held is carried when it moves with the TCP; that is judged once the
  # TCP's motion would have moved a still brick 20 mm relative to the TCP: the two hypotheses
  # (still, moving with the TCP) are then 20 mm apart, and picking the nearer one errs only
  # when noise carries the brick half-way, 10 mm, 3.5 times the 2.8 mm error per axis of the
  # difference of two observations with 2 mm each.
  track_carry_motion_m: 0.02

# Replay's thresholds: the reference benchmark's per-brick test and its matching cost, then
# the frame rate and still-arm tests of phase inference, then every failure label's threshold.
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
  # Frames per second replay perceives (5 Hz): a brick rests still for seconds between the
  # steps that move it, and the 2 s fusion window still holds 10 views at 5 Hz, while a third of
  # a 15 Hz camera's frames keeps replay 10x faster than real time on two cores.
  frame_rate_hz: 5.0
  # The arm stands still while no joint moves more than 1e-6 rad between two joint-state
  # samples: a thousandth of the 1 mrad a contact move at 1 cm/s turns a joint per 8 ms sample,
  # so a minimum-jerk move is seen from its first few milliseconds, and above the float
  # rounding of a still arm's reported positions.
  still_joint_rad: 0.000001
  # The fingers stand still while the opening changes less than 0.01 mm between two samples:
  # the slowest finger motion (6 cm/s on the real 2F-85) moves 0.5 mm per 8 ms sample.
  still_gripper_m: 0.00001
  # Fingers that close to under 8 mm closed on nothing: the narrowest Duplo grasp is a 2x2
  # brick's 32 mm less the pads' few millimetres of compliance.
  empty_grasp_m: 0.008
  # A closure more than 2 mm off the brick's centre along the closing axis is off-centre: one
  # finger touches first and turns the brick (the reference error analysis), while the
  # perceived centre's error before the grasp is about 0.3 mm.
  grasp_offset_m: 0.002
  # A closure more than 2.5 mm above the brick's body centre is a high grasp point: the
  # planned grasp is at the centre's height, and 2.5 mm is an eighth of the 19.2 mm body,
  # where the pads' torque starts to pivot the brick.
  grasp_height_m: 0.0025
  # A brick tilted more than 2.5 degrees is not seated: seated, its studs hold it within about
  # 0.5 degrees, and 2.5 degrees lift a 2x2 brick's far edge by 1.4 mm.
  tilt_deg: 2.5
  # A brick whose lowest bottom corner stays more than 1.5 mm above its seat is not pressed
  # down: a seated Duplo brick's tubes grip the studs at full depth, and 1.5 mm is five times
  # the perceived height's error.
  seat_gap_m: 0.0015
  # The last assembly placement more than 1 mm off its target in xy, with the placements
  # before it drifting the same way by a steady step, is an accumulating offset (an inaccurate
  # stack), labelled where the drift starts: 1 mm is three times a fused pose's median xy
  # error (0.3 mm), above the largest single-brick error on the clean fixtures (0.84 mm).
  stack_offset_m: 0.001
  # The fingers narrowing by more than 0.3 mm while they carry a brick means it slid between
  # the pads: a held brick keeps the opening constant, and 0.3 mm is about one count of the
  # 2F-85's position register.
  slip_width_m: 0.0003
  # A closure on nothing more than 20 mm beyond the reach of the brick the step grasped in the
  # end (its half diagonal; without one, from every perceived brick's outline) aimed at no
  # brick at all (a perception error, e.g. a specular highlight taken for a brick); nearer, it
  # was aimed at that brick and missed it (a miss lands a finger's width, 15-20 mm, off it).
  phantom_clearance_m: 0.02
  # A brick of the structure that moves more than 10 mm while another is pressed on was
  # knocked off: a brick on its studs cannot move more than a stud's play (under 1 mm).
  knocked_m: 0.01
  # A step that stands still for 20 s without moving on has timed out: the slowest phase
  # of the real cell, perception, takes about 1.5 s.
  timeout_idle_s: 20.0
  # A connection is accurate when the upper brick sits within 1.5 mm (xy) of where the target
  # puts it relative to the lower one: the relative error of two clean placements as perceived
  # reaches 1.1 mm, and a Duplo stud's fit tolerates about 1 mm before the brick sits offset.
  connection_xy_m: 0.0015
  # ... and within 1.5 mm vertically (the seat gap of a brick not pressed down).
  connection_dz_m: 0.0015
  # ... and turned or tilted by at most 2.5 degrees relative to it (a tilted brick).
  connection_deg: 2.5
