//! The PNG plots of a run, after the figures of the paper (Caccavale et al. 2014): the
//! end-effector path in 3D (Fig. 3), the end-effector errors (Fig. 4), the vehicle and joint
//! errors (Fig. 5), and the Lyapunov functions `V_o`, `V_i` of the controller.
//!
//! Every plot is drawn with `plotters` on a bitmap. Long series are decimated (min/max per
//! bucket, so peaks stay visible), non-finite samples are left out (the line is broken there),
//! and every failure of the drawing (e.g. no font found by fontconfig) becomes
//! [`HarnessError::Output`] naming the file.

use std::error::Error;
use std::path::Path;

use plotters::coord::Shift;
use plotters::coord::ranged1d::{AsRangedCoord, ValueFormatter};
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use crate::HarnessError;
use crate::checks::InnerDecision;
use crate::run::{Outcome, RunRecord};

/// Size of every image (pixels).
const SIZE: (u32, u32) = (1200, 900);
/// At most this many points are drawn per line (the series are decimated beyond).
const MAX_POINTS: usize = 4000;
/// The font family (resolved by fontconfig).
const FONT: &str = "sans-serif";
/// Colour of the run with the adaptive term (`on`).
const ON_COLOR: RGBColor = RGBColor(0, 70, 220);
/// Colour of the run without the adaptive term (`off`).
const OFF_COLOR: RGBColor = RGBColor(220, 20, 20);
/// Colour of the desired path in Fig. 3.
const DESIRED_COLOR: RGBColor = RGBColor(20, 20, 20);
/// Yaw of the 3D view (rad); the axis names of Fig. 3 are placed for this view.
const YAW: f64 = 0.6;
/// Lowest value drawn on the logarithmic Lyapunov plot, relative to the largest one.
const LOG_FLOOR: f64 = 1e-12;

/// File of the end-effector path (Fig. 3), relative to the results folder.
const FIG3: &str = "fig3_path.png";
/// File of the end-effector errors (Fig. 4).
const FIG4: &str = "fig4_end_effector_errors.png";
/// File of the vehicle and joint errors (Fig. 5).
const FIG5: &str = "fig5_motion_errors.png";
/// File of the Lyapunov functions.
const LYAPUNOV: &str = "lyapunov.png";
/// The inner-loop Lyapunov decision: the errors against their ultimate bounds.
const DECISION: &str = "lyapunov_decision.png";

/// A drawing area on a PNG file.
type Area<'a> = DrawingArea<BitMapBackend<'a>, Shift>;
/// Picks an error series (of one panel) from a run.
type Select = fn(&RunRecord) -> &[f64];
/// What the drawing functions return; the error is turned into [`HarnessError::Output`].
type DrawResult = Result<(), Box<dyn Error>>;

/// Writes the PNG plots of a run into `dir` and returns their file names (relative to `dir`).
/// `on` is the run with the adaptive term, `off` the run without (when compared).
///
/// The 3D path (`fig3_path.png`) is drawn only when `on` recorded the desired and actual
/// end-effector positions (`trajectory.p_ed[1..3]`, `plant.p_e[1..3]`); the other plots come
/// from the error series and are always written.
pub fn write_plots(
    dir: &Path,
    on: &RunRecord,
    off: Option<&RunRecord>,
    decision: Option<&InnerDecision>,
    marks: &[Mark],
) -> Result<Vec<String>, HarnessError> {
    std::fs::create_dir_all(dir).map_err(|e| HarnessError::Output {
        path: dir.to_path_buf(),
        problem: e.to_string(),
    })?;
    let runs: Vec<(&RunRecord, RGBColor)> = std::iter::once((on, ON_COLOR))
        .chain(off.map(|r| (r, OFF_COLOR)))
        .collect();
    let mut written = Vec::new();
    let mut write = |name: &str, draw: &dyn Fn(&Path) -> DrawResult| -> Result<(), HarnessError> {
        let path = dir.join(name);
        draw(&path).map_err(|e| {
            let e = e.to_string();
            let hint = if e.to_lowercase().contains("font") {
                " (plotters finds fonts through fontconfig: is a TrueType font such as fonts-dejavu-core installed?)"
            } else {
                ""
            };
            HarnessError::Output {
                path: path.clone(),
                problem: format!("cannot draw the plot: {e}{hint}"),
            }
        })?;
        written.push(name.to_owned());
        Ok(())
    };
    if let Some(paths) = EndEffectorPaths::from_record(on) {
        write(FIG3, &|p| draw_path(p, &paths, &run_label(on)))?;
    }
    write(FIG4, &|p| draw_end_effector_errors(p, &runs, marks))?;
    write(FIG5, &|p| draw_motion_errors(p, &runs, marks))?;
    write(LYAPUNOV, &|p| draw_lyapunov(p, &runs, marks))?;
    if let Some(d) = decision {
        write(DECISION, &|p| draw_decision(p, on, d, marks))?;
    }
    Ok(written)
}

/// An event marked on every time axis by a vertical line: the end of the transient, a
/// payload's pick-up or release.
#[derive(Debug, Clone)]
pub struct Mark {
    /// When (s).
    pub time: f64,
    /// What (drawn beside the line).
    pub label: String,
}

impl Mark {
    /// The marks of a run of a scenario whose transient ends at `transient_end` (s): that end,
    /// and the windows the tracking figures leave out after a payload's pick-up or release.
    pub fn of_run(r: &RunRecord, transient_end: f64) -> Vec<Mark> {
        Mark::events(transient_end, &r.plant.payload)
    }

