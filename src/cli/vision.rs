//! `sortie vision ...`: the vision tasks on a person's own images (PNG, PGM or JPEG;
//! colour is converted to gray), each with text or `--format json` output.

use anyhow::{Context, Result, anyhow, bail};
use clap::Subcommand;
use image::{Rgb, RgbImage};
use serde_json::{Value, json};
use sortie::vision::dnf::{Params as DnfParams, Tracker};
use sortie::vision::frames::{for_each_frame, read_gray};
use sortie::vision::geometry::{Ransac, ransac_motion};
use sortie::vision::labeling::{Region, label, threshold};
use sortie::vision::motion::{Mog, Params as MogParams};
use sortie::vision::path::{Grid, bfs};
use sortie::vision::register;
use sortie::vision::stabilize::{Stabilizer, compensate};
use sortie::vision::synth::{Config, generate};
use sortie::vision::{GrayImage, saliency};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// The vision subcommands.
#[derive(Subcommand)]
pub enum VisionCommand {
    /// Mixture-of-Gaussians motion detection over a directory of frames: one PNG mask per
    /// frame in OUT (same stem; 0 = background, 255 = foreground) and overlays in OUT/overlay.
    #[command(after_help = "Examples:\n  sortie vision motion --frames seq --out masks\n")]
    Motion {
        /// The frames, in name order.
        #[arg(long)]
        frames: PathBuf,
        /// Where masks and overlays go.
        #[arg(long)]
        out: PathBuf,
        /// Smallest blob reported, in pixels.
        #[arg(long, default_value_t = 100)]
        min_area: u32,
        /// Output format.
        #[arg(long, value_enum, default_value_t = crate::Format::Text)]
        format: crate::Format,
    },
    /// Thresholding and 8-connected region labeling: every region's area, box and centroid.
    #[command(after_help = "Examples:\n  sortie vision labels masks/frame0039.png --threshold 128\n")]
    Labels {
        /// The image.
        image: PathBuf,
        /// Pixels at or above this gray level are foreground.
        #[arg(long)]
        threshold: u8,
        /// Output format.
        #[arg(long, value_enum, default_value_t = crate::Format::Text)]
        format: crate::Format,
    },
    /// The homography mapping image A to image B (Harris, descriptors, ratio test, RANSAC).
    #[command(after_help = "Examples:\n  sortie vision homography seq/frame0000.png seq/frame0001.png\n")]
    Homography {
        /// The first image.
        a: PathBuf,
        /// The second image.
        b: PathBuf,
        /// RANSAC seed.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Output format.
        #[arg(long, value_enum, default_value_t = crate::Format::Text)]
        format: crate::Format,
    },
    /// The camera's motion between two views: matched features, the essential matrix by
    /// RANSAC, and the rotation and unit translation it implies (pinhole camera).
    #[command(after_help = "Examples:\n  sortie vision pose seq/frame0000.png seq/frame0001.png --focal 700\n")]
    Pose {
        /// The first view.
        a: PathBuf,
        /// The second view.
        b: PathBuf,
        /// Focal length in pixels.
        #[arg(long)]
        focal: f64,
        /// Principal point `x,y` (default: the image centre).
        #[arg(long)]
        centre: Option<String>,
        /// RANSAC seed.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Output format.
        #[arg(long, value_enum, default_value_t = crate::Format::Text)]
        format: crate::Format,
    },
    /// Stabilisation: each frame's affine motion against the first by RANSAC, and the frame
    /// warped back onto it (OUT, same stems, PNG).
    #[command(after_help = "Examples:\n  sortie vision stabilize --frames seq --out steady\n")]
    Stabilize {
        /// The frames, in name order.
        #[arg(long)]
        frames: PathBuf,
        /// Where the compensated frames go.
        #[arg(long)]
        out: PathBuf,
        /// RANSAC seed.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Output format.
        #[arg(long, value_enum, default_value_t = crate::Format::Text)]
        format: crate::Format,
    },
    /// Distance to the largest object, paper eq. (1): d = m / (1 - x1/x2), x1 and x2 the
    /// object's width in two views taken m metres apart (or given with --x1 and --x2).
    #[command(
        after_help = "Examples:\n  sortie vision distance seq/frame0000.png seq/frame0019.png --baseline 10\n  sortie vision distance --baseline 10 --x1 80 --x2 100\n"
    )]
    Distance {
        /// The first view (the object's width is its largest region's, pixels more than 80
        /// gray levels from the median).
        a: Option<PathBuf>,
        /// The second, nearer view.
        b: Option<PathBuf>,
        /// Metres flown between the views.
        #[arg(long)]
        baseline: f64,
        /// The object's extent in the first view, instead of images.
        #[arg(long, requires = "x2", conflicts_with_all = ["a", "b"])]
        x1: Option<f64>,
        /// The object's extent in the second view.
        #[arg(long, requires = "x1")]
        x2: Option<f64>,
        /// Output format.
        #[arg(long, value_enum, default_value_t = crate::Format::Text)]
        format: crate::Format,
    },
    /// Motion detection feeding a dynamic neural field tracker, frame by frame.
    #[command(after_help = "Examples:\n  sortie vision track --frames seq --format json\n")]
    Track {
        /// The frames, in name order.
        #[arg(long)]
        frames: PathBuf,
        /// Output format.
        #[arg(long, value_enum, default_value_t = crate::Format::Text)]
        format: crate::Format,
    },
    /// Itti-Koch saliency: the most salient region, optionally matched against a template.
    #[command(after_help = "Examples:\n  sortie vision saliency seq/frame0010.png\n")]
    Saliency {
        /// The image.
        image: PathBuf,
        /// A template image to match at the salient region.
        #[arg(long)]
        template: Option<PathBuf>,
        /// Output format.
        #[arg(long, value_enum, default_value_t = crate::Format::Text)]
        format: crate::Format,
    },
    /// Breadth-first shortest path on the occupancy grid of a ground image (dark = occupied).
    #[command(after_help = "Examples:\n  sortie vision path grid.png --from 0,0 --to 80,50 --cell 8\n")]
    Path {
        /// The ground image.
        grid: PathBuf,
        /// Start cell `x,y`.
        #[arg(long)]
        from: String,
        /// Goal cell `x,y`.
        #[arg(long)]
        to: String,
        /// Cell size in pixels.
        #[arg(long, default_value_t = 1)]
        cell: u32,
        /// Cells darker than this are occupied.
        #[arg(long, default_value_t = 128)]
        threshold: u8,
        /// Output format.
        #[arg(long, value_enum, default_value_t = crate::Format::Text)]
        format: crate::Format,
    },
    /// Writes a seeded synthetic sequence with ground truth (frames and masks); with
    /// `--mission` and `--timeline`, a whole sortie for `sortie fly`: each camera's frames,
    /// the non-vision sources and the truth per slice.
    #[command(
        after_help = "Examples:\n  sortie vision synth --out seq --frames 40 --seed 1\n  sortie vision synth --mission spec/uav_case_study.mission --timeline spec/traces/case_study_timeline.csv --out sortie_frames\n"
    )]
    Synth {
        /// The directory to write.
        #[arg(long)]
        out: PathBuf,
        /// The spec whose cameras and sources a timeline is rendered for.
        #[arg(long, requires = "timeline")]
        mission: Option<PathBuf>,
        /// The world's events (`start,end,event,what`; spec/LANGUAGE.md, "Timelines").
        #[arg(long, requires = "mission")]
        timeline: Option<PathBuf>,
        /// With --mission: frame width.
        #[arg(long, default_value_t = 720)]
        width: u32,
        /// With --mission: frame height.
        #[arg(long, default_value_t = 480)]
        height: u32,
        /// Number of frames.
        #[arg(long, default_value_t = 60)]
        frames: usize,
        /// Random seed.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Camera jitter in pixels.
        #[arg(long, default_value_t = 0.0)]
        jitter: f32,
        /// Moving targets.
        #[arg(long, default_value_t = 2)]
        targets: usize,
        /// Sensor noise (standard deviation, gray levels).
        #[arg(long, default_value_t = 3.0)]
        noise: f32,
        /// A gradual illumination change `FIRST,FRAMES,LEVELS`.
        #[arg(long)]
        illumination: Option<String>,
        /// An occlusion of the first target `FIRST,FRAMES`.
        #[arg(long)]
        occlusion: Option<String>,
        /// `pgm` or `png`.
        #[arg(long, default_value = "png")]
        ext: String,
    },
}

