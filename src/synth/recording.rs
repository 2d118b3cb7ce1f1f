//! From a simulated run to its MCAP recording: the workspace and camera the renderer draws,
//! one scene per camera frame, and every topic of `model::names` written in log-time order —
//! colour and aligned depth with their camera info, joint states, `/tf` (base → tool0 at the
//! joint-state rate), `/tf_static`, `/assembly/event`, and the truth on `/gt/bricks`,
//! `/gt/instances` (per rendered frame, `mono16`: the visible brick of every pixel, 0 none, k
//! the k-th brick of `/gt/bricks`) and `/gt/fault` — with the `target.yaml` attachment and the
//! `duplo` metadata record.
//!
//! Frames are rendered in batches on the rayon pool while the recorder compresses the previous
//! batch, so memory holds a batch, not the run.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use nalgebra::Isometry3;

use crate::model::names::{frames, topics};
use crate::model::pose::to_position_xyzw;
use crate::model::{Catalog, TargetSpec};
use crate::msg::duplo::{BrickState, BrickStateArray, Pose};
use crate::msg::typed::{Header, Image, JointState, TfMessage, TransformStamped};
use crate::robot::RobotModel;

use super::SynthError;
use super::camera::CameraModel;
use super::execute::{FrameRow, JointRow, RunStatus, Timeline};
use super::fault::Fault;
use super::layout::Layout;
use super::record::{PipelinedRecorder, Recorder, RecorderOptions};
use super::render::{DepthNoise, RenderConfig, RenderError, Renderer, RgbdFrame};
use super::run::{CameraSettings, GENERATOR_VERSION, RunConfig, Simulation, simulate};
use super::scene::{ArmView, BrickView, FrameScene, Glare, GripperView, Plate, Table, Workspace};

/// Frames rendered per batch.
const RENDER_BATCH: usize = 16;
/// Messages queued for the writer thread (about two batches of frames).
const WRITER_QUEUE: usize = 256;
/// Glare spot radius (a 2x2 brick's half width).
const GLARE_RADIUS_M: f64 = 0.016;
/// Camera tilt from the vertical, towards +x (the side away from the robot).
const CAMERA_TILT_RAD: f64 = 0.45;

/// Progress of the frames written (the trait lives in [`crate::progress`]).
pub use crate::progress::{NoProgress, Progress};

/// What a written run was.
#[derive(Debug, Clone, PartialEq)]
pub struct RunSummary {
    pub path: PathBuf,
    pub status: RunStatus,
    pub duration_s: f64,
    pub manipulation_s: f64,
    /// Steps of the executed plan.
    pub steps: usize,
    /// Camera frames recorded (0 without rendering).
    pub frames: usize,
    pub joint_states: usize,
    pub events: usize,
    pub faults: Vec<Fault>,
    pub bytes: u64,
}

impl std::fmt::Display for RunSummary {
    /// One line: status, steps, durations, message counts, the injected faults, size and file.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let faults: Vec<String> = self.faults.iter().map(Fault::to_string).collect();
        write!(
            f,
            "{}: {} steps, {:.1} s ({:.1} s manipulation), {} frames, {} joint states, {} events, faults [{}], {:.1} MB -> {}",
            self.status,
            self.steps,
            self.duration_s,
            self.manipulation_s,
            self.frames,
            self.joint_states,
            self.events,
            faults.join(", "),
            self.bytes as f64 / 1e6,
            self.path.display()
        )
    }
}

/// The table, plates and studs the renderer draws for a layout.
pub fn workspace(layout: &Layout) -> Workspace {
    let plate = |base_from_plate: Isometry3<f64>, grid: &super::layout::PlateGrid, rgb| Plate {
        base_from_plate,
        studs: grid.studs,
        grid_origin_m: grid.grid_origin_m,
        stud_pitch_m: layout.pitch_m,
        rgb,
    };
    Workspace {
        table: Table {
            top_z_m: 0.0,
            center_m: layout.workspace_centre_m,
            half_extent_m: [0.75, 0.75],
            rgb: super::scene::colors::TABLE_WOOD,
        },
        assembly_plate: plate(
            layout.base_from_assembly_plate,
            &layout.assembly_grid,
            super::scene::colors::PLATE_GREEN,
        ),
        pick_plate: plate(
            layout.base_from_pick_plate,
            &layout.pick_grid,
            super::scene::colors::PLATE_GREY,
        ),
    }
}

