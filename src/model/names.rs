//! The names every stage agrees on: the topics a run is recorded on and the TF frames its poses
//! are given in (`docs/architecture.md`, "Frames and units"). Synth writes them, ingest-side
//! stages (perception, replay) read them as defaults that a pipeline file can override.

/// Topics of a recorded run (the defaults of the Intel RealSense ROS driver and ros2_control).
pub mod topics {
    pub const COLOR: &str = "/camera/color/image_raw";
    pub const COLOR_INFO: &str = "/camera/color/camera_info";
    pub const DEPTH: &str = "/camera/aligned_depth_to_color/image_raw";
    pub const DEPTH_INFO: &str = "/camera/aligned_depth_to_color/camera_info";
    pub const JOINT_STATES: &str = "/joint_states";
    pub const TF: &str = "/tf";
    pub const TF_STATIC: &str = "/tf_static";
    pub const EVENT: &str = "/assembly/event";
    pub const GT_BRICKS: &str = "/gt/bricks";
    pub const GT_FAULT: &str = "/gt/fault";
    /// Per camera frame (the colour image's stamp and frame): `mono16`, the visible instance id
    /// of every pixel (0 none, k the k-th brick of the same frame's `/gt/bricks`).
    pub const GT_INSTANCES: &str = "/gt/instances";
}

/// TF frame names: `base` (z up, table top at z = 0), the flange, the camera optical frame
/// (z forward, x right, y down) and the two plates.
pub mod frames {
    pub const BASE: &str = "base";
    pub const TOOL0: &str = "tool0";
    pub const CAMERA: &str = "camera_color_optical_frame";
    pub const ASSEMBLY_PLATE: &str = "assembly_plate";
    pub const PICK_PLATE: &str = "pick_plate";
}
