//! `sortie run --plot FILE.svg|FILE.png`: the scenario posterior over time, one line per
//! scenario with the flown one marked, and the placement per slice underneath (the shape
//! of the paper's Fig. 18). The font is embedded, so PNGs render the same on any machine.

use crate::report::Record;
use anyhow::{Context, Result, anyhow, bail};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::path::Path;

const FONT: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");
const WIDTH: u32 = 1100;
const CHART_HEIGHT: u32 = 460;
const ROW: u32 = 16;
/// Above this many slices the per-slice placement strip would be unreadable; the plot says
/// so and the placements stay in the text, JSON and CSV output.
const STRIP_MAX: usize = 40;

/// `.svg` or `.png`, or an error before any work is done.
pub fn check_extension(path: &Path) -> Result<()> {
    match path.extension().and_then(|x| x.to_str()) {
        Some("svg" | "png") => Ok(()),
        _ => bail!("--plot {}: the file must end in .svg or .png", path.display()),
    }
}

/// Short names for the placement strip: `motion_detection` -> `MD`.
fn abbreviation(task: &str) -> String {
    task.split('_').filter_map(|w| w.chars().next()).collect::<String>().to_uppercase()
}

/// Registers the bundled font as `sans-serif` (twice is harmless; it is valid by
/// construction).
pub fn register_font() -> Result<()> {
    plotters::style::register_font("sans-serif", FontStyle::Normal, FONT).map_err(|_| anyhow!("bundled font"))
}

/// Draws `history` (one record per slice) into `path`.
pub fn draw(path: &Path, states: &[String], history: &[Record]) -> Result<()> {
    register_font()?;
    let lines = if history.len() > STRIP_MAX {
        1
    } else {
        history.iter().map(|r| r.placement.split(' ').count()).max().unwrap_or(1) as u32
    };
    let height = CHART_HEIGHT + 40 + (lines + 1) * ROW + 30;
    crate::files::write_via_temp(path, |tmp| {
        let res = if path.extension().is_some_and(|x| x == "png") {
            let root = BitMapBackend::new(tmp, (WIDTH, height)).into_drawing_area();
            render(&root, states, history).map_err(|e| anyhow!("{e}"))
        } else {
            let root = SVGBackend::new(tmp, (WIDTH, height)).into_drawing_area();
            render(&root, states, history).map_err(|e| anyhow!("{e}"))
        };
        res.with_context(|| format!("cannot draw {}", path.display()))
    })
}

/// Axes for posteriors over `slices` slices: t across, probability up.
#[allow(clippy::type_complexity)]
fn posterior_chart<'a, DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    caption: &str,
    slices: usize,
) -> Result<
    ChartContext<'a, DB, Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>>,
    DrawingAreaErrorKind<DB::ErrorType>,
> {
    let n = slices.max(1) as f64;
    let mut chart = ChartBuilder::on(area)
        .caption(caption, ("sans-serif", 18))
        .margin(12)
        .x_label_area_size(36)
        .y_label_area_size(56)
        .build_cartesian_2d(-0.5f64..n - 0.5, 0f64..1.02f64)?;
    chart
        .configure_mesh()
        .x_desc("t (slice)")
        .y_desc("posterior")
        .x_labels(slices.clamp(2, 30))
        .x_label_formatter(&|x| format!("{x:.0}"))
        .draw()?;
    Ok(chart)
}

