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

    /// Whether the mark lies strictly inside the time axis `(t0, t1)` (s) and is drawn: one at
    /// an end would lie on the chart's frame.
    fn inside(&self, (t0, t1): (f64, f64)) -> bool {
        self.time > t0 && self.time < t1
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

/// Tick labels of the linear axis from `lo` to `hi` ([`linear_ticks`] of its span).
fn range_ticks((lo, hi): (f64, f64)) -> impl Fn(&f64) -> String {
    linear_ticks(hi - lo)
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
    let t_ticks = range_ticks((t0, t1));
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
    for m in marks.iter().filter(|m| m.inside((t0, t1))) {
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
    let widths = entries
        .iter()
        .map(|(label, _)| {
            legend_row
                .estimate_text_size(label, &style)
                .map(|(w, _)| w as i32)
        })
        .collect::<Result<Vec<_>, _>>()?;
    let style = style.pos(Pos::new(HPos::Left, VPos::Center));
    for ((label, color), entry) in entries
        .iter()
        .zip(legend_layout(&widths, legend_row.dim_in_pixel()))
    {
        legend_row.draw(&PathElement::new(
            entry.sample.to_vec(),
            color.stroke_width(3),
        ))?;
        legend_row.draw(&Text::new(label.as_str(), entry.label, style.clone()))?;
    }
    Ok((root, body))
}

/// Length of a legend entry's line sample, the gap from it to the label, and the space between
/// entries (pixels).
const LEGEND_SAMPLE: i32 = 30;
const LEGEND_GAP: i32 = 8;
const LEGEND_SPACING: i32 = 36;

/// Where a legend entry is drawn in its row (pixels from the row's top left corner).
#[derive(Debug, PartialEq)]
struct LegendEntry {
    /// The ends of its line sample.
    sample: [(i32, i32); 2],
    /// The left end of its label (vertically centred there).
    label: (i32, i32),
}

/// The legend entries of labels `widths` pixels wide in a row of `(width, height)` pixels: one
/// line, centred (from the left edge when it is wider than the row), in the middle of the row's
/// height; each entry a line sample, a gap and its label, [`LEGEND_SPACING`] between entries.
fn legend_layout(widths: &[i32], (width, height): (u32, u32)) -> Vec<LegendEntry> {
    let entry = |w: &i32| LEGEND_SAMPLE + LEGEND_GAP + w;
    let total: i32 =
        widths.iter().map(entry).sum::<i32>() + LEGEND_SPACING * (widths.len() as i32 - 1).max(0);
    let (mut x, y) = ((width as i32 - total).max(0) / 2, height as i32 / 2);
    widths
        .iter()
        .map(|w| {
            let e = LegendEntry {
                sample: [(x, y), (x + LEGEND_SAMPLE, y)],
                label: (x + LEGEND_SAMPLE + LEGEND_GAP, y),
            };
            x += entry(w) + LEGEND_SPACING;
            e
        })
        .collect()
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
            (lo..hi, &range_ticks((lo, hi))),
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
    let v_o: Vec<&[f64]> = runs.iter().map(|(r, _)| r.errors.v_o.as_slice()).collect();
    let title = lyapunov_title(&v_o);
    let values: Vec<&[f64]> = series.iter().map(|s| s.2).collect();
    let entries: Vec<(String, RGBColor)> =
        series.iter().map(|(l, _, _, c)| (l.clone(), *c)).collect();
    let (root, body) = figure(path, title, &entries)?;
    let y_desc = "V [1] (weighted squared errors)";
    match LyapunovAxis::of(&values) {
        LyapunovAxis::Log { lo, hi, floor } => {
            let mut clamped = false;
            let lines: Vec<Line> = series
                .iter()
                .map(|(_, t, v, color)| {
                    let (v, c) = at_floor(v, floor);
                    clamped |= c;
                    Line::new(*color, t, &v)
                })
                .collect();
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
        LyapunovAxis::Linear { lo, hi } => {
            let lines: Vec<Line> = series
                .iter()
                .map(|(_, t, v, color)| Line::new(*color, t, v))
                .collect();
            draw_panel(
                &body,
                "V_o and V_i versus time (linear scale)",
                y_desc,
                (lo..hi, &range_ticks((lo, hi))),
                &lines,
                marks,
            )?;
        }
    }
    root.present()?;
    Ok(())
}

/// The title of the Lyapunov plot of the runs whose `V_o` series are `v_o`. `V_o` is the
/// CLIK's: the adaptive term acts below it, so two runs' `V_o` may coincide (within 1e-9
/// relative at every sample) and the one drawn on top hide the other; the title says so.
fn lyapunov_title(v_o: &[&[f64]]) -> &'static str {
    let coincide = match v_o {
        [a, b] => {
            a.len() == b.len()
                && a.iter()
                    .zip(b.iter())
                    .all(|(x, y)| (x - y).abs() <= 1e-9 * x.abs().max(y.abs()))
        }
        _ => false,
    };
    if coincide {
        "Lyapunov functions V_o (45) and V_i (40); V_o is the same with and without the adaptive term"
    } else {
        "Lyapunov functions V_o (45) and V_i (40)"
    }
}

/// The value axis of the Lyapunov plot.
#[derive(Debug, Clone, Copy, PartialEq)]
enum LyapunovAxis {
    /// Logarithmic from `lo` to `hi`, when some value is positive: finite values below `floor`
    /// ([`LOG_FLOOR`] times the largest) are drawn at it ([`at_floor`]). The axis spans at least
    /// a decade, from at most half the smallest drawn value, and leaves 5 % of its decades
    /// above the largest.
    Log { lo: f64, hi: f64, floor: f64 },
    /// Linear from `lo` to `hi`, when no value is positive: 5 % of the values' span below and
    /// above them, `lo - 1..lo + 1` for a single value, `0..1` for none.
    Linear { lo: f64, hi: f64 },
}

impl LyapunovAxis {
    /// The axis of the series `values` (their finite samples).
    fn of(values: &[&[f64]]) -> Self {
        let all = || values.iter().flat_map(|v| v.iter().copied());
        match bounds(all()) {
            Some((min, max)) if max > 0.0 => {
                let floor = (max * LOG_FLOOR).max(f64::MIN_POSITIVE);
                let lo = (min.max(floor) / 2.0).min(max / 10.0).max(floor / 2.0);
                let hi = max * 10f64.powf(0.05 * (max / lo).log10());
                LyapunovAxis::Log { lo, hi, floor }
            }
            Some((lo, hi)) if hi > lo => LyapunovAxis::Linear {
                lo: lo - 0.05 * (hi - lo),
                hi: hi + 0.05 * (hi - lo),
            },
            Some((lo, _)) => LyapunovAxis::Linear {
                lo: lo - 1.0,
                hi: lo + 1.0,
            },
            None => LyapunovAxis::Linear { lo: 0.0, hi: 1.0 },
        }
    }
}

/// `v` with its finite values below `floor` raised to it (a logarithmic axis cannot show zero
/// or negative values), and whether one was; non-finite values are kept (they break the line).
fn at_floor(v: &[f64], floor: f64) -> (Vec<f64>, bool) {
    let mut clamped = false;
    let v = v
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
    (v, clamped)
}

/// Ratios `|z_i| / r_i` below this are drawn at it on the decision plot's logarithmic axis.
const DECISION_FLOOR: f64 = 1e-6;

/// The largest `|z_i| / r_i` over the channels `range` of `d` at each of its samples, raised
/// to [`DECISION_FLOOR`]; NaN (a break in the line) where no channel has a finite value.
fn group_ratio(d: &InnerDecision, range: std::ops::Range<usize>) -> Vec<f64> {
    let channels = d.channels.get(range).unwrap_or_default();
    let largest: Vec<f64> = (0..d.time.len())
        .map(|k| {
            channels
                .iter()
                .filter_map(|c| c.z_over_bound.get(k).copied())
                .filter(|x| x.is_finite())
                .fold(f64::NAN, f64::max)
        })
        .collect();
    at_floor(&largest, DECISION_FLOOR).0
}

/// The decision plot's logarithmic axis: from a third of the smallest ratio to three times the
/// largest, the bound (ratio 1) always inside.
fn decision_axis(series: &[Vec<f64>]) -> (f64, f64) {
    let (lo, hi) = bounds(series.iter().flatten().copied().chain([1.0])).unwrap_or((1.0, 1.0));
    (lo / 3.0, hi * 3.0)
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
        .map(|(_, range, _)| group_ratio(d, range.clone()))
        .collect();
    let mut entries: Vec<(String, RGBColor)> = groups
        .iter()
        .map(|(l, _, c)| ((*l).to_owned(), *c))
        .collect();
    entries.push(("ultimate bound".to_owned(), BLACK));
    let title = format!("Inner-loop Lyapunov decision: {}", run_label(r));
    let (root, body) = figure(path, &title, &entries)?;
    let (lo, hi) = decision_axis(&series);
    let mut lines: Vec<Line> = groups
        .iter()
        .zip(&series)
        .map(|((_, _, color), v)| Line::new(*color, &d.time, v))
        .collect();
    let (t0, t1) = (
        d.time.first().copied().unwrap_or(0.0),
        d.time.last().copied().unwrap_or(1.0),
    );
    lines.push(Line::new(BLACK, &[t0, t1], &[1.0, 1.0]));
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

/// Where the names of the axes x, y, z of Fig. 3 are drawn (world coordinates, m), for axis
/// ranges `[x, y, z]`: x and y at the middle of their axis on the floor of the box, outside it
/// by a quarter of the other horizontal axis's span (beyond the largest y, the largest x); z at
/// the top of its edge at the largest x and smallest y, 8 % of its span above the box.
fn axis_name_anchors([(x0, x1), (y0, y1), (z0, z1)]: [(f64, f64); 3]) -> [[f64; 3]; 3] {
    [
        [0.5 * (x0 + x1), y1 + 0.25 * (y1 - y0), z0],
        [x1 + 0.25 * (x1 - x0), 0.5 * (y0 + y1), z0],
        [x1, y0, z1 + 0.08 * (z1 - z0)],
    ]
}

/// Fig. 3: the desired and actual end-effector paths in 3D, world z up.
fn draw_path(path: &Path, paths: &EndEffectorPaths, run: &str) -> DrawResult {
    let root = BitMapBackend::new(path, SIZE).into_drawing_area();
    root.fill(&WHITE)?;
    let ranges = paths.ranges();
    let [(x0, x1), (y0, y1), (z0, z1)] = ranges;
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
        range_ticks((x0, x1)),
        range_ticks((y0, y1)),
        range_ticks((z0, z1)),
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
    chart.draw_series(
        ["x [m]", "y [m]", "z [m]"]
            .into_iter()
            .zip(axis_name_anchors(ranges))
            .map(|(name, p)| Text::new(name, at(p), desc.clone())),
    )?;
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
    use approx::assert_relative_eq;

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

    /// A scratch folder for one test, removed when the value is dropped.
    fn scratch() -> tempfile::TempDir {
        tempfile::Builder::new()
            .prefix("aerial-arm-plots-")
            .tempdir()
            .unwrap()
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
        let tmp = scratch();
        let both = tmp.path().join("fig3-both.png");
        let alone = tmp.path().join("fig3-actual.png");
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
        let tmp = scratch();
        let path = tmp.path().join("panel.png");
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

    /// The tick labels of an axis get their decimals from its span, not from where it lies.
    #[test]
    fn range_ticks_take_the_span_of_the_axis() {
        assert_eq!(range_ticks((100.0, 100.5))(&100.25), "100.25");
        assert_eq!(
            range_ticks((100.0, 100.5))(&100.25),
            linear_ticks(0.5)(&100.25)
        );
    }

    #[test]
    fn a_mark_is_drawn_strictly_inside_the_time_axis() {
        let at = |time: f64| Mark {
            time,
            label: String::new(),
        };
        assert!(at(2.0).inside((0.0, 5.0)));
        for t in [0.0, 5.0, -1.0, 6.0] {
            assert!(!at(t).inside((0.0, 5.0)), "a mark at {t}");
        }
    }

    /// The legend is one centred line: equal margins left and right, the sample, gap, label
    /// of each entry, then the spacing; from the left edge when it does not fit.
    #[test]
    fn the_legend_is_centred_in_its_row() {
        let l = legend_layout(&[100, 50], (1200, 34));
        assert_eq!(
            l,
            [
                LegendEntry {
                    sample: [(469, 17), (499, 17)],
                    label: (507, 17),
                },
                LegendEntry {
                    sample: [(643, 17), (673, 17)],
                    label: (681, 17),
                },
            ]
        );
        // Left margin = right margin.
        assert_eq!(l[0].sample[0].0, 1200 - (l[1].label.0 + 50));
        // Each entry's label after its sample and the gap; the next entry after the spacing.
        assert_eq!(l[0].label.0 - l[0].sample[1].0, LEGEND_GAP);
        assert_eq!(l[1].sample[0].0 - (l[0].label.0 + 100), LEGEND_SPACING);
        let one = legend_layout(&[100], (1200, 34));
        assert_eq!(one[0].sample[0].0, (1200 - 138) / 2);
        let wide = legend_layout(&[800, 800], (1200, 34));
        assert_eq!(wide[0].sample[0], (0, 17));
        assert!(legend_layout(&[], (1200, 34)).is_empty());
    }

    /// The logarithmic Lyapunov axis: every drawn value strictly inside, at least a decade,
    /// 5 % of its decades above the largest value, the values below the floor drawn at it.
    #[test]
    fn the_lyapunov_axis_holds_every_value_with_room() {
        let check = |values: &[&[f64]], expected: (f64, f64, f64)| {
            let LyapunovAxis::Log { lo, hi, floor } = LyapunovAxis::of(values) else {
                panic!("a positive value and a linear axis: {values:?}");
            };
            assert_relative_eq!(lo, expected.0, max_relative = 1e-12);
            assert_relative_eq!(hi, expected.1, max_relative = 1e-12);
            assert_relative_eq!(floor, expected.2, max_relative = 1e-12);
            assert!(hi / lo >= 10.0, "{lo}..{hi} spans less than a decade");
            for v in values.iter().copied() {
                for x in at_floor(v, floor).0.into_iter().filter(|x| x.is_finite()) {
                    assert!(lo < x && x < hi, "{x} outside {lo}..{hi}");
                }
            }
        };
        // From half the smallest value (1e-3) to 2000^0.05 above the largest (1): 5 % of the
        // log10(1 / 5e-4) decades.
        check(&[&[1e-3, 1.0], &[0.5]], (5e-4, 2000f64.powf(0.05), 1e-12));
        // Zero and negative values are drawn at the floor 4e-12 (1e-12 of the largest, 4); the
        // axis starts at half of it.
        check(
            &[&[0.0, -1.0, 4.0, f64::NAN]],
            (2e-12, 4.0 * 2e12f64.powf(0.05), 4e-12),
        );
        // One value: the decade below it.
        check(&[&[1.0, 1.0]], (0.1, 10f64.powf(0.05), 1e-12));
        // No positive value: a linear axis, 5 % beyond the values, +-1 around a single one.
        let linear = |lo: f64, hi: f64| LyapunovAxis::Linear { lo, hi };
        let of = |v: &[f64]| LyapunovAxis::of(&[v]);
        assert_eq!(of(&[-2.0, -1.0]), linear(-2.05, -0.95));
        assert_eq!(of(&[-3.0]), linear(-4.0, -2.0));
        assert_eq!(of(&[0.0, 0.0]), linear(-1.0, 1.0));
        assert_eq!(of(&[f64::NAN]), linear(0.0, 1.0));
        assert_eq!(LyapunovAxis::of(&[]), linear(0.0, 1.0));
    }

    #[test]
    fn values_below_the_floor_are_drawn_at_it() {
        let (v, clamped) = at_floor(&[1e-15, 2.0, f64::NAN, -1.0, f64::INFINITY], 1e-12);
        assert!(clamped);
        assert_eq!([v[0], v[1], v[3], v[4]], [1e-12, 2.0, 1e-12, f64::INFINITY]);
        assert!(v[2].is_nan(), "a missing value stays a break in the line");
        assert_eq!(at_floor(&[2.0, 1e-12], 1e-12), (vec![2.0, 1e-12], false));
    }

    /// The title says that V_o is the same with and without the adaptive term only for two
    /// runs whose V_o agree within 1e-9 (relative) at every sample.
    #[test]
    fn the_lyapunov_title_says_when_v_o_coincides() {
        const SAME: &str = "Lyapunov functions V_o (45) and V_i (40); V_o is the same with and without the adaptive term";
        const PLAIN: &str = "Lyapunov functions V_o (45) and V_i (40)";
        let a = [0.0, 1e3, 2e3];
        let close: Vec<f64> = a.iter().map(|x| x * (1.0 + 1e-10)).collect();
        let mut apart = a.to_vec();
        apart[2] *= 1.0 + 1e-6;
        assert_eq!(lyapunov_title(&[&a, &close]), SAME);
        assert_eq!(lyapunov_title(&[&a, &a]), SAME);
        assert_eq!(lyapunov_title(&[&a, &apart]), PLAIN);
        assert_eq!(lyapunov_title(&[&a, &a[..2]]), PLAIN);
        assert_eq!(lyapunov_title(&[&a]), PLAIN);
        assert_eq!(lyapunov_title(&[&a, &a, &a]), PLAIN);
    }

    fn channel(z_over_bound: Vec<f64>) -> crate::checks::ChannelDecision {
        crate::checks::ChannelDecision {
            name: "test",
            verdict: crate::checks::Verdict::Passed,
            chi_star_norm: 0.0,
            explained: 0.0,
            eps_max: 0.0,
            eps_rms: 0.0,
            bound: 1.0,
            entered: None,
            left: None,
            exit_bound: 1.0,
            max_z_after_entry: 0.0,
            max_z: 0.0,
            tested: 0,
            violations: 0,
            worst: None,
            z_over_bound,
        }
    }

    fn decision(first_three: [Vec<f64>; 3], rest: f64, time: Vec<f64>) -> InnerDecision {
        let n = time.len();
        let mut channels: Vec<_> = first_three.into_iter().map(channel).collect();
        channels.extend((3..11).map(|_| channel(vec![rest; n])));
        InnerDecision {
            verdict: crate::checks::Verdict::Passed,
            window_start: 0.0,
            intervals: n,
            channels,
            estimate_mismatch: 0.0,
            estimate_scale: 1.0,
            time,
        }
    }

    /// Each group's line is its channels' largest ratio at each sample, raised to the floor; a
    /// sample no channel has is a break, not a point at the floor.
    #[test]
    fn the_decision_plot_shows_each_groups_largest_ratio() {
        let nan = f64::NAN;
        let d = decision(
            [
                vec![0.5, nan, 1e-8, 3.0],
                vec![0.2, nan, 1e-9, 1.0],
                vec![0.1, nan],
            ],
            0.01,
            vec![0.0, 1.0, 2.0, 3.0],
        );
        let g = group_ratio(&d, 0..3);
        assert_eq!([g[0], g[2], g[3]], [0.5, DECISION_FLOOR, 3.0]);
        assert!(g[1].is_nan(), "no channel has sample 1: {g:?}");
        assert_eq!(group_ratio(&d, 3..6), [0.01; 4]);
        // A group past the channels has no line.
        let none = group_ratio(&d, 9..12);
        assert!(
            none.len() == 4 && none.iter().all(|x| x.is_nan()),
            "{none:?}"
        );
    }

    /// The decision axis: a third of the smallest ratio to three times the largest, the bound
    /// 1 inside whatever the ratios.
    #[test]
    fn the_decision_axis_holds_the_ratios_and_the_bound() {
        let (lo, hi) = decision_axis(&[vec![1e-6, f64::NAN, 3.0], vec![0.01]]);
        assert_relative_eq!(lo, 1e-6 / 3.0, max_relative = 1e-15);
        assert_relative_eq!(hi, 9.0, max_relative = 1e-15);
        assert_eq!(decision_axis(&[vec![0.5]]), (0.5 / 3.0, 3.0));
        assert_eq!(decision_axis(&[vec![2.0]]), (1.0 / 3.0, 6.0));
        assert_eq!(decision_axis(&[]), (1.0 / 3.0, 3.0));
    }

    fn paths(desired: &[[f64; 3]], actual: &[[f64; 3]]) -> EndEffectorPaths {
        EndEffectorPaths {
            desired: vec![desired.to_vec()],
            actual: vec![actual.to_vec()],
        }
    }

    /// Fig. 3's axes: both paths' bounds with 5 % margin, every axis at least a tenth of the
    /// longest, -1..1 for an axis whose bounds overflow.
    #[test]
    fn the_path_axes_hold_both_paths() {
        let close = |a: [(f64, f64); 3], b: [(f64, f64); 3]| {
            for k in 0..3 {
                assert_relative_eq!(a[k].0, b[k].0, epsilon = 1e-12);
                assert_relative_eq!(a[k].1, b[k].1, epsilon = 1e-12);
            }
        };
        close(
            paths(&[[0.0, 0.0, 0.0], [1.0, 0.5, 2.0]], &[]).ranges(),
            [(-0.025, 1.025), (-0.0125, 0.5125), (-0.05, 2.05)],
        );
        // The actual path counts too; a flat axis gets a tenth of the longest (1 m).
        close(
            paths(&[[0.0, 0.0, 0.0]], &[[1.0, 0.0, 0.0]]).ranges(),
            [(-0.025, 1.025), (-0.0525, 0.0525), (-0.0525, 0.0525)],
        );
        close(paths(&[], &[]).ranges(), [(-5.25e-5, 5.25e-5); 3]);
        assert_eq!(
            paths(&[[-1e308, 0.0, 0.0], [1e308, 0.0, 0.0]], &[]).ranges(),
            [(-1.0, 1.0); 3]
        );
    }

    /// The axis names of Fig. 3 beside their axes, outside the box of the paths.
    #[test]
    fn the_axis_names_lie_beside_their_axes_outside_the_box() {
        let a = axis_name_anchors([(1.0, 2.0), (-1.0, 1.0), (2.0, 6.0)]);
        let expected = [[1.5, 1.5, 2.0], [2.25, 0.0, 2.0], [2.0, -1.0, 6.32]];
        for (p, e) in a.iter().zip(expected) {
            for k in 0..3 {
                assert_relative_eq!(p[k], e[k], epsilon = 1e-12);
            }
        }
    }

    fn record(names: &[&str], columns: Vec<Vec<f64>>, errors: crate::run::Errors) -> RunRecord {
        RunRecord {
            adaptive: true,
            names: names.iter().map(|n| (*n).to_owned()).collect(),
            columns,
            errors,
            outcome: Outcome::Completed,
            wall_time: 0.0,
            negative_thrust_fraction: 0.0,
            saturated_fraction: 0.0,
            controller: aerial_arm_control::ControllerConfig::default(),
            plant: aerial_arm_sim::PlantConfig::default(),
            trajectory: aerial_arm_control::CaseStudyParams::default(),
            inner: Vec::new(),
        }
    }

    const PATH_COLUMNS: [&str; 7] = [
        "time",
        "trajectory.p_ed[1]",
        "trajectory.p_ed[2]",
        "trajectory.p_ed[3]",
        "plant.p_e[1]",
        "plant.p_e[2]",
        "plant.p_e[3]",
    ];

    /// Fig. 3 takes the desired and actual paths from their recorded columns by name; it is
    /// left out when they were not recorded or hold no finite point.
    #[test]
    fn the_paths_come_from_the_recorded_columns() {
        let nan = f64::NAN;
        let columns = |desired: [f64; 2]| {
            vec![
                vec![0.0, 1.0],
                vec![desired[0], desired[1]],
                vec![2.0, 3.0],
                vec![4.0, 5.0],
                vec![6.0, 7.0],
                vec![8.0, 9.0],
                vec![10.0, 11.0],
            ]
        };
        let r = record(&PATH_COLUMNS, columns([0.5, 1.5]), Default::default());
        let p = EndEffectorPaths::from_record(&r).expect("recorded paths");
        assert_eq!(p.desired, [vec![[0.5, 2.0, 4.0], [1.5, 3.0, 5.0]]]);
        assert_eq!(p.actual, [vec![[6.0, 8.0, 10.0], [7.0, 9.0, 11.0]]]);
        // A sample missing in one coordinate breaks the path; a path with none is empty.
        let r = record(&PATH_COLUMNS, columns([nan, nan]), Default::default());
        let p = EndEffectorPaths::from_record(&r).expect("the actual path");
        assert!(p.desired.is_empty());
        assert_eq!(p.actual.len(), 1);
        // Neither path: no figure.
        let mut r = record(&PATH_COLUMNS, columns([nan, nan]), Default::default());
        for c in &mut r.columns[4..] {
            c.fill(nan);
        }
        assert!(EndEffectorPaths::from_record(&r).is_none());
        // Not recorded: no figure.
        let r = record(
            &PATH_COLUMNS[..4],
            columns([0.5, 1.5])[..4].to_vec(),
            Default::default(),
        );
        assert!(EndEffectorPaths::from_record(&r).is_none());
        assert!(
            EndEffectorPaths::from_record(&record(&[], Vec::new(), Default::default())).is_none()
        );
    }

    /// Every plot is written, at its size, with its lines in the chart: the runs' colours
    /// (blended, as the lines are drawn) below the header, the desired path's dark dashes
    /// and the actual one in Fig. 3.
    #[test]
    fn every_plot_is_written_with_its_lines() {
        let n = 400;
        let time: Vec<f64> = (0..n).map(|k| k as f64 * 0.05).collect();
        let wave =
            |a: f64| -> Vec<f64> { time.iter().map(|t| a * (1.0 + (t * 0.7).sin())).collect() };
        // The run without adaptation has errors twice as large (its lines apart from the other's).
        let errors = |f: f64| crate::run::Errors {
            time: time.clone(),
            e_p: wave(0.01 * f),
            e_o: wave(0.02 * f),
            vehicle_position: wave(0.03 * f),
            vehicle_orientation: wave(0.04 * f),
            joints: wave(0.05 * f),
            v_o: wave(f),
            v_i: wave(0.1 * f),
        };
        let helix: Vec<[f64; 3]> = time
            .iter()
            .map(|t| [(0.3 * t).cos(), (0.3 * t).sin(), 0.1 * t])
            .collect();
        let mut columns = vec![time.clone()];
        for k in 0..3 {
            columns.push(helix.iter().map(|p| p[k]).collect());
        }
        for k in 0..3 {
            columns.push(helix.iter().map(|p| p[k] + 0.01).collect());
        }
        let on = record(&PATH_COLUMNS, columns, errors(1.0));
        let mut off = record(&[], Vec::new(), errors(2.0));
        off.adaptive = false;
        let d = decision([wave(0.5), wave(0.2), wave(0.1)], 0.05, time.clone());
        let tmp = scratch();
        let dir = tmp.path().join("every-plot");
        let marks = [Mark {
            time: 2.0,
            label: "transient ends".into(),
        }];
        let written = write_plots(&dir, &on, Some(&off), Some(&d), &marks).unwrap();
        assert_eq!(written, [FIG3, FIG4, FIG5, LYAPUNOV, DECISION]);
        let blend = |c: RGBColor| {
            let f = |a: u8| (LINE_ALPHA * f64::from(a) + (1.0 - LINE_ALPHA) * 255.0) as u8;
            RGBColor(f(c.0), f(c.1), f(c.2))
        };
        let count = |name: &str, c: RGBColor, tol: i32| {
            let img = image::open(dir.join(name)).expect("a PNG").to_rgb8();
            assert_eq!(img.dimensions(), SIZE, "{name}");
            img.enumerate_pixels()
                .filter(|(_, y, p)| *y > 100 && near(p.0, c, tol))
                .count()
        };
        for name in [FIG4, FIG5, LYAPUNOV, DECISION] {
            let n = count(name, blend(ON_COLOR), 30);
            assert!(n > 300, "{name}: {n} pixels of the on run's line");
        }
        for name in [FIG4, FIG5] {
            let n = count(name, blend(OFF_COLOR), 30);
            assert!(n > 300, "{name}: {n} pixels of the off run's line");
        }
        assert!(count(FIG3, ON_COLOR, 30) > 300, "the actual path");
        assert!(count(FIG3, DESIRED_COLOR, 30) > 300, "the desired path");
        // Without the paths' columns, no Fig. 3; without a decision, no decision plot.
        let written = write_plots(&dir, &off, None, None, &marks).unwrap();
        assert_eq!(written, [FIG4, FIG5, LYAPUNOV]);
    }

    #[test]
    fn stride_decimation_keeps_the_last_point() {
        let pts: Vec<usize> = (0..15001).collect();
        let d = decimate_stride(&pts, MAX_POINTS);
        assert!(d.len() <= MAX_POINTS + 1);
        assert_eq!(d.last(), Some(&15000));
    }
}
