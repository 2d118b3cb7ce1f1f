//! The z-buffer rasteriser.
//!
//! This module owns [`Framebuffer`] (colour, optical-z depth in metres — what a RealSense
//! reports, z, not ray length — the cosine of the incidence angle the depth noise needs, and
//! the instance id of the surface seen, written with the colour under the same z-test) and
//! [`draw_triangles`]: back-face culling by the face normal, clipping against the near
//! plane [`NEAR_M`], projection, a scan of each row's span inside the triangle with incremental
//! edge functions and perspective-correct depth (1/z is affine in screen space, so planar faces
//! get exact z). Pixels are sampled at their centres, which sit at integer coordinates (OpenCV
//! convention). Shading is Lambert with one fixed directional light plus ambient: flat faces by
//! their face normal, curved surfaces (triangles with vertex normals) per pixel by the
//! perspective-correct interpolation of their vertex normals, so a cylinder darkens smoothly
//! towards its silhouette with no facets. Shiny materials get a per-pixel Blinn-Phong highlight
//! when specular rendering is on.

use nalgebra::Vector3;

use super::mesh::Triangle;

/// Near clipping plane (m, optical z). Nearer than any camera can measure.
pub const NEAR_M: f32 = 0.01;
/// Ambient share of the shading.
pub const AMBIENT: f32 = 0.35;
/// Diffuse share of the shading.
pub const DIFFUSE: f32 = 0.65;
/// Strength of the Blinn-Phong highlight (fraction of full white).
pub const SPECULAR: f32 = 0.45;
/// Light direction in the base frame (towards the light): from above, a little from +x.
pub const LIGHT_IN_BASE: [f64; 3] = [0.35, 0.15, 1.0];

/// Colour, depth, incidence and instance id per pixel, row-major.
#[derive(Debug, Clone, PartialEq)]
pub struct Framebuffer {
    pub width: usize,
    pub height: usize,
    pub rgb: Vec<u8>,
    /// Optical z (m); `f32::INFINITY` where nothing was drawn.
    pub depth_m: Vec<f32>,
    /// |cos| of the angle between the surface normal and the viewing ray (1 = head-on).
    pub cos_incidence: Vec<f32>,
    /// [`Triangle::instance`] of the nearest surface; 0 where nothing was drawn.
    pub instance: Vec<u16>,
}

impl Framebuffer {
    /// An empty buffer showing `background` with no depth.
    pub fn new(width: usize, height: usize, background: [u8; 3]) -> Self {
        let n = width * height;
        let mut rgb = Vec::with_capacity(3 * n);
        for _ in 0..n {
            rgb.extend_from_slice(&background);
        }
        Framebuffer {
            width,
            height,
            rgb,
            depth_m: vec![f32::INFINITY; n],
            cos_incidence: vec![0.0; n],
            instance: vec![0; n],
        }
    }
}

/// Camera intrinsics and lighting as the inner loop wants them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct View {
    pub fx: f32,
    pub fy: f32,
    pub cx: f32,
    pub cy: f32,
    /// Unit vector towards the light, optical frame.
    pub light: Vector3<f32>,
    pub specular: bool,
}

/// A screen-space vertex: pixel coordinates, 1/z and the shading normal (optical frame).
#[derive(Debug, Clone, Copy)]
struct ScreenVertex {
    x: f32,
    y: f32,
    inv_z: f32,
    normal: Vector3<f32>,
}

/// Draws every triangle into `fb` with the z-test.
pub fn draw_triangles(fb: &mut Framebuffer, triangles: &[Triangle], view: &View) {
    for tri in triangles {
        draw_triangle(fb, tri, view);
    }
}

fn draw_triangle(fb: &mut Framebuffer, tri: &Triangle, view: &View) {
    // The camera sits at the origin: the face is seen only from its front side.
    if tri.normal.dot(&tri.p[0]) >= 0.0 {
        return;
    }
    let normals = tri.vertex_normals.unwrap_or([tri.normal; 3]);
    let mut clipped = [(Vector3::zeros(), Vector3::zeros()); 4];
    let count = clip_near(&tri.p, &normals, &mut clipped);
    if count < 3 {
        return;
    }
    let shade = FaceShade::new(tri, view);
    let project = |(p, n): &(Vector3<f32>, Vector3<f32>)| ScreenVertex {
        x: view.fx * p.x / p.z + view.cx,
        y: view.fy * p.y / p.z + view.cy,
        inv_z: 1.0 / p.z,
        normal: *n,
    };
    let v0 = project(&clipped[0]);
    for k in 1..count - 1 {
        let tri_screen = [v0, project(&clipped[k]), project(&clipped[k + 1])];
        raster_screen_triangle(fb, tri_screen, &shade, view);
    }
}

