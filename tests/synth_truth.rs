//! A synth recording's truth against its own images, as the real binary writes them (the
//! reference 7-brick run at 320x240, 2 Hz, noise-free depth):
//! - `/gt/instances` is one `mono16` little-endian image per colour frame, with its stamp and
//!   frame; every pixel with id k, back-projected with the depth through the recorded camera
//!   (`/tf_static`, `camera_info`), lies on brick k's box from the same frame's `/gt/bricks`,
//!   no pixel with id 0 lies inside a brick, and every brick shows in the first frame;
//! - `--camera-shift` / `--camera-tilt` move the camera `/tf_static` records by exactly that
//!   (in its own frame), the renderer draws from the moved camera, and both plates stay in
//!   view.

use std::path::Path;
use std::process::Command;

use duplo_batch::ingest::{self, OpenOptions, ReadFilter, Recording};
use duplo_batch::model::camera::PinholeCamera;
use duplo_batch::model::pose::rot_x;
use duplo_batch::model::{Catalog, TargetSpec};
use duplo_batch::msg::typed::{CameraInfo, Image, TfMessage};
use duplo_batch::msg::{BrickStateArray, TypedMessage, WireFormat};
use duplo_batch::synth::recording::workspace;
use duplo_batch::synth::run::{RunConfig, simulate};
use duplo_batch::synth::scene::{Plate, STUD_HEIGHT_M};
use nalgebra::{Isometry3, Point3, Quaternion, Translation3, UnitQuaternion};

/// Runs `synth` (reference spec, seed 0, 320x240 at 2 Hz, noise-free depth) with `extra` into
/// `out` and opens the recording.
fn synth(extra: &[&str], out: &Path) -> Recording {
    let o = Command::new(env!("CARGO_BIN_EXE_duplo-batch"))
        .args([
            "synth",
            "--width",
            "320",
            "--height",
            "240",
            "--rate",
            "2",
            "--no-depth-noise",
            "--quiet",
        ])
        .args(extra)
        .arg("-o")
        .arg(out)
        .output()
        .expect("the binary runs");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    ingest::open(out, &OpenOptions { strict: true }).unwrap()
}

/// Every message of `topic` with its log time.
fn read<T: TypedMessage>(rec: &Recording, topic: &str) -> Vec<(i64, T)> {
    let filter = ReadFilter {
        topics: vec![topic.to_string()],
        ..ReadFilter::default()
    };
    rec.messages(&filter)
        .map(|m| {
            let m = m.unwrap();
            (m.log_time_ns, T::decode(&m.data, WireFormat::Cdr).unwrap())
        })
        .collect()
}

fn pose(translation: [f64; 3], xyzw: [f64; 4]) -> Isometry3<f64> {
    let [x, y, z, w] = xyzw;
    Isometry3::from_parts(
        Translation3::from(translation),
        UnitQuaternion::from_quaternion(Quaternion::new(w, x, y, z)),
    )
}

/// `base_from_child` of a `/tf_static` child frame.
fn static_pose(rec: &Recording, child: &str) -> Isometry3<f64> {
    let (_, tf) = &read::<TfMessage>(rec, "/tf_static")[0];
    let t = tf
        .transforms
        .iter()
        .find(|t| t.child_frame_id == child)
        .unwrap_or_else(|| panic!("{child} on /tf_static"));
    assert_eq!(t.header.frame_id, "base");
    pose(t.translation, t.rotation)
}

/// The recorded camera: intrinsics from the first `camera_info`, pose from `/tf_static`.
fn recorded_camera(rec: &Recording) -> (PinholeCamera, Isometry3<f64>) {
    let (_, info) = &read::<CameraInfo>(rec, "/camera/color/camera_info")[0];
    (
        PinholeCamera::from_camera_info(info).unwrap(),
        static_pose(rec, "camera_color_optical_frame"),
    )
}

/// The 16-bit little-endian values of an image.
fn u16_le(img: &Image) -> Vec<u16> {
    img.data
        .chunks_exact(2)
        .map(|b| u16::from_le_bytes([b[0], b[1]]))
        .collect()
}

/// The base point seen at pixel `i` (row-major) with depth `mm`; `None` without depth.
fn back_project(
    k: &PinholeCamera,
    base_from_optical: &Isometry3<f64>,
    i: usize,
    mm: u16,
) -> Option<Point3<f64>> {
    let w = k.width as usize;
    let uv = [(i % w) as f64, (i / w) as f64];
    (mm > 0).then(|| base_from_optical * Point3::from(k.back_project(uv, f64::from(mm) / 1e3)))
}

/// A brick as `/gt/bricks` places it, its size from the spec.
struct BrickBox {
    base_from_body: Isometry3<f64>,
    half_m: [f64; 3],
}