fn region_json(r: &Region) -> Value {
    json!({"label": r.label, "area": r.area, "bbox": r.bbox, "centroid": [r.centroid.0, r.centroid.1]})
}

fn print_json(v: &Value) -> Result<()> {
    println!("{}", serde_json::to_string_pretty(v)?);
    Ok(())
}

fn cell(text: &str) -> Result<(usize, usize)> {
    let (x, y) = text.split_once(',').ok_or_else(|| anyhow!("`{text}` is not a cell `x,y`"))?;
    Ok((
        x.trim().parse().with_context(|| format!("`{x}` in `{text}`"))?,
        y.trim().parse().with_context(|| format!("`{y}` in `{text}`"))?,
    ))
}

/// The frame in gray with foreground tinted red and blob boxes in green.
fn overlay(frame: &GrayImage, mask: &GrayImage, blobs: &[Region]) -> RgbImage {
    let mut out = RgbImage::from_fn(frame.width(), frame.height(), |x, y| {
        let g = frame.get_pixel(x, y)[0];
        if mask.get_pixel(x, y)[0] > 0 { Rgb([g / 2 + 127, g / 3, g / 3]) } else { Rgb([g, g, g]) }
    });
    for b in blobs {
        let [x0, y0, x1, y1] = b.bbox;
        for x in x0..=x1 {
            out.put_pixel(x, y0, Rgb([0, 255, 0]));
            out.put_pixel(x, y1, Rgb([0, 255, 0]));
        }
        for y in y0..=y1 {
            out.put_pixel(x0, y, Rgb([0, 255, 0]));
            out.put_pixel(x1, y, Rgb([0, 255, 0]));
        }
    }
    out
}