/// The plates' corners in `base`.
fn plate_corners(layout: &Layout) -> Vec<[f64; 3]> {
    let mut out = Vec::new();
    for (pose, grid) in [
        (layout.base_from_assembly_plate, layout.assembly_grid),
        (layout.base_from_pick_plate, layout.pick_grid),
    ] {
        for (i, j) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
            let x = grid.grid_origin_m[0] + (i * grid.studs[0]) as f64 * layout.pitch_m;
            let y = grid.grid_origin_m[1] + (j * grid.studs[1]) as f64 * layout.pitch_m;
            let p = pose * nalgebra::Point3::new(x, y, 0.0);
            out.push([p.x, p.y, p.z]);
        }
    }
    out
}

/// A fixed camera over the workspace: looking at the plates' centre from above and beyond
/// (tilted [`CAMERA_TILT_RAD`] from the vertical), far enough that both plates fill the view
/// with a margin.
pub fn camera(
    layout: &Layout,
    width: u32,
    height: u32,
    rate_hz: f64,
) -> Result<CameraModel, SynthError> {
    let corners = plate_corners(layout);
    let (mut lo, mut hi) = ([f64::MAX; 2], [f64::MIN; 2]);
    for c in &corners {
        for a in 0..2 {
            lo[a] = lo[a].min(c[a]);
            hi[a] = hi[a].max(c[a]);
        }
    }
    let centre = [(lo[0] + hi[0]) / 2.0, (lo[1] + hi[1]) / 2.0, 0.0];
    let probe = CameraModel::d435(width, height, rate_hz, Isometry3::identity())
        .map_err(RenderError::from)?
        .intrinsics;
    let half_fov_x = (probe.cx / probe.fx).atan();
    let half_fov_y = (probe.cy / probe.fy).atan();
    // Image x runs along base y, image y along base x (foreshortened by the tilt).
    let need_x = ((hi[1] - lo[1]) / 2.0 + 0.06) / half_fov_x.tan();
    let need_y = ((hi[0] - lo[0]) / 2.0 * CAMERA_TILT_RAD.cos() + 0.06) / half_fov_y.tan();
    let distance = need_x.max(need_y).max(0.55);
    let eye = [
        centre[0] + distance * CAMERA_TILT_RAD.sin(),
        centre[1],
        distance * CAMERA_TILT_RAD.cos(),
    ];
    Ok(
        CameraModel::d435(width, height, rate_hz, CameraModel::look_at(eye, centre))
            .map_err(RenderError::from)?,
    )
}

/// The camera of a run: [`camera`] at the settings' size and rate, moved by their shift and
/// tilt (none by default). Its pose is what `/tf_static` records and what the renderer draws.
pub fn run_camera(layout: &Layout, settings: &CameraSettings) -> Result<CameraModel, SynthError> {
    let cam = camera(layout, settings.width, settings.height, settings.rate_hz)?
        .moved(settings.shift_m, settings.tilt_rad);
    cam.validate().map_err(RenderError::from)?;
    Ok(cam)
}

/// The scene of one frame: every brick where it is, the arm, the gripper, any glare.
fn frame_scene(
    frame: &FrameRow,
    spec: &TargetSpec,
    catalog: &Catalog,
    robot: RobotModel,
) -> FrameScene {
    let bricks = frame
        .bricks
        .iter()
        .zip(&spec.bricks)
        .map(|(b, s)| BrickView {
            studs: s.studs,
            stud_pitch_m: spec.stud_pitch_m,
            height_m: s.height_m,
            rgb: catalog
                .palette
                .get(&s.color)
                .copied()
                .unwrap_or([200, 200, 200]),
            base_from_body: b.base_from_body,
        })
        .collect();
    FrameScene {
        bricks,
        arm: Some(ArmView {
            robot,
            q_rad: frame.arm_q_rad.clone(),
        }),
        gripper: Some(GripperView {
            model: robot.gripper(),
            base_from_tcp: frame.base_from_tcp,
            opening_m: frame.opening_m,
        }),
        glare: frame
            .glare
            .iter()
            .map(|&p| Glare {
                base_point_m: p,
                radius_m: GLARE_RADIUS_M,
            })
            .collect(),
    }
}

