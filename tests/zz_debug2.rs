use duplo_batch::ingest::{self, OpenOptions};
use duplo_batch::model::catalog::Catalog;
use duplo_batch::perception::color::*;
use duplo_batch::perception::plane::*;
use duplo_batch::perception::run::Context;
use duplo_batch::perception::segment::*;
use duplo_batch::pipeline::Pipeline;

#[test]
fn dump2() {
    let rec = ingest::open(
        "datasets/fixtures/tier3-ur5-tilt-insertion.mcap",
        &OpenOptions::default(),
    )
    .unwrap();
    let pipeline = Pipeline::embedded("ur5-realsense").unwrap();
    let ctx = Context::new(&rec, &pipeline).unwrap();
    let pair = &ctx.rgbd.pairs()[218];
    let px = ctx.rgbd.decode_pair(&rec, pair).unwrap();
    let cam = ctx.rgbd.intrinsics(&rec, &pair.color).unwrap().camera;
    let cloud = Cloud::from_depth(
        &px.depth,
        &cam,
        DepthRange {
            min_m: 0.2,
            max_m: 1.5,
        },
    )
    .unwrap();
    let pts = cloud.strided(2);
    let planes = fit_planes(
        &pts,
        &PlaneOptions {
            inlier_m: 0.006,
            iterations: 1000,
            min_inliers: 200,
            max_planes: 3,
            seed: 0x5eed,
        },
    )
    .unwrap();
    for p in &planes {
        println!(
            "plane n {:?} d {:.4} inl {} rmse {:.4}",
            p.normal.as_slice(),
            p.offset_m,
            p.inliers.len(),
            p.rmse_m
        );
    }
    let mut sup = support_planes(&planes);
    sup.retain(|s| s.height_m.abs() < 0.8 * 0.0192);
    println!("support {:?}", sup);
    let h = Heights::new(&cloud, &planes, &sup, 0.006).unwrap();
    let pal = Palette::new(&Catalog::embedded().palette, 18.0);
    // histogram of heights
    let mut hist = vec![0; 20];
    for &x in &h.h {
        if x.is_finite() {
            let b = ((x * 1000.0 / 5.0).floor() as i32 + 4).clamp(0, 19) as usize;
            hist[b] += 1;
        }
    }
    println!("hist (5mm bins from -20mm) {:?}", hist);
    let opts = SegmentOptions {
        min_height_m: 0.01,
        max_height_m: 0.15,
        layer_m: 0.0192,
        depth_step_m: 0.019,
        min_pixels: 6,
    };
    let classes = classify_brick_pixels(&px.color, &h, &pal, &opts).unwrap();
    let mut cc = std::collections::HashMap::new();
    for (i, &c) in classes.iter().enumerate() {
        if h.h[i] >= 0.01 {
            *cc.entry(c).or_insert(0) += 1;
        }
    }
    println!("classes of mask px {:?}", cc);
    let regions = segment(&cloud, &h, &classes, &opts);
    for r in regions {
        if r.pixels.len() < 300 {
            continue;
        }
        let mut hs: Vec<f32> = r.pixels.iter().map(|&i| h.h[i as usize]).collect();
        hs.sort_by(f32::total_cmp);
        let q = |f: f64| hs[((hs.len() as f64 * f) as usize).min(hs.len() - 1)] * 1000.0;
        println!(
            "region class {} px {} h q05 {:.1} q25 {:.1} q50 {:.1} q75 {:.1} q95 {:.1} max {:.1}",
            r.class,
            r.pixels.len(),
            q(0.05),
            q(0.25),
            q(0.5),
            q(0.75),
            q(0.95),
            q(0.999)
        );
        for s in split_layers(r, &cloud, &h, &opts, 0.0045) {
            println!(
                "   split layer {} px {} top {}",
                s.layer,
                s.pixels.len(),
                s.top.iter().filter(|x| **x).count()
            );
        }
    }
}