fn stem(path: &Path) -> String {
    path.file_stem().map_or_else(|| "frame".into(), |s| s.to_string_lossy().into_owned())
}

/// Synth writes into a new or empty directory, so no old frame is mistaken for a new one.
fn ensure_empty(out: &Path) -> Result<()> {
    anyhow::ensure!(
        !out.exists() || std::fs::read_dir(out).is_ok_and(|mut d| d.next().is_none()),
        "{} exists and is not empty; synth writes a new sequence into a new or empty directory",
        out.display()
    );
    Ok(())
}

/// Runs a vision subcommand.
pub fn run(cmd: VisionCommand) -> Result<ExitCode> {
    match cmd {
        VisionCommand::Motion { frames, out, min_area, format } => motion_cmd(frames, out, min_area, format),
        VisionCommand::Labels { image, threshold: t, format } => labels_cmd(image, t, format),
        VisionCommand::Homography { a, b, seed, format } => homography_cmd(a, b, seed, format),
        VisionCommand::Pose { a, b, focal, centre, seed, format } => pose_cmd(a, b, focal, centre, seed, format),
        VisionCommand::Stabilize { frames, out, seed, format } => stabilize_cmd(frames, out, seed, format),
        VisionCommand::Distance { a, b, baseline, x1, x2, format } => distance_cmd(a, b, baseline, x1, x2, format),
        VisionCommand::Track { frames, format } => track_cmd(frames, format),
        VisionCommand::Saliency { image, template, format } => saliency_cmd(image, template, format),
        VisionCommand::Path { grid, from, to, cell: size, threshold: t, format } => {
            path_cmd(grid, from, to, size, t, format)
        }
        VisionCommand::Synth { out, mission: Some(spec), timeline: Some(timeline), width, height, seed, .. } => {
            ensure_empty(&out)?;
            let opts = sortie::flight::render::Options { width, height, seed };
            crate::fly::synth(&spec, &timeline, &out, &opts)
        }
        VisionCommand::Synth { out, frames, seed, jitter, targets, noise, illumination, occlusion, ext, .. } => {
            synth_frames(out, frames, seed, jitter, targets, noise, illumination, occlusion, ext)
        }
    }
}