impl BrickBox {
    /// Whether `p` lies in the body grown by `grow_m` (negative: shrunk), studs included on
    /// top when `with_studs`.
    fn contains(&self, p: &Point3<f64>, grow_m: f64, with_studs: bool) -> bool {
        let q = self.base_from_body.inverse_transform_point(p);
        let [hx, hy, hz] = self.half_m;
        let top = hz + if with_studs { STUD_HEIGHT_M } else { 0.0 } + grow_m;
        q.x.abs() <= hx + grow_m && q.y.abs() <= hy + grow_m && q.z >= -hz - grow_m && q.z <= top
    }
}

fn reference_spec() -> TargetSpec {
    TargetSpec::from_yaml(duplo_batch::REFERENCE_7_YAML, Catalog::embedded()).unwrap()
}

#[test]
fn instance_images_show_the_bricks_of_gt_bricks_where_the_depth_puts_them() {
    let dir = tempfile::tempdir().unwrap();
    let rec = synth(&[], &dir.path().join("run.mcap"));
    let spec = reference_spec();
    let (k, base_from_optical) = recorded_camera(&rec);
    let colors = read::<Image>(&rec, "/camera/color/image_raw");
    let depths = read::<Image>(&rec, "/camera/aligned_depth_to_color/image_raw");
    let instances = read::<Image>(&rec, "/gt/instances");
    let truth = read::<BrickStateArray>(&rec, "/gt/bricks");
    assert!(colors.len() > 100, "{} frames", colors.len());
    assert_eq!(
        (instances.len(), depths.len(), truth.len()),
        (colors.len(), colors.len(), colors.len())
    );
    let (mut on_brick, mut first_frame_ids) = (0usize, Vec::new());
    for (f, (((t, color), (_, depth)), ((t_ids, ids), (_, bricks)))) in colors
        .iter()
        .zip(&depths)
        .zip(instances.iter().zip(&truth))
        .enumerate()
    {
        // One instance image per colour frame: same log time, stamp and frame, mono16 LE.
        assert_eq!(t_ids, t, "frame {f}");
        assert_eq!(ids.header, color.header, "frame {f}");
        assert_eq!(
            (
                ids.encoding.as_str(),
                ids.is_bigendian,
                ids.width,
                ids.height
            ),
            ("mono16", false, 320, 240)
        );
        assert_eq!((ids.step, ids.data.len()), (640, 640 * 240));
        let boxes: Vec<BrickBox> = bricks
            .bricks
            .iter()
            .zip(&spec.bricks)
            .map(|(b, s)| {
                assert_eq!(b.name, s.name, "/gt/bricks in spec order");
                BrickBox {
                    base_from_body: pose(b.pose.position, b.pose.orientation),
                    half_m: [
                        0.5 * f64::from(s.studs[0]) * spec.stud_pitch_m,
                        0.5 * f64::from(s.studs[1]) * spec.stud_pitch_m,
                        0.5 * s.height_m,
                    ],
                }
            })
            .collect();
        let id_of = u16_le(ids);
        for (i, (&id, &mm)) in id_of.iter().zip(&u16_le(depth)).enumerate() {
            let id = usize::from(id);
            assert!(id <= boxes.len(), "frame {f} pixel {i}: id {id}");
            let Some(p) = back_project(&k, &base_from_optical, i, mm) else {
                assert_eq!(id, 0, "frame {f} pixel {i}: a brick without depth");
                continue;
            };
            if id > 0 {
                // Within 2 mm: the depth is rounded to 1 mm.
                assert!(
                    boxes[id - 1].contains(&p, 0.002, true),
                    "frame {f} pixel {i}: id {id} at {p} is off {}",
                    bricks.bricks[id - 1].name
                );
                on_brick += 1;
            } else {
                let inside = boxes.iter().position(|b| b.contains(&p, -0.002, false));
                assert_eq!(inside, None, "frame {f} pixel {i}: id 0 at {p} in a brick");
            }
        }
        if f == 0 {
            first_frame_ids = id_of;
        }
    }
    assert!(on_brick > 10_000, "{on_brick} brick pixels over the run");
    // At the start every brick waits on the pick plate, in view: each shows its id.
    for (k, b) in spec.bricks.iter().enumerate() {
        let id = u16::try_from(k + 1).unwrap();
        let n = first_frame_ids.iter().filter(|&&x| x == id).count();
        assert!(n >= 30, "{} shows {n} px in the first frame", b.name);
    }
}