/// Sutherland–Hodgman against z >= [`NEAR_M`], carrying each vertex's normal along: writes 0,
/// 3 or 4 (point, normal) pairs, returns how many.
fn clip_near(
    p: &[Vector3<f32>; 3],
    n: &[Vector3<f32>; 3],
    out: &mut [(Vector3<f32>, Vector3<f32>); 4],
) -> usize {
    let mut count = 0;
    for i in 0..3 {
        let j = (i + 1) % 3;
        let (a, b) = (p[i], p[j]);
        let a_in = a.z >= NEAR_M;
        let b_in = b.z >= NEAR_M;
        if a_in {
            out[count] = (a, n[i]);
            count += 1;
        }
        if a_in != b_in && count < 4 {
            let t = (NEAR_M - a.z) / (b.z - a.z);
            out[count] = (a + (b - a) * t, n[i] + (n[j] - n[i]) * t);
            count += 1;
        }
    }
    count
}

/// Per-face shading constants.
struct FaceShade {
    /// Material colour (0–255).
    rgb: [f32; 3],
    /// Colour after ambient + Lambert by the face normal (flat faces).
    lit: [f32; 3],
    normal: Vector3<f32>,
    smooth: bool,
    shiny: bool,
    instance: u16,
}

impl FaceShade {
    fn new(tri: &Triangle, view: &View) -> Self {
        let rgb = tri.material.rgb;
        FaceShade {
            rgb,
            lit: rgb.map(|c| c * lambert(&tri.normal, &view.light)),
            normal: tri.normal,
            smooth: tri.vertex_normals.is_some(),
            shiny: view.specular && tri.material.shiny,
            instance: tri.instance,
        }
    }

    /// Colour and |cos incidence| at the pixel whose ray is `ray` (z = 1), with the surface
    /// normal `normal` there (unit) on a curved surface, the face normal on a flat one.
    fn at(
        &self,
        ray: Vector3<f32>,
        normal: Option<Vector3<f32>>,
        light: &Vector3<f32>,
    ) -> ([u8; 3], f32) {
        let (normal, mut rgb) = match normal {
            Some(n) => (n, self.rgb.map(|c| c * lambert(&n, light))),
            None => (self.normal, self.lit),
        };
        let inv_len = 1.0 / ray.norm();
        let cos_incidence = (normal.dot(&ray) * inv_len).abs();
        if self.shiny {
            // Blinn-Phong: half vector between light and eye (eye = −ray).
            let half = (light - ray * inv_len).normalize();
            let s = normal.dot(&half).max(0.0);
            let s2 = s * s;
            let s8 = (s2 * s2) * (s2 * s2);
            let s32 = (s8 * s8) * (s8 * s8);
            let add = 255.0 * SPECULAR * s32;
            rgb = rgb.map(|c| c + add);
        }
        (
            // Rounds to nearest (the value is >= 0.5 after the clamp) without libm's roundf.
            rgb.map(|c| (c.clamp(0.0, 255.0) + 0.5) as u8),
            cos_incidence,
        )
    }
}

/// Ambient plus Lambert for the unit normal `n`.
fn lambert(n: &Vector3<f32>, light: &Vector3<f32>) -> f32 {
    AMBIENT + DIFFUSE * n.dot(light).max(0.0)
}

fn edge(a: &ScreenVertex, b: &ScreenVertex, x: f32, y: f32) -> f32 {
    (b.x - a.x) * (y - a.y) - (b.y - a.y) * (x - a.x)
}