fn render<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    states: &[String],
    history: &[Record],
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    root.fill(&WHITE)?;
    let (upper, _) = root.split_vertically(CHART_HEIGHT);
    let caption = "Scenario posterior P(S | evidence) per slice; filled dots: the scenario flown next";
    let mut chart = posterior_chart(&upper, caption, history.len())?;
    for (k, name) in states.iter().enumerate() {
        let color = Palette99::pick(k).to_rgba();
        let points: Vec<(f64, f64)> =
            history.iter().map(|r| (r.t as f64, r.posterior.get(k).copied().unwrap_or(0.0))).collect();
        chart
            .draw_series(LineSeries::new(points.clone(), color.stroke_width(2)))?
            .label(name.as_str())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2)));
        let chosen = history.iter().zip(&points).filter(|(r, _)| r.decision == Some(k as u16));
        chart.draw_series(chosen.map(|(_, &p)| Circle::new(p, 5, color.filled())))?;
    }
    chart.configure_series_labels().background_style(WHITE.mix(0.85)).border_style(BLACK).draw()?;
    // The placement strip: under each slice, the flown scenario and its tasks' sites.
    let label = TextStyle::from(("sans-serif", 12).into_font()).pos(Pos::new(HPos::Center, VPos::Top));
    let top = CHART_HEIGHT as i32 + 8;
    if history.len() > STRIP_MAX {
        let note = format!("{} slices: the placement per slice is in the text, JSON and CSV output", history.len());
        root.draw(&Text::new(note, (8, top), ("sans-serif", 12)))?;
        return root.present();
    }
    root.draw(&Text::new("flown / placement:", (8, top), ("sans-serif", 12)))?;
    for r in history {
        let (x, _) = chart.backend_coord(&(r.t as f64, 0.0));
        let scenario = r.decision.and_then(|k| states.get(k as usize)).map_or("-", String::as_str);
        root.draw(&Text::new(scenario.to_string(), (x, top + ROW as i32), label.clone()))?;
        for (j, pair) in r.placement.split(' ').enumerate() {
            let short = match pair.split_once('=') {
                Some((task, site)) => format!("{}={site}", abbreviation(task)),
                None => pair.to_string(),
            };
            root.draw(&Text::new(short, (x, top + ROW as i32 * (j as i32 + 2)), label.clone()))?;
        }
    }
    let mut tasks: Vec<String> = history
        .iter()
        .flat_map(|r| r.placement.split(' ').filter_map(|p| p.split_once('=').map(|(t, _)| t.to_string())))
        .collect();
    tasks.sort();
    tasks.dedup();
    let legend: Vec<String> = tasks.iter().map(|t| format!("{} = {t}", abbreviation(t))).collect();
    let bottom = root.dim_in_pixel().1 as i32 - 22;
    root.draw(&Text::new(legend.join("   "), (8, bottom), ("sans-serif", 12)))?;
    root.present()
}

/// `sortie smooth --plot`: one variable's posterior per slice, smoothed (given the whole
/// trace, solid) beside filtered (given the slices so far, dashed), one colour per state.
pub fn draw_smoothed(
    path: &Path,
    var: &str,
    states: &[String],
    smoothed: &[Vec<f64>],
    filtered: &[Vec<f64>],
) -> Result<()> {
    register_font()?;
    crate::files::write_via_temp(path, |tmp| {
        let caption = format!("P({var} | evidence) per slice: smoothed (solid) and filtered (dashed)");
        let res = if path.extension().is_some_and(|x| x == "png") {
            let root = BitMapBackend::new(tmp, (WIDTH, CHART_HEIGHT)).into_drawing_area();
            render_smoothed(&root, &caption, states, smoothed, filtered).map_err(|e| anyhow!("{e}"))
        } else {
            let root = SVGBackend::new(tmp, (WIDTH, CHART_HEIGHT)).into_drawing_area();
            render_smoothed(&root, &caption, states, smoothed, filtered).map_err(|e| anyhow!("{e}"))
        };
        res.with_context(|| format!("cannot draw {}", path.display()))
    })
}

fn render_smoothed<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    caption: &str,
    states: &[String],
    smoothed: &[Vec<f64>],
    filtered: &[Vec<f64>],
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    root.fill(&WHITE)?;
    let mut chart = posterior_chart(root, caption, smoothed.len())?;
    for (k, name) in states.iter().enumerate() {
        let color = Palette99::pick(k).to_rgba();
        let line = |rows: &[Vec<f64>]| -> Vec<(f64, f64)> {
            rows.iter().enumerate().map(|(t, p)| (t as f64, p.get(k).copied().unwrap_or(0.0))).collect()
        };
        chart
            .draw_series(LineSeries::new(line(smoothed), color.stroke_width(2)))?
            .label(format!("{name} (smoothed)"))
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2)));
        chart.draw_series(DashedLineSeries::new(line(filtered), 6, 4, color.stroke_width(1)))?;
    }
    chart.configure_series_labels().background_style(WHITE.mix(0.85)).border_style(BLACK).draw()?;
    root.present()
}