    /// The marks of a transient that ends at `transient_end` (s) and of the payload `p`.
    pub fn events(transient_end: f64, p: &aerial_arm_sim::PayloadConfig) -> Vec<Mark> {
        let mut marks = vec![Mark {
            time: transient_end,
            label: "transient ends".into(),
        }];
        if p.mass > 0.0 {
            for (t, what) in [
                (p.pick_time, "payload picked up"),
                (p.release_time, "released"),
            ] {
                if t >= 0.0 {
                    marks.push(Mark {
                        time: t,
                        label: what.into(),
                    });
                }
            }
        }
        marks
    }
}

/// How much of a run's colour a 2D line gets: two runs that overlap show both (their blend),
/// neither hides the other.
const LINE_ALPHA: f64 = 0.6;

/// The legend label of a run: whether the adaptive term was on, and when it stopped early.
fn run_label(r: &RunRecord) -> String {
    let base = if r.adaptive {
        "adaptive on"
    } else {
        "adaptive off"
    };
    match &r.outcome {
        Outcome::Completed => base.to_owned(),
        Outcome::Stopped { time, .. } => format!("{base} (stopped at t = {time:.2} s)"),
    }
}

// ---------------------------------------------------------------------------------------------
// Series preparation

/// One line of a 2D chart: its colour and finite segments (already decimated).
struct Line {
    color: RGBColor,
    segments: Vec<Vec<(f64, f64)>>,
}

impl Line {
    /// The line of `y` against `t` (the shorter length wins), split at non-finite samples and
    /// decimated to about [`MAX_POINTS`] points in all.
    fn new(color: RGBColor, t: &[f64], y: &[f64]) -> Self {
        let segments = finite_segments(t.iter().zip(y).map(|(&t, &y)| [t, y]));
        let total: usize = segments.iter().map(Vec::len).sum();
        let segments = segments
            .into_iter()
            .map(|s| {
                let budget = budget(s.len(), total);
                decimate_min_max(&s, budget)
                    .into_iter()
                    .map(|[t, y]| (t, y))
                    .collect()
            })
            .collect();
        Self { color, segments }
    }

    /// All drawn points.
    fn points(&self) -> impl Iterator<Item = &(f64, f64)> {
        self.segments.iter().flatten()
    }

    /// Whether nothing is drawn.
    fn is_empty(&self) -> bool {
        self.segments.iter().all(Vec::is_empty)
    }
}

/// The share of [`MAX_POINTS`] a segment of `len` points out of `total` may use.
fn budget(len: usize, total: usize) -> usize {
    if total <= MAX_POINTS {
        len
    } else {
        (MAX_POINTS * len / total).max(4)
    }
}

/// Splits a sequence of points into runs of points whose coordinates are all finite.
fn finite_segments<const N: usize>(points: impl Iterator<Item = [f64; N]>) -> Vec<Vec<[f64; N]>> {
    let mut segments = Vec::new();
    let mut current = Vec::new();
    for p in points {
        if p.iter().all(|x| x.is_finite()) {
            current.push(p);
        } else if !current.is_empty() {
            segments.push(std::mem::take(&mut current));
        }
    }
    if !current.is_empty() {
        segments.push(current);
    }
    segments
}

/// Keeps at most about `max_points` points of a time series: per bucket of consecutive samples,
/// the minimum and the maximum of `y` (in time order), plus the first and last sample, so that
/// peaks survive the decimation.
fn decimate_min_max(points: &[[f64; 2]], max_points: usize) -> Vec<[f64; 2]> {
    let n = points.len();
    if n <= max_points.max(4) {
        return points.to_vec();
    }
    let buckets = (max_points / 2).max(1);
    let mut keep = Vec::with_capacity(2 * buckets + 2);
    keep.push(0);
    for b in 0..buckets {
        let (start, end) = (b * n / buckets, (b + 1) * n / buckets);
        if start >= end {
            continue;
        }
        let (mut lo, mut hi) = (start, start);
        for (k, p) in points.iter().enumerate().take(end).skip(start) {
            if p[1] < points[lo][1] {
                lo = k;
            }
            if p[1] > points[hi][1] {
                hi = k;
            }
        }
        keep.push(lo.min(hi));
        keep.push(lo.max(hi));
    }
    keep.push(n - 1);
    keep.dedup();
    keep.into_iter().map(|k| points[k]).collect()
}

/// Keeps at most about `max_points` points of a smooth path (every k-th point, and the last).
fn decimate_stride<T: Copy>(points: &[T], max_points: usize) -> Vec<T> {
    let n = points.len();
    if n <= max_points.max(2) {
        return points.to_vec();
    }
    let stride = n.div_ceil(max_points.max(2) - 1);
    let mut out: Vec<T> = points.iter().step_by(stride).copied().collect();
    if !(n - 1).is_multiple_of(stride) {
        out.push(points[n - 1]);
    }
    out
}

/// `[min, max]` of finite values, `None` when there is none.
fn bounds(values: impl Iterator<Item = f64>) -> Option<(f64, f64)> {
    values.filter(|v| v.is_finite()).fold(None, |acc, v| {
        Some(acc.map_or((v, v), |(lo, hi): (f64, f64)| (lo.min(v), hi.max(v))))
    })
}

/// The time axis of a set of lines (`0..1` when they are all empty).
fn time_range(lines: &[Line]) -> (f64, f64) {
    match bounds(lines.iter().flat_map(Line::points).map(|p| p.0)) {
        Some((lo, hi)) if hi > lo => (lo, hi),
        Some((lo, _)) => (lo, lo + 1.0),
        None => (0.0, 1.0),
    }
}