fn raster_screen_triangle(
    fb: &mut Framebuffer,
    mut v: [ScreenVertex; 3],
    shade: &FaceShade,
    view: &View,
) {
    let mut area = edge(&v[0], &v[1], v[2].x, v[2].y);
    if !area.is_finite() || area.abs() < 1e-9 {
        return;
    }
    if area < 0.0 {
        v.swap(1, 2);
        area = -area;
    }
    let Some((x0, x1, y0, y1)) = bounding_rect(&v, fb.width, fb.height) else {
        return;
    };
    let inv_area = 1.0 / area;
    // Weights: w0 for v0 is the edge v1→v2, and so on; each steps by a constant per pixel.
    let step_x = [v[1].y - v[2].y, v[2].y - v[0].y, v[0].y - v[1].y];
    let step_y = [v[2].x - v[1].x, v[0].x - v[2].x, v[1].x - v[0].x];
    let inv_z = [v[0].inv_z, v[1].inv_z, v[2].inv_z];
    // Vertex normals over z: their weighted sum is the perspective-correct normal up to scale.
    let n_over_z = [0, 1, 2].map(|k| v[k].normal * v[k].inv_z);
    let (fx0, fy0) = (x0 as f32, y0 as f32);
    let mut row_w = [
        edge(&v[1], &v[2], fx0, fy0),
        edge(&v[2], &v[0], fx0, fy0),
        edge(&v[0], &v[1], fx0, fy0),
    ];
    for row in y0..=y1 {
        let ray_y = (row as f32 - view.cy) / view.fy;
        let base = row * fb.width;
        if let Some((c0, c1)) = row_span(&row_w, &step_x, x1 - x0) {
            let mut w = [0, 1, 2].map(|k| row_w[k] + step_x[k] * c0 as f32);
            for col in x0 + c0..=x0 + c1 {
                if w[0] >= 0.0 && w[1] >= 0.0 && w[2] >= 0.0 {
                    let iz = (w[0] * inv_z[0] + w[1] * inv_z[1] + w[2] * inv_z[2]) * inv_area;
                    let i = base + col;
                    let z = 1.0 / iz;
                    if z < fb.depth_m[i] && z >= NEAR_M {
                        let ray = Vector3::new((col as f32 - view.cx) / view.fx, ray_y, 1.0);
                        let normal = shade.smooth.then(|| {
                            (n_over_z[0] * w[0] + n_over_z[1] * w[1] + n_over_z[2] * w[2])
                                .try_normalize(1e-12)
                                .unwrap_or(shade.normal)
                        });
                        let (rgb, cos) = shade.at(ray, normal, &view.light);
                        fb.depth_m[i] = z;
                        fb.cos_incidence[i] = cos;
                        fb.instance[i] = shade.instance;
                        fb.rgb[3 * i..3 * i + 3].copy_from_slice(&rgb);
                    }
                }
                for (wk, s) in w.iter_mut().zip(step_x) {
                    *wk += s;
                }
            }
        }
        for (wk, s) in row_w.iter_mut().zip(step_y) {
            *wk += s;
        }
    }
}

/// Rectangles narrower than this are scanned whole: working out a short row's span costs
/// more than testing its pixels.
const SPAN_MIN_WIDTH_PX: usize = 16;

/// The columns (offsets from the rectangle's left, at most `last`) of one row where every edge
/// weight can be >= 0, with a pixel of slack on each side (the per-pixel test decides); `None`
/// when there are none. Weight k at offset d is `row_w[k] + step_x[k] · d`. Bounds are cut by
/// `as` casts (which saturate, and send NaN to 0), not `floor`/`ceil`, which are libm calls in
/// the baseline x86-64 target.
fn row_span(row_w: &[f32; 3], step_x: &[f32; 3], last: usize) -> Option<(usize, usize)> {
    if last < SPAN_MIN_WIDTH_PX {
        return Some((0, last));
    }
    let (mut lo, mut hi) = (0i64, last as i64);
    for (&w, &s) in row_w.iter().zip(step_x) {
        if s > 0.0 {
            lo = lo.max((-w / s) as i64 - 1);
        } else if s < 0.0 {
            hi = hi.min((w / -s) as i64 + 1);
        } else if w < 0.0 {
            return None;
        }
    }
    (lo <= hi).then_some((lo as usize, hi as usize))
}

/// Pixel rectangle covering the triangle, clamped to the image; `None` when off-screen.
fn bounding_rect(
    v: &[ScreenVertex; 3],
    width: usize,
    height: usize,
) -> Option<(usize, usize, usize, usize)> {
    let min_x = v[0].x.min(v[1].x).min(v[2].x).ceil().max(0.0);
    let max_x = v[0]
        .x
        .max(v[1].x)
        .max(v[2].x)
        .floor()
        .min(width as f32 - 1.0);
    let min_y = v[0].y.min(v[1].y).min(v[2].y).ceil().max(0.0);
    let max_y = v[0]
        .y
        .max(v[1].y)
        .max(v[2].y)
        .floor()
        .min(height as f32 - 1.0);
    if !(min_x <= max_x && min_y <= max_y) {
        return None;
    }
    Some((
        min_x as usize,
        max_x as usize,
        min_y as usize,
        max_y as usize,
    ))
}

