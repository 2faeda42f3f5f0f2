//! Per-frame cost of each vision task at 720x480 on one thread, on a seeded synthetic
//! sequence (two moving targets, textured background, sensor noise).
//! Run: `cargo bench --bench vision`; figures are recorded in BENCHMARKS.md, beside
//! OpenCV's from `bench/opencv_compare.py`.

use criterion::{Criterion, criterion_group, criterion_main};
use sortie::vision::dnf::{Params as DnfParams, Tracker};
use sortie::vision::features::{describe, match_ratio};
use sortie::vision::geometry::{Point, Ransac, ransac_homography, ransac_motion};
use sortie::vision::harris::{Detector, Params as HarrisParams, corners};
use sortie::vision::labeling::label;
use sortie::vision::motion::{Mog, Params};
use sortie::vision::orb::{self, Params as OrbParams};
use sortie::vision::path::{Grid, bfs};
use sortie::vision::synth::{Config, generate};
use sortie::vision::{GrayImage, register, saliency, stabilize};
use std::hint::black_box;

fn frames() -> Vec<sortie::vision::synth::Frame> {
    generate(&Config { frames: 40, seed: 1, jitter: 3.0, ..Config::default() })
}

fn tasks(c: &mut Criterion) {
    let seq = frames();
    let mut mog = Mog::new(720, 480, Params::default());
    let mut mask = GrayImage::new(720, 480);
    for f in &seq[..30] {
        mog.apply_into(&f.image, &mut mask).unwrap();
    }
    let mut k = 30;
    c.bench_function("motion_detection_mog", |b| {
        b.iter(|| {
            mog.apply_into(black_box(&seq[k].image), &mut mask).unwrap();
            k = if k + 1 == seq.len() { 30 } else { k + 1 };
        })
    });
    let truth = &seq[35].mask;
    c.bench_function("region_labeling", |b| b.iter(|| black_box(label(black_box(truth)))));
    let img = &seq[35].image;
    let p = HarrisParams::default();
    let mut detector = Detector::new(720, 480, p);
    c.bench_function("harris_corners", |b| b.iter(|| black_box(detector.corners(black_box(img)))));
    let cs = corners(img, &p);
    c.bench_function("brief_descriptors", |b| b.iter(|| black_box(describe(black_box(img), &cs))));
    let (da, db) = (describe(&seq[34].image, &corners(&seq[34].image, &p)), describe(img, &cs));
    c.bench_function("match_ratio_test", |b| b.iter(|| black_box(match_ratio(&da, &db, 0.8))));
    let m = match_ratio(&da, &db, 0.8);
    let src: Vec<Point> = m.iter().map(|&(i, _)| (da[i].0.x as f64, da[i].0.y as f64)).collect();
    let dst: Vec<Point> = m.iter().map(|&(_, j)| (db[j].0.x as f64, db[j].0.y as f64)).collect();
    let cfg = Ransac { iterations: 500, threshold: 2.0, seed: 0 };
    c.bench_function("ransac_homography", |b| b.iter(|| black_box(ransac_homography(&src, &dst, &cfg))));
    let mut stab = stabilize::Stabilizer::new(&seq[0].image);
    c.bench_function("stabilize", |b| {
        b.iter(|| {
            let (h, _) = stab.estimate(img, 0).unwrap();
            black_box(stabilize::compensate(img, &h))
        })
    });
    // Pose estimation on the bottom camera: corners, descriptors and matches between two
    // frames, then the essential matrix by RANSAC and the motion (focal 700 px).
    // The previous frame's features are computed once per frame in a sequence.
    let a = describe(&seq[34].image, &detector.corners(&seq[34].image));
    c.bench_function("pose_estimation", |b| {
        b.iter(|| {
            let bb = describe(img, &detector.corners(img));
            let m = match_ratio(&a, &bb, 0.8);
            let pa: Vec<Point> = m.iter().map(|&(i, _)| (a[i].0.x as f64, a[i].0.y as f64)).collect();
            let pb: Vec<Point> = m.iter().map(|&(_, j)| (bb[j].0.x as f64, bb[j].0.y as f64)).collect();
            let cfg = Ransac { iterations: 500, threshold: 1e-5, seed: 0 };
            black_box(ransac_motion(&pa, &pb, 700.0, (360.0, 240.0), &cfg))
        })
    });
    c.bench_function("saliency_most_salient", |b| b.iter(|| black_box(saliency::most_salient(black_box(img)))));
    // Object recognition: the salient region, then the target template (a 36x36 crop of
    // the first target) matched by NCC within 24 px of the peak.
    let (tx, ty) = seq[35].targets[0];
    let template = image::imageops::crop_imm(img, tx as u32 - 18, ty as u32 - 18, 36, 36).to_image();
    c.bench_function("object_recognition", |b| {
        b.iter(|| {
            let s = saliency::most_salient(black_box(img));
            black_box(saliency::match_template(img, &template, s.peak, 24))
        })
    });
    c.bench_function("distance_measurement", |b| {
        b.iter(|| black_box(sortie::vision::distance::distance(black_box(10.0), black_box(50.0), black_box(100.0))))
    });
    let mut tracker = Tracker::new(720, 480, DnfParams::default());
    c.bench_function("dnf_tracker_step", |b| b.iter(|| black_box(tracker.step(black_box(truth)))));
    let grid = Grid::from_image(img, 1, 70);
    c.bench_function("bfs_path_720x480_cells", |b| b.iter(|| black_box(bfs(&grid, (0, 0), (719, 479)))));
    // Registration across a large viewpoint change: frame 35 and itself turned by 45
    // degrees and scaled by 0.75 about the centre (bench/opencv_compare.py warps the same
    // frame the same way with OpenCV).
    let warp = {
        let (sn, cs) = 45f64.to_radians().sin_cos();
        let (c0, s0) = (0.75 * cs, 0.75 * sn);
        let (cx, cy) = (359.5, 239.5);
        nalgebra::Matrix3::new(c0, -s0, cx - c0 * cx + s0 * cy, s0, c0, cy - s0 * cx - c0 * cy, 0.0, 0.0, 1.0)
    };
    let turned = stabilize::compensate(img, &warp.try_inverse().unwrap());
    let orb = OrbParams::default();
    c.bench_function("orb_detect", |b| b.iter(|| black_box(orb::detect(black_box(img), &orb))));
    c.bench_function("orb_homography_pair", |b| b.iter(|| black_box(orb::homography(img, &turned, &orb, 0))));
    // The whole registration of that pair: the oriented features, then the pass on the
    // warped view (`register::homography`).
    c.bench_function("register_large_viewpoint_pair", |b| {
        b.iter(|| black_box(register::homography(img, black_box(&turned), 0)))
    });
    // The Oxford graffiti pair (800x640, 40 degrees of viewpoint; tests/data/graffiti).
    let graffiti = |n: &str| {
        let path = format!("{}/tests/data/graffiti/{n}.png", env!("CARGO_MANIFEST_DIR"));
        image::open(path).expect("tests/data/graffiti").to_luma8()
    };
    let (g1, g3) = (graffiti("graf1"), graffiti("graf3"));
    c.bench_function("register_graffiti_pair", |b| b.iter(|| black_box(register::homography(&g1, black_box(&g3), 0))));
    // The same registration on consecutive frames takes the fast path.
    c.bench_function("register_small_motion_pair", |b| {
        b.iter(|| black_box(register::homography(&seq[34].image, black_box(img), 0)))
    });
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(30);
    targets = tasks
}
criterion_main!(benches);