/// The linear value axis of a set of error norms: from 0 (or the minimum when negative) to 5 %
/// above the maximum.
fn value_range(lines: &[Line]) -> (f64, f64) {
    let (lo, hi) = bounds(lines.iter().flat_map(Line::points).map(|p| p.1)).unwrap_or((0.0, 1.0));
    let lo = lo.min(0.0);
    let hi = hi.max(0.0);
    let span = hi - lo;
    if span > 0.0 && span.is_finite() {
        (lo, hi + 0.05 * span)
    } else {
        (lo, lo + 1.0)
    }
}

/// Tick labels of a linear axis spanning `span`: a fixed number of decimals suited to the span
/// (scientific notation for very small or large spans), never `-0`.
fn linear_ticks(span: f64) -> impl Fn(&f64) -> String {
    let scientific = !(1e-4..1e5).contains(&span.abs());
    let decimals = (-(span.abs() / 10.0).log10()).ceil().clamp(0.0, 6.0) as usize;
    move |v: &f64| {
        let v = if *v == 0.0 { 0.0 } else { *v };
        let s = if scientific {
            format!("{v:.2e}")
        } else {
            format!("{v:.decimals$}")
        };
        match s.strip_prefix('-') {
            Some(rest) if rest.chars().all(|c| c == '0' || c == '.') => rest.to_owned(),
            _ => s,
        }
    }
}

/// Tick labels of a logarithmic axis: `1e-6` for powers of ten, `2.5e-6` otherwise.
fn log_ticks(v: &f64) -> String {
    let exponent = v.log10().round();
    if (v / 10f64.powf(exponent) - 1.0).abs() < 1e-6 {
        format!("1e{}", exponent as i32)
    } else {
        format!("{v:.1e}")
    }
}

// ---------------------------------------------------------------------------------------------
// 2D charts

/// Draws one panel of lines versus time into `area`.
fn draw_panel<DB, Y>(
    area: &DrawingArea<DB, Shift>,
    title: &str,
    y_desc: &str,
    (y_range, y_ticks): (Y, &dyn Fn(&f64) -> String),
    lines: &[Line],
    marks: &[Mark],
) -> DrawResult
where
    DB: DrawingBackend,
    DB::ErrorType: 'static,
    Y: AsRangedCoord<Value = f64>,
    Y::CoordDescType: ValueFormatter<f64>,
{
    let title = if lines.iter().all(Line::is_empty) {
        format!("{title} (no data)")
    } else {
        title.to_owned()
    };
    let (t0, t1) = time_range(lines);
    let t_ticks = linear_ticks(t1 - t0);
    let mut chart = ChartBuilder::on(area)
        .caption(&title, (FONT, 22))
        .margin(12)
        .x_label_area_size(48)
        .y_label_area_size(90)
        .build_cartesian_2d(t0..t1, y_range)?;
    chart
        .configure_mesh()
        .x_desc("time [s]")
        .y_desc(y_desc)
        .x_label_formatter(&t_ticks)
        .y_label_formatter(y_ticks)
        .label_style((FONT, 15))
        .axis_desc_style((FONT, 17))
        .light_line_style(BLACK.mix(0.06))
        .bold_line_style(BLACK.mix(0.18))
        .draw()?;
    // The first line (the `on` run) is drawn last, on top, each partly transparent so that an
    // overlapped line still shows. Width 1: plotters draws wider lines as polygons with
    // unlimited miters, which shoot far out of the chart at sharp peaks.
    for line in lines.iter().rev() {
        for seg in &line.segments {
            chart.draw_series(LineSeries::new(
                seg.iter().copied(),
                line.color.mix(LINE_ALPHA),
            ))?;
        }
    }
    // The events, as vertical dashed lines across the panel with their label at the top.
    let (y_lo, y_hi) = {
        let r = chart.y_range();
        (r.start, r.end)
    };
    for m in marks.iter().filter(|m| m.time > t0 && m.time < t1) {
        let style = BLACK.mix(0.55).stroke_width(1);
        chart.draw_series(DashedLineSeries::new(
            [(m.time, y_lo), (m.time, y_hi)],
            6,
            4,
            style,
        ))?;
        let anchor = Pos::new(HPos::Left, VPos::Top);
        chart.draw_series(std::iter::once(Text::new(
            format!(" {}", m.label),
            (m.time, y_hi),
            TextStyle::from((FONT, 14))
                .color(&BLACK.mix(0.7))
                .pos(anchor),
        )))?;
    }
    Ok(())
}

/// A bitmap of [`SIZE`] at `path`, filled white, with a title and a legend row (`entries`,
/// one line sample and label each) on top; returns the root and the area below the header.
fn figure<'a>(
    path: &'a Path,
    title: &str,
    entries: &[(String, RGBColor)],
) -> Result<(Area<'a>, Area<'a>), Box<dyn Error>> {
    let root = BitMapBackend::new(path, SIZE).into_drawing_area();
    root.fill(&WHITE)?;
    let (header, body) = root.split_vertically(if entries.is_empty() { 50 } else { 84 });
    let legend_row = header.titled(title, (FONT, 28))?;
    let style = TextStyle::from((FONT, 17)).color(&BLACK);
    let (sample, gap, spacing) = (30, 8, 36);
    let widths = entries
        .iter()
        .map(|(label, _)| {
            legend_row
                .estimate_text_size(label, &style)
                .map(|(w, _)| w as i32)
        })
        .collect::<Result<Vec<_>, _>>()?;
    let total: i32 = widths.iter().map(|w| sample + gap + w).sum::<i32>()
        + spacing * (widths.len() as i32 - 1).max(0);
    let (width, height) = legend_row.dim_in_pixel();
    let (mut x, y) = ((width as i32 - total).max(0) / 2, height as i32 / 2);
    let style = style.pos(Pos::new(HPos::Left, VPos::Center));
    for ((label, color), w) in entries.iter().zip(widths) {
        legend_row.draw(&PathElement::new(
            vec![(x, y), (x + sample, y)],
            color.stroke_width(3),
        ))?;
        legend_row.draw(&Text::new(
            label.as_str(),
            (x + sample + gap, y),
            style.clone(),
        ))?;
        x += sample + gap + w + spacing;
    }
    Ok((root, body))
}