fn pose_of(p: &Isometry3<f64>) -> Pose {
    let (position, orientation) = to_position_xyzw(p);
    Pose {
        position,
        orientation,
    }
}

/// The images of one rendered frame, all stamped `t_ns` in the camera frame.
struct FrameImages {
    color: Image,
    depth: Image,
    /// `/gt/instances`.
    instances: Image,
}

/// A little-endian 16-bit image (`16UC1` depth, `mono16` instance ids) of `f`'s size.
fn u16_image(t_ns: i64, f: &RgbdFrame, encoding: &str, values: &[u16]) -> Image {
    Image {
        header: Header::new(t_ns, frames::CAMERA),
        height: f.height,
        width: f.width,
        encoding: encoding.into(),
        is_bigendian: false,
        step: 2 * f.width,
        data: values.iter().flat_map(|d| d.to_le_bytes()).collect(),
    }
}

/// The colour, aligned-depth and instance images of one rendered frame.
fn frame_images(t_ns: i64, f: RgbdFrame) -> FrameImages {
    let depth = u16_image(t_ns, &f, "16UC1", &f.depth_mm);
    let instances = u16_image(t_ns, &f, "mono16", &f.instance);
    FrameImages {
        color: Image {
            header: Header::new(t_ns, frames::CAMERA),
            height: f.height,
            width: f.width,
            encoding: "rgb8".into(),
            is_bigendian: false,
            step: 3 * f.width,
            data: f.rgb,
        },
        depth,
        instances,
    }
}

fn joint_state(row: &JointRow, prev: Option<&JointRow>, names: &[String]) -> JointState {
    let velocity = match prev {
        Some(p) => {
            let dt = (row.t_ns - p.t_ns) as f64 / 1e9;
            row.position
                .iter()
                .zip(&p.position)
                .map(|(a, b)| if dt > 0.0 { (a - b) / dt } else { 0.0 })
                .collect()
        }
        None => vec![0.0; row.position.len()],
    };
    JointState {
        header: Header::new(row.t_ns, ""),
        name: names.to_vec(),
        position: row.position.clone(),
        velocity,
        effort: Vec::new(),
    }
}

fn gt_bricks(frame: &FrameRow, spec: &TargetSpec) -> BrickStateArray {
    BrickStateArray {
        header: Header::new(frame.t_ns, frames::BASE),
        bricks: frame
            .bricks
            .iter()
            .zip(&spec.bricks)
            .map(|(b, s)| BrickState {
                name: s.name.clone(),
                brick_type: s.type_name.clone(),
                color: s.color.clone(),
                pose: pose_of(&b.base_from_body),
                attached_to: b.attached.name().to_string(),
            })
            .collect(),
    }
}

/// The metadata's `camera`: `WxH@RHz`, followed by ` shift X Y Z m tilt D deg` when the
/// camera is moved (shift in its optical frame, tilt in degrees to 3 decimals); no commas, so
/// that `inspect`'s `key=value, ...` line stays readable.
fn camera_metadata(c: &CameraSettings) -> String {
    let mut text = format!("{}x{}@{}Hz", c.width, c.height, c.rate_hz);
    if c.is_moved() {
        let [x, y, z] = c.shift_m;
        let tilt_deg = (c.tilt_rad.to_degrees() * 1000.0).round() / 1000.0;
        text.push_str(&format!(" shift {x} {y} {z} m tilt {tilt_deg} deg"));
    }
    text
}

/// The `duplo` metadata record.
fn metadata(config: &RunConfig, sim: &Simulation) -> BTreeMap<String, String> {
    let faults: Vec<String> = sim.faults.iter().map(Fault::to_string).collect();
    let mut m = BTreeMap::new();
    m.insert("robot".into(), config.robot.name().into());
    m.insert(
        "tier".into(),
        config.tier.map(|t| t.to_string()).unwrap_or_default(),
    );
    m.insert("profile".into(), config.profile.name.into());
    m.insert("seed".into(), config.seed.to_string());
    m.insert("spec".into(), config.spec_name.clone());
    m.insert("faults".into(), faults.join(" "));
    m.insert(
        "generator".into(),
        format!("duplo-batch synth {GENERATOR_VERSION}"),
    );
    let camera = if config.render {
        camera_metadata(&config.camera)
    } else {
        "none".to_string()
    };
    m.insert("camera".into(), camera);
    m.insert("status".into(), sim.timeline.status.name().into());
    m.insert("reason".into(), sim.timeline.status.reason().into());
    m
}