#[cfg(test)]
mod tests {
    use super::super::mesh::Material;
    use super::*;

    fn view() -> View {
        View {
            fx: 100.0,
            fy: 100.0,
            cx: 50.0,
            cy: 50.0,
            light: Vector3::new(0.0, 0.0, -1.0),
            specular: false,
        }
    }

    fn facing_square(z: f32, half: f32, rgb: [u8; 3]) -> [Triangle; 2] {
        let c = [(-half, -half), (half, -half), (half, half), (-half, half)]
            .map(|(x, y)| Vector3::new(x, y, z));
        let material = Material::matte(rgb);
        let normal = Vector3::new(0.0, 0.0, -1.0);
        [
            Triangle {
                p: [c[0], c[1], c[2]],
                normal,
                vertex_normals: None,
                material,
                instance: 0,
            },
            Triangle {
                p: [c[0], c[3], c[2]],
                normal,
                vertex_normals: None,
                material,
                instance: 0,
            },
        ]
    }

    #[test]
    fn square_covers_its_projection_and_nearer_wins() {
        let mut fb = Framebuffer::new(100, 100, [0, 0, 0]);
        let far = facing_square(2.0, 0.5, [0, 0, 200]);
        let near = facing_square(1.0, 0.1, [200, 0, 0]);
        draw_triangles(&mut fb, &near, &view());
        draw_triangles(&mut fb, &far, &view());
        // Far square spans ±25 px around the centre, the near one ±10 px.
        let at = |x: usize, y: usize| (fb.rgb[3 * (y * 100 + x)], fb.depth_m[y * 100 + x]);
        assert_eq!(at(50, 50), (200, 1.0));
        assert_eq!(at(70, 50).1, 2.0);
        assert_eq!(at(80, 50).1, f32::INFINITY);
        // Every pixel inside, none outside: the far square has 51 x 51 pixel centres.
        let covered = fb.depth_m.iter().filter(|d| d.is_finite()).count();
        assert_eq!(covered, 51 * 51);
    }

    #[test]
    fn the_nearest_surface_sets_the_instance_id_in_any_order() {
        // The near square (id 2) in front of the far one (id 1): drawn in either order, the
        // ids follow the depth test, and pixels where nothing was drawn stay 0.
        let with_id = |z, half, id| {
            let mut tris = facing_square(z, half, [9, 9, 9]);
            for t in &mut tris {
                t.instance = id;
            }
            tris
        };
        let (far, near) = (with_id(2.0, 0.5, 1), with_id(1.0, 0.1, 2));
        for order in [[&far, &near], [&near, &far]] {
            let mut fb = Framebuffer::new(100, 100, [0, 0, 0]);
            for tris in order {
                draw_triangles(&mut fb, tris, &view());
            }
            let id = |x: usize, y: usize| fb.instance[y * 100 + x];
            assert_eq!((id(50, 50), id(70, 50), id(80, 50)), (2, 1, 0));
            let count = |k| fb.instance.iter().filter(|&&i| i == k).count();
            assert_eq!(count(2), 21 * 21);
            assert_eq!(count(1), 51 * 51 - 21 * 21);
            // Where an id was drawn there is depth, and nowhere else.
            assert!(
                fb.instance
                    .iter()
                    .zip(&fb.depth_m)
                    .all(|(&k, d)| (k != 0) == d.is_finite())
            );
        }
    }