/// Of `plate`'s stud tops, in the first frame of `rec` seen through (`k`, `base_from_optical`):
/// how many project into the image, and how many of those that show no brick have the depth
/// of the stud top there (within 3 mm).
fn stud_tops_seen(
    rec: &Recording,
    plate: &Plate,
    k: &PinholeCamera,
    base_from_optical: &Isometry3<f64>,
) -> (usize, usize, usize) {
    let (_, depth) = &read::<Image>(rec, "/camera/aligned_depth_to_color/image_raw")[0];
    let (_, ids) = &read::<Image>(rec, "/gt/instances")[0];
    let (depth, ids) = (u16_le(depth), u16_le(ids));
    let (mut in_view, mut bare, mut matched) = (0, 0, 0);
    for i in 0..plate.studs[0] {
        for j in 0..plate.studs[1] {
            let [x, y] = plate.cell_center_m(i, j);
            let top = plate.base_from_plate * Point3::new(x, y, STUD_HEIGHT_M);
            let p = base_from_optical.inverse_transform_point(&top);
            let Some([u, v]) = k.project([p.x, p.y, p.z]).and_then(|uv| k.pixel_at(uv)) else {
                continue;
            };
            in_view += 1;
            let at = v as usize * k.width as usize + u as usize;
            if ids[at] != 0 {
                continue;
            }
            bare += 1;
            if (f64::from(depth[at]) - 1e3 * p.z).abs() <= 3.0 {
                matched += 1;
            }
        }
    }
    (in_view, bare, matched)
}

#[test]
fn a_moved_and_tilted_camera_is_recorded_and_rendered_with_the_plates_in_view() {
    let dir = tempfile::tempdir().unwrap();
    let fixed = synth(&[], &dir.path().join("fixed.mcap"));
    let moved = synth(
        &["--camera-shift", "0.1,-0.05,0", "--camera-tilt", "10"],
        &dir.path().join("moved.mcap"),
    );
    // /tf_static: the fixed pose, moved 0.1 m right and 0.05 m up in the camera's own frame,
    // then pitched up 10° about its own x axis.
    let (k, base_from_fixed) = recorded_camera(&fixed);
    let (k_moved, base_from_moved) = recorded_camera(&moved);
    assert_eq!(k_moved, k);
    let want = base_from_fixed
        * Isometry3::translation(0.1, -0.05, 0.0)
        * Isometry3::from_parts(Translation3::identity(), rot_x(10f64.to_radians()));
    assert!(
        (base_from_moved.translation.vector - want.translation.vector).norm() < 1e-9,
        "{base_from_moved} vs {want}"
    );
    assert!(base_from_moved.rotation.angle_to(&want.rotation) < 1e-9);
    let eye_moved =
        (base_from_moved.translation.vector - base_from_fixed.translation.vector).norm();
    assert!((eye_moved - 0.05f64.hypot(0.1)).abs() < 1e-9);
    let meta = moved.metadata().iter().find(|m| m.name == "duplo").unwrap();
    assert_eq!(
        meta.entries["camera"],
        "320x240@2Hz shift 0.1 -0.05 0 m tilt 10 deg"
    );
    // The plates where the run put them (the layout of the same inputs; the recording agrees).
    let mut config = RunConfig::new(
        reference_spec(),
        duplo_batch::REFERENCE_7_YAML.to_string(),
        "reference-7".into(),
    );
    config.render = false;
    let ws = workspace(&simulate(&config).unwrap().layout);
    for (name, plate) in [
        ("assembly_plate", &ws.assembly_plate),
        ("pick_plate", &ws.pick_plate),
    ] {
        let recorded = static_pose(&moved, name);
        assert!(
            (recorded.translation.vector - plate.base_from_plate.translation.vector).norm() < 1e-9
        );
        // Rendered from the moved camera: most stud tops stay in view (all of them from the
        // fixed camera; 82 of 120 and 375 of 483 here, the tilt turning the view away from the
        // near edge), and where no brick stands on them the depth is theirs as the moved camera
        // sees them, not as the fixed one would.
        let cells = (plate.studs[0] * plate.studs[1]) as usize;
        let (all, _, _) = stud_tops_seen(&fixed, plate, &k, &base_from_fixed);
        assert_eq!(all, cells, "{name}: the fixed camera sees every stud");
        let (in_view, bare, matched) = stud_tops_seen(&moved, plate, &k, &base_from_moved);
        assert!(
            in_view * 10 >= cells * 6,
            "{name}: {in_view} of {cells} in view"
        );
        assert!(bare * 2 >= in_view, "{name}: {bare} of {in_view} bare");
        assert!(
            matched * 100 >= bare * 95,
            "{name}: {matched} of {bare} at depth"
        );
        let (_, bare_fixed, matched_fixed) = stud_tops_seen(&moved, plate, &k, &base_from_fixed);
        assert!(
            matched_fixed * 10 < bare_fixed,
            "{name}: {matched_fixed} of {bare_fixed} match the fixed camera"
        );
    }
}