/// Draws stacked panels (title, y description, selected series) for all runs into `path`.
fn draw_stacked(
    path: &Path,
    title: &str,
    runs: &[(&RunRecord, RGBColor)],
    panels: &[(&str, &str, Select)],
    marks: &[Mark],
) -> DrawResult {
    let entries: Vec<(String, RGBColor)> = runs
        .iter()
        .map(|(r, color)| (run_label(r), *color))
        .collect();
    let (root, body) = figure(path, title, &entries)?;
    let areas = body.split_evenly((panels.len(), 1));
    for (area, (panel_title, y_desc, select)) in areas.iter().zip(panels) {
        let lines: Vec<Line> = runs
            .iter()
            .map(|(r, color)| Line::new(*color, &r.errors.time, select(r)))
            .collect();
        let (lo, hi) = value_range(&lines);
        // Each run's maximum in the title: the lines may lie on each other.
        let maxima: Vec<String> = runs
            .iter()
            .map(|(r, _)| {
                let m = select(r)
                    .iter()
                    .copied()
                    .filter(|x| x.is_finite())
                    .fold(f64::NAN, f64::max);
                format!("{} max {m:.4}", if r.adaptive { "on" } else { "off" })
            })
            .collect();
        let title = format!("{panel_title} ({}, whole run)", maxima.join(", "));
        draw_panel(
            area,
            &title,
            y_desc,
            (lo..hi, &linear_ticks(hi - lo)),
            &lines,
            marks,
        )?;
    }
    root.present()?;
    Ok(())
}

/// Fig. 4: the norms of the end-effector position and orientation errors.
fn draw_end_effector_errors(
    path: &Path,
    runs: &[(&RunRecord, RGBColor)],
    marks: &[Mark],
) -> DrawResult {
    draw_stacked(
        path,
        "End-effector errors (Fig. 4)",
        runs,
        &[
            ("end-effector position error", "||e_p|| [m]", |r| {
                &r.errors.e_p
            }),
            (
                "end-effector orientation error",
                "||e_o|| [1] (~ angle/2 in rad)",
                |r| &r.errors.e_o,
            ),
        ],
        marks,
    )
}

/// Fig. 5: the norms of the vehicle position, vehicle orientation and joint errors.
fn draw_motion_errors(path: &Path, runs: &[(&RunRecord, RGBColor)], marks: &[Mark]) -> DrawResult {
    draw_stacked(
        path,
        "Vehicle and joint errors (Fig. 5)",
        runs,
        &[
            ("vehicle position error", "||p_r - p|| [m]", |r| {
                &r.errors.vehicle_position
            }),
            ("vehicle orientation error", "||phi_r - phi|| [rad]", |r| {
                &r.errors.vehicle_orientation
            }),
            ("joint error", "||q_r - q|| [rad]", |r| &r.errors.joints),
        ],
        marks,
    )
}

/// The Lyapunov functions `V_o`, `V_i` of the runs (adaptive on, and off when compared), on a
/// logarithmic axis when some value is positive (non-positive and tiny values are drawn at a
/// floor [`LOG_FLOOR`] times the maximum), on a linear one otherwise.
fn draw_lyapunov(path: &Path, runs: &[(&RunRecord, RGBColor)], marks: &[Mark]) -> DrawResult {
    let mut series: Vec<(String, &[f64], &[f64], RGBColor)> = Vec::new();
    for (r, _) in runs {
        let (c_o, c_i) = if r.adaptive {
            (ON_COLOR, RGBColor(0, 150, 60))
        } else {
            (OFF_COLOR, RGBColor(230, 140, 0))
        };
        let label = run_label(r);
        series.push((format!("V_o, {label}"), &r.errors.time, &r.errors.v_o, c_o));
        series.push((format!("V_i, {label}"), &r.errors.time, &r.errors.v_i, c_i));
    }
    // V_o is the CLIK's: the adaptive term acts below it, so the runs' V_o may coincide and
    // the one drawn on top hides the other; say so.
    let coincide = runs.len() == 2 && {
        let (a, b) = (&runs[0].0.errors.v_o, &runs[1].0.errors.v_o);
        a.len() == b.len()
            && a.iter()
                .zip(b)
                .all(|(x, y)| (x - y).abs() <= 1e-9 * x.abs().max(y.abs()))
    };
    let title = if coincide {
        "Lyapunov functions V_o (45) and V_i (40); V_o is the same with and without the adaptive term"
    } else {
        "Lyapunov functions V_o (45) and V_i (40)"
    };
    let max = bounds(series.iter().flat_map(|s| s.2.iter().copied())).map(|b| b.1);
    let entries: Vec<(String, RGBColor)> =
        series.iter().map(|(l, _, _, c)| (l.clone(), *c)).collect();
    let (root, body) = figure(path, title, &entries)?;
    let y_desc = "V [1] (weighted squared errors)";
    match max {
        Some(max) if max > 0.0 => {
            let floor = (max * LOG_FLOOR).max(f64::MIN_POSITIVE);
            let mut clamped = false;
            let lines: Vec<Line> = series
                .iter()
                .map(|(_, t, v, color)| {
                    let v: Vec<f64> = v
                        .iter()
                        .map(|&x| {
                            if x.is_finite() && x < floor {
                                clamped = true;
                                floor
                            } else {
                                x
                            }
                        })
                        .collect();
                    Line::new(*color, t, &v)
                })
                .collect();
            let lo =
                bounds(lines.iter().flat_map(Line::points).map(|p| p.1)).map_or(floor, |b| b.0);
            // At least one decade, with some room below and above (5 % of the decades).
            let lo = (lo / 2.0).min(max / 10.0).max(floor / 2.0);
            let hi = max * 10f64.powf(0.05 * (max / lo).log10());
            let subtitle = if clamped {
                format!(
                    "V_o and V_i versus time (log scale; values below {floor:.1e} drawn at {floor:.1e})"
                )
            } else {
                "V_o and V_i versus time (log scale)".to_owned()
            };
            draw_panel(
                &body,
                &subtitle,
                y_desc,
                ((lo..hi).log_scale(), &log_ticks),
                &lines,
                marks,
            )?;
        }
        _ => {
            let lines: Vec<Line> = series
                .iter()
                .map(|(_, t, v, color)| Line::new(*color, t, v))
                .collect();
            let (lo, hi) = match bounds(lines.iter().flat_map(Line::points).map(|p| p.1)) {
                Some((lo, hi)) if hi > lo => (lo - 0.05 * (hi - lo), hi + 0.05 * (hi - lo)),
                Some((lo, _)) => (lo - 1.0, lo + 1.0),
                None => (0.0, 1.0),
            };
            let ticks = linear_ticks(hi - lo);
            draw_panel(
                &body,
                "V_o and V_i versus time (linear scale)",
                y_desc,
                (lo..hi, &ticks),
                &lines,
                marks,
            )?;
        }
    }
    root.present()?;
    Ok(())
}