fn motion_cmd(frames: PathBuf, out: PathBuf, min_area: u32, format: crate::Format) -> Result<ExitCode> {
    crate::files::check_output(&out, &[&frames])?;
    std::fs::create_dir_all(out.join("overlay")).with_context(|| format!("cannot create {}", out.display()))?;
    let mut mog: Option<Mog> = None;
    let mut report = Vec::new();
    for_each_frame(&frames, |path, img| -> Result<()> {
        let mog = mog.get_or_insert_with(|| Mog::new(img.width(), img.height(), MogParams::default()));
        let d = mog.apply(&img, min_area).map_err(|e| anyhow!("{}: {e}", path.display()))?;
        let name = format!("{}.png", stem(path));
        let save = |img: &dyn Fn(&Path) -> image::ImageResult<()>, at: PathBuf| {
            crate::files::write_via_temp(&at, |tmp| img(tmp).with_context(|| format!("cannot write {}", at.display())))
        };
        save(&|p| d.mask.save(p), out.join(&name))?;
        let shown = overlay(&img, &d.mask, &d.blobs);
        save(&|p| shown.save(p), out.join("overlay").join(&name))?;
        let fg = d.mask.as_raw().iter().filter(|&&p| p > 0).count();
        if format == crate::Format::Text {
            let largest = d.blobs.first().map_or("none".to_string(), |b| format!("{} px at {:?}", b.area, b.bbox));
            println!("{}: {fg} foreground px, {} blob(s), largest {largest}", path.display(), d.blobs.len());
        }
        report.push(json!({"frame": path.display().to_string(), "mask": out.join(&name).display().to_string(),
            "foreground": fg, "blobs": d.blobs.iter().map(region_json).collect::<Vec<_>>()}));
        Ok(())
    })?;
    if format == crate::Format::Json {
        print_json(&json!({"frames": report}))?;
    }
    Ok(ExitCode::SUCCESS)
}

fn labels_cmd(image: PathBuf, t: u8, format: crate::Format) -> Result<ExitCode> {
    let img = read_gray(&image)?;
    let labels = label(&threshold(&img, t));
    let largest = labels.largest().map(|r| r.label);
    match format {
        crate::Format::Json => print_json(&json!({
            "regions": labels.regions.iter().map(region_json).collect::<Vec<_>>(), "largest": largest}))?,
        crate::Format::Text => {
            println!(
                "{} region(s) at threshold {t}; largest: {}",
                labels.regions.len(),
                largest.map_or("-".into(), |l| l.to_string())
            );
            for r in &labels.regions {
                println!(
                    "  {:>5}  area {:>7}  bbox {:?}  centroid ({:.1}, {:.1})",
                    r.label, r.area, r.bbox, r.centroid.0, r.centroid.1
                );
            }
        }
    }
    Ok(ExitCode::SUCCESS)
}

fn homography_cmd(a: PathBuf, b: PathBuf, seed: u64, format: crate::Format) -> Result<ExitCode> {
    let (ia, ib) = (read_gray(&a)?, read_gray(&b)?);
    let r = register::homography(&ia, &ib, seed)
        .ok_or_else(|| anyhow!("no homography between {} and {}: too few matches agree", a.display(), b.display()))?;
    let h: Vec<f64> = r.h.transpose().iter().copied().collect();
    match format {
        crate::Format::Json => {
            print_json(&json!({"h": h, "inliers": r.inliers, "matches": r.matches, "features": r.features.name()}))?
        }
        crate::Format::Text => {
            println!("{} matches ({}), {} inliers; H (maps A to B):", r.matches, r.features.name(), r.inliers);
            for r in h.chunks(3) {
                println!("  {:>12.6} {:>12.6} {:>12.6}", r[0], r[1], r[2]);
            }
        }
    }
    Ok(ExitCode::SUCCESS)
}