    #[test]
    fn row_span_keeps_every_covered_pixel() {
        // A thin diagonal triangle over a 200 px wide rectangle: the span per row is short,
        // and scanning only it covers the same pixels as scanning the whole row.
        let mut fb = Framebuffer::new(200, 200, [0, 0, 0]);
        let material = Material::matte([200, 200, 200]);
        let tri = Triangle {
            p: [
                Vector3::new(-0.5, -0.5, 1.0),
                Vector3::new(0.5, 0.45, 1.0),
                Vector3::new(0.5, 0.5, 1.0),
            ],
            normal: Vector3::new(0.0, 0.0, -1.0),
            vertex_normals: None,
            material,
            instance: 0,
        };
        let v = View {
            fx: 200.0,
            fy: 200.0,
            cx: 100.0,
            cy: 100.0,
            ..view()
        };
        draw_triangles(&mut fb, &[tri], &v);
        let inside = |x: f32, y: f32| {
            // Pixel centre (x, y) against the projected triangle (0,0), (200,190), (200,200).
            let e =
                |ax: f32, ay: f32, bx: f32, by: f32| (bx - ax) * (y - ay) - (by - ay) * (x - ax);
            let w = [
                e(200.0, 190.0, 200.0, 200.0),
                e(200.0, 200.0, 0.0, 0.0),
                e(0.0, 0.0, 200.0, 190.0),
            ];
            w.iter().all(|&c| c >= 0.0) || w.iter().all(|&c| c <= 0.0)
        };
        let mut expected = 0;
        for y in 0..200 {
            for x in 0..200 {
                let drawn = fb.depth_m[y * 200 + x].is_finite();
                let want = inside(x as f32, y as f32);
                expected += usize::from(want);
                assert_eq!(drawn, want, "pixel ({x}, {y})");
            }
        }
        assert!(expected > 500);
        // A row outside an edge parallel to it has no span; otherwise the span is the
        // columns 2.5..=5 with a pixel of slack, and a narrow rectangle is scanned whole.
        assert_eq!(row_span(&[-1.0, 0.0, 0.0], &[0.0, 1.0, 1.0], 100), None);
        let (w, step) = ([-2.5, 5.0, 0.0], [1.0, -1.0, 0.0]);
        assert_eq!(row_span(&w, &step, 100), Some((1, 6)));
        assert_eq!(row_span(&w, &step, 10), Some((0, 10)));
    }

    #[test]
    fn smooth_normals_shade_per_pixel_and_flat_faces_do_not() {
        // One facing square, its vertex normals tilted apart along x: the shade changes across
        // it when smooth, and is one colour when flat.
        let light = Vector3::new(0.6, 0.0, -0.8);
        let v = View { light, ..view() };
        let row = |vertex_normals: Option<[Vector3<f32>; 3]>| {
            let mut fb = Framebuffer::new(100, 100, [0, 0, 0]);
            let mut tris = facing_square(1.0, 0.3, [200, 200, 200]);
            for t in &mut tris {
                t.vertex_normals =
                    vertex_normals.map(|_| t.p.map(|p| Vector3::new(p.x, 0.0, -1.0).normalize()));
            }
            draw_triangles(&mut fb, &tris, &v);
            // Every 4th pixel: at least one grey level apart where the shading is smooth.
            (30..=70)
                .step_by(4)
                .map(|x| fb.rgb[3 * (50 * 100 + x)])
                .collect::<Vec<u8>>()
        };
        let flat = row(None);
        assert!(flat.iter().all(|&c| c == flat[0]), "{flat:?}");
        let smooth = row(Some([Vector3::zeros(); 3]));
        assert!(
            smooth.windows(2).all(|w| w[1] > w[0]),
            "brighter towards the light: {smooth:?}"
        );
    }

    #[test]
    fn back_faces_and_triangles_behind_the_camera_are_skipped() {
        let mut fb = Framebuffer::new(100, 100, [0, 0, 0]);
        let mut back = facing_square(1.0, 0.1, [9, 9, 9]);
        for t in &mut back {
            t.normal = -t.normal;
        }
        draw_triangles(&mut fb, &back, &view());
        draw_triangles(&mut fb, &facing_square(-1.0, 0.1, [9, 9, 9]), &view());
        assert!(fb.depth_m.iter().all(|d| d.is_infinite()));
    }

    #[test]
    fn a_triangle_crossing_the_near_plane_is_clipped_not_dropped() {
        let p = [
            Vector3::new(0.0, 0.0, -0.5),
            Vector3::new(0.2, 0.0, 1.0),
            Vector3::new(0.0, 0.2, 1.0),
        ];
        let n = [Vector3::x(), Vector3::y(), Vector3::y()];
        let mut out = [(Vector3::zeros(), Vector3::zeros()); 4];
        assert_eq!(clip_near(&p, &n, &mut out), 4);
        assert!(out.iter().all(|(v, _)| v.z >= NEAR_M - 1e-6));
        // The normal at a cut point lies between its edge's two vertex normals.
        assert!(
            out.iter()
                .all(|(_, m)| m.x >= 0.0 && m.y >= 0.0 && m.norm() > 0.0)
        );
    }
}