/// The QoS a publisher offers, as rosbag2 (Humble) records it in the channel metadata
/// `offered_qos_profiles`: rmw enum values (history 1 keep_last; reliability 1 reliable;
/// durability 1 transient_local, 2 volatile; liveliness 1 automatic), infinite durations.
fn offered_qos(depth: u32, transient_local: bool) -> String {
    const INFINITE: &str = "\n    sec: 9223372036\n    nsec: 854775807";
    format!(
        "- history: 1\n  depth: {depth}\n  reliability: 1\n  durability: {}\n  deadline:{INFINITE}\n  lifespan:{INFINITE}\n  liveliness: 1\n  liveliness_lease_duration:{INFINITE}\n  avoid_ros_namespace_conventions: false",
        if transient_local { 1 } else { 2 }
    )
}

/// Channel metadata of every topic: `/tf_static` latched (transient local, depth 1), as
/// tf2_ros's static broadcaster offers it, so that `ros2 bag play` serves it to late
/// subscribers; the rest reliable and volatile.
fn qos_metadata() -> BTreeMap<String, BTreeMap<String, String>> {
    let all = [
        topics::COLOR,
        topics::COLOR_INFO,
        topics::DEPTH,
        topics::DEPTH_INFO,
        topics::JOINT_STATES,
        topics::TF,
        topics::TF_STATIC,
        topics::EVENT,
        topics::GT_BRICKS,
        topics::GT_INSTANCES,
        topics::GT_FAULT,
    ];
    all.iter()
        .map(|&topic| {
            let qos = if topic == topics::TF_STATIC {
                offered_qos(1, true)
            } else {
                offered_qos(if topic == topics::TF { 100 } else { 10 }, false)
            };
            (
                topic.to_string(),
                BTreeMap::from([("offered_qos_profiles".to_string(), qos)]),
            )
        })
        .collect()
}

/// A message of the merged stream, in log-time order.
#[derive(Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
enum Item {
    Joint(usize),
    Frame(usize),
    Event(usize),
    Fault(usize),
}

fn merged_order(t: &Timeline) -> Vec<(i64, Item)> {
    let mut items: Vec<(i64, Item)> =
        Vec::with_capacity(t.joints.len() + t.frames.len() + t.events.len());
    items.extend(
        t.faults
            .iter()
            .enumerate()
            .map(|(i, f)| (f.stamp_nanos, Item::Fault(i))),
    );
    items.extend(
        t.events
            .iter()
            .enumerate()
            .map(|(i, e)| (e.stamp_nanos, Item::Event(i))),
    );
    items.extend(
        t.joints
            .iter()
            .enumerate()
            .map(|(i, j)| (j.t_ns, Item::Joint(i))),
    );
    items.extend(
        t.frames
            .iter()
            .enumerate()
            .map(|(i, f)| (f.t_ns, Item::Frame(i))),
    );
    items.sort_by_key(|&(t, item)| (t, item));
    items
}