fn pose_cmd(
    a: PathBuf,
    b: PathBuf,
    focal: f64,
    centre: Option<String>,
    seed: u64,
    format: crate::Format,
) -> Result<ExitCode> {
    anyhow::ensure!(focal.is_finite() && focal > 0.0, "--focal {focal}: expected a length in pixels > 0");
    let (ia, ib) = (read_gray(&a)?, read_gray(&b)?);
    let centre = match centre.as_deref() {
        Some(t) => {
            let (x, y) = t.split_once(',').ok_or_else(|| anyhow!("--centre {t}: expected `x,y`"))?;
            let num = |v: &str| v.trim().parse::<f64>().ok().filter(|v| v.is_finite());
            (
                num(x).ok_or_else(|| anyhow!("--centre {t}: `{x}` is not a number"))?,
                num(y).ok_or_else(|| anyhow!("--centre {t}: `{y}` is not a number"))?,
            )
        }
        None => ((ia.width() as f64 - 1.0) / 2.0, (ia.height() as f64 - 1.0) / 2.0),
    };
    // The rotation-invariant features when the fast ones do not register the views.
    let found = register::homography(&ia, &ib, seed);
    let features = found.as_ref().map_or(register::Features::Orb, |r| r.features);
    let (src, dst) = match (features, &found) {
        (register::Features::Harris, _) => register::harris_matches(&ia, &ib),
        (register::Features::Warped, Some(r)) => {
            register::warped_matches(&ia, &ib, &r.h).unwrap_or_else(|| register::orb_matches(&ia, &ib))
        }
        _ => register::orb_matches(&ia, &ib),
    };
    // Sampson distance in normalised units: about one pixel squared over the focal squared.
    let cfg = Ransac { iterations: 2000, threshold: (1.0 / focal).powi(2), seed };
    let (m, inliers) = ransac_motion(&src, &dst, focal, centre, &cfg).ok_or_else(|| {
        anyhow!("no camera motion between {} and {}: {} matches", a.display(), b.display(), src.len())
    })?;
    let r: Vec<f64> = m.rotation.transpose().iter().copied().collect();
    let angle = ((m.rotation.trace() - 1.0) / 2.0).clamp(-1.0, 1.0).acos().to_degrees();
    let t = [m.translation.x, m.translation.y, m.translation.z];
    match format {
        crate::Format::Json => print_json(&json!({
            "rotation": r, "rotation_deg": angle, "translation": t, "inliers": inliers.len(),
            "matches": src.len(), "in_front": m.in_front, "features": features.name()
        }))?,
        crate::Format::Text => {
            println!(
                "{} matches ({}), {} inliers, {} in front of both cameras",
                src.len(),
                features.name(),
                inliers.len(),
                m.in_front
            );
            println!("rotation {angle:.3} degrees; unit translation ({:.4}, {:.4}, {:.4})", t[0], t[1], t[2]);
        }
    }
    Ok(ExitCode::SUCCESS)
}

fn stabilize_cmd(frames: PathBuf, out: PathBuf, seed: u64, format: crate::Format) -> Result<ExitCode> {
    crate::files::check_output(&out, &[&frames])?;
    std::fs::create_dir_all(&out).with_context(|| format!("cannot create {}", out.display()))?;
    let mut stab: Option<Stabilizer> = None;
    let mut report = Vec::new();
    for_each_frame(&frames, |path, img| -> Result<()> {
        let stab = stab.get_or_insert_with(|| Stabilizer::new(&img));
        let (h, inliers) = stab.estimate(&img, seed).unwrap_or((nalgebra::Matrix3::identity(), 0));
        let steady = compensate(&img, &h);
        let at = out.join(format!("{}.png", stem(path)));
        crate::files::write_via_temp(&at, |tmp| {
            steady
                .save_with_format(tmp, image::ImageFormat::Png)
                .with_context(|| format!("cannot write {}", at.display()))
        })?;
        let (dx, dy) = (h[(0, 2)], h[(1, 2)]);
        let rot = h[(1, 0)].atan2(h[(0, 0)]).to_degrees();
        if format == crate::Format::Text {
            println!("{}: shift ({dx:.2}, {dy:.2}) px, rotation {rot:.3} degrees, {inliers} inliers", path.display());
        }
        report.push(json!({"frame": path.display().to_string(), "affine": [h[(0, 0)], h[(0, 1)], dx, h[(1, 0)], h[(1, 1)], dy], "rotation_deg": rot, "inliers": inliers}));
        Ok(())
    })?;
    if format == crate::Format::Json {
        print_json(&json!({ "frames": report }))?;
    }
    Ok(ExitCode::SUCCESS)
}