/// The inner-loop decision of a run: per group of channels (vehicle position; yaw, pitch, roll;
/// joints), the largest `|z_i| / r_i` (error over its channel's ultimate bound) against time on
/// a logarithmic axis, with the bound at 1.
fn draw_decision(path: &Path, r: &RunRecord, d: &InnerDecision, marks: &[Mark]) -> DrawResult {
    let groups: [(&str, std::ops::Range<usize>, RGBColor); 3] = [
        ("vehicle position channels", 0..3, ON_COLOR),
        ("yaw, pitch, roll channels", 3..6, RGBColor(0, 150, 60)),
        ("joint channels", 6..11, OFF_COLOR),
    ];
    let series: Vec<Vec<f64>> = groups
        .iter()
        .map(|(_, range, _)| {
            (0..d.time.len())
                .map(|k| {
                    d.channels[range.clone()]
                        .iter()
                        .map(|c| c.z_over_bound.get(k).copied().unwrap_or(f64::NAN))
                        .fold(f64::NEG_INFINITY, f64::max)
                })
                .collect()
        })
        .collect();
    let mut entries: Vec<(String, RGBColor)> = groups
        .iter()
        .map(|(l, _, c)| ((*l).to_owned(), *c))
        .collect();
    entries.push(("ultimate bound".to_owned(), BLACK));
    let title = format!("Inner-loop Lyapunov decision: {}", run_label(r));
    let (root, body) = figure(path, &title, &entries)?;
    let floor = 1e-6;
    let mut lines: Vec<Line> = groups
        .iter()
        .zip(&series)
        .map(|((_, _, color), v)| {
            let v: Vec<f64> = v.iter().map(|&x| x.max(floor)).collect();
            Line::new(*color, &d.time, &v)
        })
        .collect();
    let (t0, t1) = (
        d.time.first().copied().unwrap_or(0.0),
        d.time.last().copied().unwrap_or(1.0),
    );
    lines.push(Line::new(BLACK, &[t0, t1], &[1.0, 1.0]));
    let hi = bounds(lines.iter().flat_map(Line::points).map(|p| p.1))
        .map_or(10.0, |b| b.1)
        .max(1.0)
        * 3.0;
    let lo = bounds(lines.iter().flat_map(Line::points).map(|p| p.1))
        .map_or(floor, |b| b.0)
        .max(floor)
        / 3.0;
    draw_panel(
        &body,
        "largest |z_i| / r_i of each group after the transient (below 1: inside the bound its residual implies; log scale)",
        "|z| / r [1]",
        ((lo..hi).log_scale(), &log_ticks),
        &lines,
        marks,
    )?;
    root.present()?;
    Ok(())
}

// ---------------------------------------------------------------------------------------------
// Fig. 3: the 3D path

/// The desired and actual end-effector paths of a run, as finite, decimated segments.
struct EndEffectorPaths {
    desired: Vec<Vec<[f64; 3]>>,
    actual: Vec<Vec<[f64; 3]>>,
}

impl EndEffectorPaths {
    /// The paths from the recorded columns; `None` when they were not recorded.
    fn from_record(r: &RunRecord) -> Option<Self> {
        let xyz = |base: &str| -> Option<Vec<Vec<[f64; 3]>>> {
            let col = |k: usize| {
                let name = format!("{base}[{k}]");
                r.names
                    .iter()
                    .position(|n| *n == name)
                    .and_then(|i| r.columns.get(i))
            };
            let (x, y, z) = (col(1)?, col(2)?, col(3)?);
            let points = x.iter().zip(y).zip(z).map(|((&x, &y), &z)| [x, y, z]);
            let segments = finite_segments(points);
            let total: usize = segments.iter().map(Vec::len).sum();
            Some(
                segments
                    .into_iter()
                    .map(|s| decimate_stride(&s, budget(s.len(), total)))
                    .collect(),
            )
        };
        let paths = Self {
            desired: xyz("trajectory.p_ed")?,
            actual: xyz("plant.p_e")?,
        };
        let empty = |p: &[Vec<[f64; 3]>]| p.iter().all(Vec::is_empty);
        (!(empty(&paths.desired) && empty(&paths.actual))).then_some(paths)
    }