/// Writes a simulated run as MCAP at `path`.
pub fn write_recording(
    config: &RunConfig,
    sim: &Simulation,
    catalog: &Catalog,
    path: &Path,
    progress: &dyn Progress,
) -> Result<RunSummary, SynthError> {
    let t = &sim.timeline;
    let cam = run_camera(&sim.layout, &config.camera)?;
    let ws = workspace(&sim.layout);
    let render_cfg = RenderConfig {
        specular: config.camera.specular,
        depth_noise: if config.camera.depth_noise {
            DepthNoise::default()
        } else {
            DepthNoise::off()
        },
        seed: config.seed,
    };
    let renderer = if config.render {
        Some(Renderer::new(&ws, &cam, &render_cfg)?)
    } else {
        None
    };
    let mut rec = PipelinedRecorder::spawn(
        Recorder::create(
            path,
            &RecorderOptions {
                zstd_level: config.zstd_level,
                channel_metadata: qos_metadata(),
                ..RecorderOptions::default()
            },
        )?,
        WRITER_QUEUE,
    )?;
    rec.attachment(
        "target.yaml",
        "application/yaml",
        t.start_ns,
        config.spec_yaml.as_bytes(),
    )?;
    rec.metadata("duplo", &metadata(config, sim))?;
    let statics = TfMessage {
        transforms: vec![
            TransformStamped::from_pose(
                t.start_ns,
                frames::BASE,
                frames::CAMERA,
                &cam.base_from_optical,
            ),
            TransformStamped::from_pose(
                t.start_ns,
                frames::BASE,
                frames::ASSEMBLY_PLATE,
                &sim.layout.base_from_assembly_plate,
            ),
            TransformStamped::from_pose(
                t.start_ns,
                frames::BASE,
                frames::PICK_PLATE,
                &sim.layout.base_from_pick_plate,
            ),
        ],
    };
    rec.write(topics::TF_STATIC, t.start_ns, &statics)?;
    progress.start(
        t.frames.len() as u64,
        if config.render {
            "rendering"
        } else {
            "recording"
        },
    );
    let mut rendered: std::collections::VecDeque<RgbdFrame> = Default::default();
    let mut next_to_render = 0usize;
    for (t_ns, item) in merged_order(t) {
        match item {
            Item::Joint(i) => {
                let row = &t.joints[i];
                let prev = i.checked_sub(1).map(|p| &t.joints[p]);
                rec.write(
                    topics::JOINT_STATES,
                    t_ns,
                    &joint_state(row, prev, &t.joint_names),
                )?;
                let tf = TfMessage {
                    transforms: vec![TransformStamped::from_pose(
                        t_ns,
                        frames::BASE,
                        frames::TOOL0,
                        &row.base_from_tool0,
                    )],
                };
                rec.write(topics::TF, t_ns, &tf)?;
            }
            Item::Frame(i) => {
                let mut instances = None;
                if let Some(renderer) = &renderer {
                    if rendered.is_empty() {
                        let end = (next_to_render + RENDER_BATCH).min(t.frames.len());
                        let scenes: Vec<FrameScene> = t.frames[next_to_render..end]
                            .iter()
                            .map(|f| frame_scene(f, &config.spec, catalog, config.robot))
                            .collect();
                        rendered.extend(renderer.render_many(&scenes, next_to_render as u64)?);
                        next_to_render = end;
                    }
                    let Some(frame) = rendered.pop_front() else {
                        return Err(SynthError::Config(format!("frame {i} was not rendered")));
                    };
                    let images = frame_images(t_ns, frame);
                    let info = cam
                        .intrinsics
                        .camera_info(Header::new(t_ns, frames::CAMERA));
                    rec.write(topics::COLOR, t_ns, &images.color)?;
                    rec.write(topics::COLOR_INFO, t_ns, &info)?;
                    rec.write(topics::DEPTH, t_ns, &images.depth)?;
                    rec.write(topics::DEPTH_INFO, t_ns, &info)?;
                    instances = Some(images.instances);
                }
                rec.write(
                    topics::GT_BRICKS,
                    t_ns,
                    &gt_bricks(&t.frames[i], &config.spec),
                )?;
                if let Some(instances) = &instances {
                    rec.write(topics::GT_INSTANCES, t_ns, instances)?;
                }
                progress.advance(1);
            }
            Item::Event(i) => rec.write(topics::EVENT, t_ns, &t.events[i])?,
            Item::Fault(i) => rec.write(topics::GT_FAULT, t_ns, &t.faults[i])?,
        }
    }
    let written = rec.finish()?;
    progress.finish();
    Ok(RunSummary {
        path: path.to_path_buf(),
        status: t.status.clone(),
        duration_s: (t.end_ns - t.start_ns) as f64 / 1e9,
        manipulation_s: t.manipulation_s,
        steps: sim.actions.len(),
        frames: if config.render { t.frames.len() } else { 0 },
        joint_states: t.joints.len(),
        events: t.events.len(),
        faults: sim.faults.clone(),
        bytes: written.bytes,
    })
}

/// Simulates and writes one run.
pub fn synthesize(
    config: &RunConfig,
    catalog: &Catalog,
    path: &Path,
    progress: &dyn Progress,
) -> Result<RunSummary, SynthError> {
    let sim = simulate(config)?;
    write_recording(config, &sim, catalog, path, progress)
}