fn distance_cmd(
    a: Option<PathBuf>,
    b: Option<PathBuf>,
    baseline: f64,
    x1: Option<f64>,
    x2: Option<f64>,
    format: crate::Format,
) -> Result<ExitCode> {
    anyhow::ensure!(baseline.is_finite() && baseline > 0.0, "--baseline {baseline}: expected metres > 0");
    let (x1, x2) = match (a, b, x1, x2) {
        (_, _, Some(x1), Some(x2)) => (x1, x2),
        (Some(a), Some(b), _, _) => {
            let width = |p: &Path| -> Result<f64> {
                let (w, _, _) = sortie::vision::tasks::largest_region(&read_gray(p)?)
                    .ok_or_else(|| anyhow!("{}: no region stands out from the background", p.display()))?;
                Ok(w as f64)
            };
            (width(&a)?, width(&b)?)
        }
        _ => bail!("give two images, or --x1 and --x2"),
    };
    let d = sortie::vision::distance::distance(baseline, x1, x2).map_err(|e| anyhow!("no distance: {e}"))?;
    match format {
        crate::Format::Json => print_json(&json!({"distance_m": d, "x1": x1, "x2": x2, "baseline_m": baseline}))?,
        crate::Format::Text => println!("distance {d:.3} m (x1 {x1}, x2 {x2}, baseline {baseline} m)"),
    }
    Ok(ExitCode::SUCCESS)
}

fn track_cmd(frames: PathBuf, format: crate::Format) -> Result<ExitCode> {
    let mut state: Option<(Mog, Tracker)> = None;
    let mut report = Vec::new();
    for_each_frame(&frames, |path, img| -> Result<()> {
        let (mog, tracker) = state.get_or_insert_with(|| {
            let (w, h) = img.dimensions();
            (Mog::new(w, h, MogParams::default()), Tracker::new(w, h, DnfParams::default()))
        });
        let d = mog.apply(&img, 0).map_err(|e| anyhow!("{}: {e}", path.display()))?;
        let t = tracker.step(&d.mask);
        if format == crate::Format::Text {
            println!(
                "{}: peak ({:.0}, {:.0}) activation {:.3} {}",
                path.display(),
                t.peak.0,
                t.peak.1,
                t.activation,
                if t.holds { "holds" } else { "lost" }
            );
        }
        report.push(json!({"frame": path.display().to_string(), "peak": [t.peak.0, t.peak.1], "activation": t.activation, "holds": t.holds}));
        Ok(())
    })?;
    if format == crate::Format::Json {
        print_json(&json!({"frames": report}))?;
    }
    Ok(ExitCode::SUCCESS)
}

fn saliency_cmd(image: PathBuf, template: Option<PathBuf>, format: crate::Format) -> Result<ExitCode> {
    let img = read_gray(&image)?;
    let s = saliency::most_salient(&img);
    let matched = match &template {
        Some(t) => {
            let t = read_gray(t)?;
            let radius = (s.bbox[2] - s.bbox[0]).max(s.bbox[3] - s.bbox[1]).max(16);
            Some(saliency::match_template(&img, &t, s.peak, radius))
        }
        None => None,
    };
    let mut v = json!({"peak": [s.peak.0, s.peak.1], "bbox": s.bbox, "value": s.value});
    match matched {
        Some(Some((score, at))) => v["match"] = json!({"score": score, "at": [at.0, at.1]}),
        Some(None) => v["match"] = Value::Null,
        None => {}
    }
    match format {
        crate::Format::Json => print_json(&v)?,
        crate::Format::Text => {
            println!("most salient at ({}, {}), region {:?}, saliency {:.3}", s.peak.0, s.peak.1, s.bbox, s.value);
            match matched {
                Some(Some((score, at))) => println!("template: NCC {score:.3} at ({}, {})", at.0, at.1),
                Some(None) => println!("template: no match (it fits nowhere near the salient region)"),
                None => {}
            }
        }
    }
    Ok(ExitCode::SUCCESS)
}