    /// The axis ranges `[x, y, z]`: the bounds of both paths with a 5 % margin, every axis at
    /// least a tenth of the longest one (a flat axis is not blown up); `-1..1` for an axis whose
    /// bounds overflow.
    fn ranges(&self) -> [(f64, f64); 3] {
        let all = || self.desired.iter().chain(&self.actual).flatten();
        let b: [(f64, f64); 3] =
            std::array::from_fn(|k| bounds(all().map(|p| p[k])).unwrap_or((0.0, 0.0)));
        let longest = b
            .iter()
            .map(|(lo, hi)| hi - lo)
            .fold(0.0, f64::max)
            .max(1e-3);
        b.map(|(lo, hi)| {
            let mid = 0.5 * (lo + hi);
            let half = 0.5 * (hi - lo).max(0.1 * longest) * 1.05;
            if (mid - half).is_finite() && (mid + half).is_finite() {
                (mid - half, mid + half)
            } else {
                (-1.0, 1.0)
            }
        })
    }
}

/// Fig. 3: the desired and actual end-effector paths in 3D, world z up.
fn draw_path(path: &Path, paths: &EndEffectorPaths, run: &str) -> DrawResult {
    let root = BitMapBackend::new(path, SIZE).into_drawing_area();
    root.fill(&WHITE)?;
    let [(x0, x1), (y0, y1), (z0, z1)] = paths.ranges();
    // plotters' 3D axes are (right, up, depth) and right-handed: world (x, y, z) is drawn at
    // (y, z, x), a cyclic permutation, so the picture is not mirrored.
    let at = |p: [f64; 3]| (p[1], p[2], p[0]);
    let mut chart = ChartBuilder::on(&root)
        .caption(format!("End-effector path (Fig. 3): {run}"), (FONT, 28))
        .margin(20)
        .build_cartesian_3d(y0..y1, z0..z1, x0..x1)?;
    chart.with_projection(|mut pb| {
        pb.yaw = YAW;
        pb.pitch = 0.35;
        pb.scale = 0.8;
        pb.into_matrix()
    });
    let (fx, fy, fz) = (
        linear_ticks(x1 - x0),
        linear_ticks(y1 - y0),
        linear_ticks(z1 - z0),
    );
    chart
        .configure_axes()
        .light_grid_style(BLACK.mix(0.08))
        .bold_grid_style(BLACK.mix(0.2))
        .max_light_lines(3)
        .label_style((FONT, 14))
        .x_formatter(&fy)
        .y_formatter(&fz)
        .z_formatter(&fx)
        .draw()?;
    // Axis names beside the tick labels (plotters has no axis descriptions in 3D).
    let desc = TextStyle::from((FONT, 20)).color(&BLACK);
    let (dx, dy, dz) = (0.25 * (x1 - x0), 0.25 * (y1 - y0), 0.08 * (z1 - z0));
    chart.draw_series([
        Text::new("x [m]", at([0.5 * (x0 + x1), y1 + dy, z0]), desc.clone()),
        Text::new("y [m]", at([x1 + dx, 0.5 * (y0 + y1), z0]), desc.clone()),
        Text::new("z [m]", at([x1, y0, z1 + dz]), desc.clone()),
    ])?;
    // The actual path first, the desired one dashed on top: they lie within a centimetre of
    // each other (Fig. 4), less than a pixel here, and a solid desired path under the actual one
    // was invisible.
    let legend = ON_COLOR.stroke_width(2);
    for (k, seg) in paths.actual.iter().enumerate() {
        let drawn = chart.draw_series(LineSeries::new(seg.iter().map(|&p| at(p)), ON_COLOR))?;
        if k == 0 {
            drawn
                .label("actual p_e")
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], legend));
        }
    }
    let desired = DESIRED_COLOR.stroke_width(2);
    for (k, seg) in paths.desired.iter().enumerate() {
        let drawn = chart.draw_series(DashedLineSeries::new(
            seg.iter().map(|&p| at(p)),
            10,
            8,
            desired,
        ))?;
        if k == 0 {
            drawn
                .label("desired p_e,d (dashed)")
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 10, y)], desired));
        }
    }
    // The start of the actual path.
    if let Some(&p) = paths.actual.iter().flatten().next() {
        chart
            .draw_series(std::iter::once(Circle::new(at(p), 6, ON_COLOR.filled())))?
            .label("start")
            .legend(|(x, y)| Circle::new((x + 12, y), 5, ON_COLOR.filled()));
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .label_font((FONT, 17))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK.mix(0.5))
        .draw()?;
    root.present()?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The pixels of a PNG as RGB triples.
    fn pixels(path: &Path) -> Vec<[u8; 3]> {
        image::open(path)
            .expect("a PNG")
            .to_rgb8()
            .pixels()
            .map(|p| p.0)
            .collect()
    }

    fn near(p: [u8; 3], c: RGBColor, tol: i32) -> bool {
        let d = |a: u8, b: u8| (i32::from(a) - i32::from(b)).abs() <= tol;
        d(p[0], c.0) && d(p[1], c.1) && d(p[2], c.2)
    }

    fn tmp(name: &str) -> std::path::PathBuf {
        let dir = std::env::temp_dir().join(format!("aerial-arm-plots-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        dir.join(name)
    }

    #[test]
    fn the_desired_path_is_visible_over_the_actual_one() {
        // Actual and desired paths equal (a perfect run): drawing the desired path must change
        // the picture of the actual one alone (outside the legend), i.e. it is not hidden.
        let helix: Vec<[f64; 3]> = (0..2000)
            .map(|k| {
                let s = k as f64 / 2000.0;
                let a = 4.0 * std::f64::consts::PI * s;
                [a.cos() - 1.0, 0.4 * a.sin(), 6.0 * s]
            })
            .collect();
        let both = tmp("fig3-both.png");
        let alone = tmp("fig3-actual.png");
        let paths = |desired: Vec<Vec<[f64; 3]>>| EndEffectorPaths {
            desired,
            actual: vec![helix.clone()],
        };
        draw_path(&both, &paths(vec![helix.clone()]), "test").unwrap();
        draw_path(&alone, &paths(Vec::new()), "test").unwrap();
        let (a, b) = (
            image::open(&both).unwrap().to_rgb8(),
            image::open(&alone).unwrap().to_rgb8(),
        );
        let differ = a
            .enumerate_pixels()
            .filter(|(x, y, _)| !(*x > 900 && *y < 160))
            .filter(|(x, y, p)| {
                let q = b.get_pixel(*x, *y);
                (0..3).any(|c| (i32::from(p.0[c]) - i32::from(q.0[c])).abs() > 60)
            })
            .count();
        assert!(differ > 2000, "pixels the desired path changes: {differ}");
    }

    #[test]
    fn two_equal_runs_show_both_colours() {
        // The runs with and without adaptation on each other: the one below must show through.
        let t: Vec<f64> = (0..3000).map(|k| k as f64 * 0.01).collect();
        let y: Vec<f64> = t.iter().map(|t| (3.0 * t).sin().abs()).collect();
        let lines = [Line::new(ON_COLOR, &t, &y), Line::new(OFF_COLOR, &t, &y)];
        let path = tmp("panel.png");
        {
            let root = BitMapBackend::new(&path, SIZE).into_drawing_area();
            root.fill(&WHITE).unwrap();
            let marks = [Mark {
                time: 2.0,
                label: "transient ends".into(),
            }];
            draw_panel(
                &root,
                "test",
                "y [m]",
                (0.0..1.0, &linear_ticks(1.0)),
                &lines,
                &marks,
            )
            .unwrap();
            root.present().unwrap();
        }
        let px = pixels(&path);
        // Blue at 0.6 over red at 0.6 over white.
        let blend = |c: RGBColor, under: RGBColor| {
            let f = |a: u8, b: u8| {
                let under = LINE_ALPHA * f64::from(b) + (1.0 - LINE_ALPHA) * 255.0;
                (LINE_ALPHA * f64::from(a) + (1.0 - LINE_ALPHA) * under) as u8
            };
            RGBColor(f(c.0, under.0), f(c.1, under.1), f(c.2, under.2))
        };
        let both = blend(ON_COLOR, OFF_COLOR);
        assert!(
            !near([both.0, both.1, both.2], ON_COLOR, 40),
            "the blend is not the on colour"
        );
        let n = px.iter().filter(|p| near(**p, both, 25)).count();
        assert!(n > 500, "pixels where both runs show: {n}");
    }

    #[test]
    fn marks_are_the_transient_and_the_payload_events() {
        let mut p = aerial_arm_sim::PayloadConfig::default();
        assert_eq!(Mark::events(2.0, &p).len(), 1);
        p.mass = 0.05;
        p.pick_time = 20.0;
        p.release_time = 40.0;
        let m = Mark::events(2.0, &p);
        let times: Vec<f64> = m.iter().map(|m| m.time).collect();
        assert_eq!(times, [2.0, 20.0, 40.0]);
        p.release_time = -1.0;
        assert_eq!(Mark::events(2.0, &p).len(), 2);
    }

    #[test]
    fn min_max_decimation_keeps_the_peak_and_the_ends() {
        let mut pts: Vec<[f64; 2]> = (0..15001).map(|k| [k as f64 * 0.004, 0.0]).collect();
        pts[7777][1] = 5.0;
        pts[1234][1] = -3.0;
        let d = decimate_min_max(&pts, MAX_POINTS);
        assert!(d.len() <= MAX_POINTS + 2);
        assert!(d.iter().any(|p| p[1] == 5.0) && d.iter().any(|p| p[1] == -3.0));
        assert_eq!(d.first(), pts.first());
        assert_eq!(d.last(), pts.last());
        assert!(d.windows(2).all(|w| w[0][0] < w[1][0]));
    }

    #[test]
    fn non_finite_samples_split_the_line() {
        let s = finite_segments(
            [
                [0.0, 1.0],
                [1.0, f64::NAN],
                [2.0, 2.0],
                [3.0, f64::INFINITY],
            ]
            .into_iter(),
        );
        assert_eq!(s, vec![vec![[0.0, 1.0]], vec![[2.0, 2.0]]]);
    }

    /// Exact outputs on small inputs: per bucket the minimum and the maximum in time order,
    /// the first and the last sample, nothing else; short series as they are.
    #[test]
    fn min_max_decimation_keeps_each_buckets_extremes_in_time_order() {
        let y = [0.0, 5.0, -1.0, 2.0, 3.0, 4.0, -2.0, 7.0, 1.0, 0.0];
        let pts: Vec<[f64; 2]> = y.iter().enumerate().map(|(k, &y)| [k as f64, y]).collect();
        // Two buckets of five: (max at 1, min at 2) and (min at 6, max at 7), plus 0 and 9.
        let kept: Vec<f64> = decimate_min_max(&pts, 4).iter().map(|p| p[0]).collect();
        assert_eq!(kept, [0.0, 1.0, 2.0, 6.0, 7.0, 9.0]);
        assert_eq!(decimate_min_max(&pts[..4], 2), pts[..4].to_vec());
        assert_eq!(decimate_min_max(&pts, 10), pts);
    }

    #[test]
    fn stride_decimation_keeps_every_kth_point_and_the_last() {
        let pts: Vec<usize> = (0..10).collect();
        // Stride ceil(10 / 3) = 4, and the last point.
        assert_eq!(decimate_stride(&pts, 4), [0, 4, 8, 9]);
        assert_eq!(decimate_stride(&pts[..9], 4), [0, 3, 6, 8]);
        // The last point on the stride is not repeated.
        assert_eq!(decimate_stride(&pts[..7], 4), [0, 3, 6]);
        assert_eq!(decimate_stride(&pts[..4], 4), [0, 1, 2, 3]);
        assert_eq!(decimate_stride(&pts[..2], 1), [0, 1]);
    }

    /// A segment's share of the points: all of them while the line fits, else in proportion
    /// to its length, at least 4.
    #[test]
    fn each_segment_gets_its_share_of_the_points() {
        assert_eq!(budget(10, MAX_POINTS), 10);
        assert_eq!(budget(1, MAX_POINTS), 1);
        assert_eq!(budget(MAX_POINTS, MAX_POINTS), MAX_POINTS);
        assert_eq!(budget(3000, 2 * MAX_POINTS), 1500);
        assert_eq!(budget(MAX_POINTS + 1, MAX_POINTS + 1), MAX_POINTS);
        assert_eq!(budget(1, 2 * MAX_POINTS), 4);
    }

    #[test]
    fn axis_ranges_cover_the_finite_data() {
        assert_eq!(
            bounds([3.0, f64::NAN, -1.0, f64::INFINITY, 2.0].into_iter()),
            Some((-1.0, 3.0))
        );
        assert_eq!(bounds([f64::NAN].into_iter()), None);
        assert_eq!(bounds(std::iter::empty()), None);
        let line = |t: &[f64], y: &[f64]| Line::new(ON_COLOR, t, y);
        // Time: the union of the lines' times; one instant gets a second; nothing gets 0..1.
        let two = [
            line(&[1.0, 2.0], &[0.0, 0.0]),
            line(&[0.5, 5.0], &[0.0, 0.0]),
        ];
        assert_eq!(time_range(&two), (0.5, 5.0));
        assert_eq!(time_range(&[line(&[2.0], &[1.0])]), (2.0, 3.0));
        assert_eq!(time_range(&[]), (0.0, 1.0));
        // Values: from 0 (or a negative minimum) to 5 % of the span above the maximum (or 0).
        let t = [0.0, 1.0];
        assert_eq!(value_range(&[line(&t, &[0.5, 2.0])]), (0.0, 2.1));
        assert_eq!(value_range(&[line(&t, &[-1.0, 3.0])]), (-1.0, 3.2));
        assert_eq!(value_range(&[line(&t, &[-2.0, -1.0])]), (-2.0, 0.1));
        assert_eq!(value_range(&[line(&t, &[0.0, 0.0])]), (0.0, 1.0));
        assert_eq!(value_range(&[]), (0.0, 1.05));
    }

    /// Linear ticks: decimals from the span (one more than the span's tenth needs), scientific
    /// notation outside [1e-4, 1e5), never "-0".
    #[test]
    fn tick_labels() {
        let f = linear_ticks(2.0);
        assert_eq!(
            [f(&0.3), f(&-0.3), f(&-0.04), f(&-0.0), f(&0.0)],
            ["0.3", "-0.3", "0.0", "0.0", "0.0"]
        );
        assert_eq!(linear_ticks(200.0)(&42.4), "42");
        assert_eq!(linear_ticks(-200.0)(&42.4), "42");
        assert_eq!(linear_ticks(0.02)(&0.0123), "0.012");
        assert_eq!(linear_ticks(2e-4)(&5e-5), "0.00005");
        assert_eq!(linear_ticks(2e-5)(&1.5e-6), "1.50e-6");
        assert_eq!(linear_ticks(2e5)(&2.5e5), "2.50e5");
        assert_eq!(linear_ticks(1e5)(&2.5e4), "2.50e4");
        assert_eq!(linear_ticks(1e-4)(&5e-5), "0.00005");
        assert_eq!(linear_ticks(2e-5)(&-0.0), "0.00e0");
        assert_eq!(linear_ticks(2e-9)(&1e-9), "1.00e-9");
        assert_eq!(
            [
                log_ticks(&1e-6),
                log_ticks(&2.5e-6),
                log_ticks(&1.0),
                log_ticks(&100.0)
            ],
            ["1e-6", "2.5e-6", "1e0", "1e2"]
        );
        assert_eq!(log_ticks(&3e4), "3.0e4");
    }

    #[test]
    fn stride_decimation_keeps_the_last_point() {
        let pts: Vec<usize> = (0..15001).collect();
        let d = decimate_stride(&pts, MAX_POINTS);
        assert!(d.len() <= MAX_POINTS + 1);
        assert_eq!(d.last(), Some(&15000));
    }
}