fn path_cmd(grid: PathBuf, from: String, to: String, size: u32, t: u8, format: crate::Format) -> Result<ExitCode> {
    let img = read_gray(&grid)?;
    let g = Grid::from_image(&img, size, t);
    let (f, goal) = (cell(&from)?, cell(&to)?);
    for (name, c) in [("--from", f), ("--to", goal)] {
        if c.0 >= g.width || c.1 >= g.height {
            bail!("{name} {},{} is outside the {}x{} grid", c.0, c.1, g.width, g.height);
        }
    }
    let path = bfs(&g, f, goal);
    match (format, &path) {
        (crate::Format::Json, p) => print_json(&json!({
            "length": p.as_ref().map(|p| p.len() - 1),
            "path": p.as_ref().map(|p| p.iter().map(|c| [c.0, c.1]).collect::<Vec<_>>()),
        }))?,
        (crate::Format::Text, Some(p)) => {
            let cells: Vec<String> = p.iter().map(|c| format!("({},{})", c.0, c.1)).collect();
            println!("path of {} steps: {}", p.len() - 1, cells.join(" "));
        }
        (crate::Format::Text, None) => println!("no path from {from} to {to}"),
    }
    if path.is_none() {
        return Ok(ExitCode::from(1));
    }
    Ok(ExitCode::SUCCESS)
}

// One parameter per flag of `vision synth`.
#[allow(clippy::too_many_arguments)]
fn synth_frames(
    out: PathBuf,
    frames: usize,
    seed: u64,
    jitter: f32,
    targets: usize,
    noise: f32,
    illumination: Option<String>,
    occlusion: Option<String>,
    ext: String,
) -> Result<ExitCode> {
    if ext != "png" && ext != "pgm" {
        bail!("--ext must be png or pgm, got `{ext}`");
    }
    anyhow::ensure!(jitter.is_finite() && jitter >= 0.0, "--jitter {jitter}: expected a number >= 0");
    anyhow::ensure!(noise.is_finite() && noise >= 0.0, "--noise {noise}: expected a number >= 0");
    ensure_empty(&out)?;
    let numbers = |flag: &str, text: &str, n: usize| -> Result<Vec<f64>> {
        let xs: Vec<f64> = text
            .split(',')
            .map(|x| x.trim().parse::<f64>())
            .collect::<Result<_, _>>()
            .map_err(|_| anyhow!("{flag} {text}: expected {n} comma-separated numbers"))?;
        anyhow::ensure!(
            xs.len() == n && xs.iter().all(|x| x.is_finite() && *x >= 0.0),
            "{flag} {text}: expected {n} comma-separated numbers >= 0"
        );
        Ok(xs)
    };
    let illumination = match illumination.as_deref() {
        Some(t) => {
            let v = numbers("--illumination", t, 3)?;
            Some((v[0] as usize, v[1] as usize, v[2] as f32))
        }
        None => None,
    };
    let occlusion = match occlusion.as_deref() {
        Some(t) => {
            let v = numbers("--occlusion", t, 2)?;
            Some((v[0] as usize, v[1] as usize))
        }
        None => None,
    };
    std::fs::create_dir_all(out.join("truth")).with_context(|| format!("cannot create {}", out.display()))?;
    let cfg = Config { frames, seed, jitter, targets, noise, illumination, occlusion, ..Config::default() };
    let seq = generate(&cfg);
    let mut truth = Vec::new();
    for (k, f) in seq.iter().enumerate() {
        f.image.save(out.join(format!("frame{k:04}.{ext}")))?;
        f.mask.save(out.join("truth").join(format!("frame{k:04}.png")))?;
        truth.push(json!({"frame": format!("frame{k:04}.{ext}"), "targets": f.targets.iter().map(|t| [t.0, t.1]).collect::<Vec<_>>(),
            "jitter": [f.jitter.0, f.jitter.1], "occluded": f.occluded}));
    }
    std::fs::write(out.join("truth").join("truth.json"), serde_json::to_string_pretty(&json!({"frames": truth}))?)?;
    println!(
        "{} frames in {}; truth masks and truth.json in {}",
        seq.len(),
        out.display(),
        out.join("truth").display()
    );
    Ok(ExitCode::SUCCESS)
}
