//! `agent plot`: learning curves of one or more run folders as an SVG file.
//!
//! Goal tasks are drawn as evaluation success rate against epoch; runs without a success rate (the
//! half-cheetah) as mean evaluation return against environment steps. Runs are grouped by their task and
//! by every setting in `config.json` that differs between the runs given (say `--algo ddpg` against
//! `--algo td3`), so that one plot can compare settings. Every run is one thin line, labelled `<group>
//! seed <seed>`; a group of two or more runs also gets its mean (thick line) and a min-max band. A
//! published curve can be drawn beside them (`--reference FILE.csv`, [`read_reference`]): its mean over
//! seeds dashed, with its min-max band, in grey. Text is left to the SVG viewer's fonts (plotters' SVG
//! backend without a font library), so no system font or C library is needed.

use crate::config::Task;
use crate::error::{Error, Result};
use crate::io::csv::{Table, write_atomic};
use plotters::coord::Shift;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use sim::Named;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// One run's curve, read from its folder.
#[derive(Debug, Clone)]
pub struct RunCurve {
    /// The run's task (`config.json`'s "task").
    pub task: String,
    /// The run's group: its task, then the settings in which it differs from other runs of the plot
    /// (`pick-place --rarity-priority 1`).
    pub group: String,
    /// The run's seed (`config.json`'s "seed").
    pub seed: u64,
    /// `(x, y)` points with a value, in file order.
    pub points: Vec<(f64, f64)>,
}

/// Which metric a plot shows.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Metric {
    /// `success_rate` against `epoch`.
    Success,
    /// `mean_return` against `env_steps`.
    Return,
}

impl Metric {
    /// What a curve of this metric holds, for messages.
    fn described(self) -> &'static str {
        match self {
            Metric::Success => "success rates by epoch",
            Metric::Return => "returns by environment step",
        }
    }
}

/// A run's label: its task, its seed and its other settings as `(flag, value)` pairs.
struct Label {
    task: String,
    seed: u64,
    settings: BTreeMap<String, String>,
}

/// Settings that do not change what a run learns, so they never split runs into groups.
const NOT_GROUPED: [&str; 5] = ["seed", "epochs", "threads", "save_buffer", "stop_at_success"];

/// Reads a run's `config.json` loosely (as JSON, not as this version's `TrainConfig`), so that a config
/// written by another version of the program still plots: only "task" is required.
fn read_label(run: &Path) -> Result<Label> {
    let file = run.join("config.json");
    let text = std::fs::read_to_string(&file).map_err(|e| Error::file(&file, None, format!("cannot read: {e}")))?;
    let value: serde_json::Value = serde_json::from_str(&text)
        .map_err(|e| Error::file(&file, Some(e.line() as u64), format!("bad config: {e}")))?;
    let task = value
        .get("task")
        .and_then(|t| t.as_str())
        .ok_or_else(|| Error::file(&file, None, "no \"task\" field"))?
        .to_string();
    let seed = value.get("seed").and_then(|s| s.as_u64()).unwrap_or(0);
    let mut settings = BTreeMap::new();
    flatten_settings(&value, &mut settings);
    Ok(Label { task, seed, settings })
}

/// The training settings a config records, as `--flag value` pairs written as the user would type them
/// (the command line's own flags and formatting, [`crate::config::setting_value`]). Settings its task
/// does not use are left out, as `config.json` now leaves them out: older configs, which hold them, group
/// with newer ones.
fn flatten_settings(config: &serde_json::Value, out: &mut BTreeMap<String, String>) {
    let task = config.get("task").and_then(|t| t.as_str()).and_then(|t| Task::from_name(t).ok());
    for arg in crate::config::setting_args().get_arguments() {
        let id = arg.get_id().as_str();
        if NOT_GROUPED.contains(&id) || task.is_some_and(|task| !task.uses(id)) {
            continue;
        }
        if let Some(value) = crate::config::setting_value(config, id) {
            out.insert(format!("--{}", arg.get_long().unwrap_or(id)), value);
        }
    }
    // Not a flag: the env a run stepped in place of rapier's task (`fetch_rapier.train(env=...)`).
    let env = config.get("env").and_then(|e| e.as_str()).unwrap_or("rapier");
    out.insert("env".into(), env.into());
}

/// Settings named in a legend entry before the rest are counted ("+4 more"), so that runs of two presets
/// still get a readable legend.
const LEGEND_SETTINGS: usize = 3;

/// Each run's group name: its task, then every setting whose value is not the same in all runs of that
/// task (a setting missing from an older config counts as a value of its own, "?"). Past
/// [`LEGEND_SETTINGS`] settings the name is shortened, unless that would merge two groups.
fn group_names(labels: &[Label]) -> Vec<String> {
    let differing: Vec<Vec<String>> = labels
        .iter()
        .map(|label| {
            let same_task: Vec<&Label> = labels.iter().filter(|l| l.task == label.task).collect();
            let keys: std::collections::BTreeSet<&String> = same_task.iter().flat_map(|l| l.settings.keys()).collect();
            let value = |l: &Label, key: &String| l.settings.get(key).cloned().unwrap_or_else(|| "?".into());
            keys.into_iter()
                .filter(|key| same_task.iter().any(|l| value(l, key) != value(label, key)))
                .map(|key| format!("{key} {}", value(label, key)))
                .collect()
        })
        .collect();
    let name = |label: &Label, settings: &[String], limit: usize| {
        let mut name = label.task.clone();
        for setting in settings.iter().take(limit) {
            name.push(' ');
            name.push_str(setting);
        }
        if settings.len() > limit {
            name.push_str(&format!(" +{} more", settings.len() - limit));
        }
        name
    };
    let full: Vec<String> = labels.iter().zip(&differing).map(|(l, d)| name(l, d, usize::MAX)).collect();
    let short: Vec<String> = labels.iter().zip(&differing).map(|(l, d)| name(l, d, LEGEND_SETTINGS)).collect();
    let merges = (0..labels.len()).any(|i| (0..labels.len()).any(|j| short[i] == short[j] && full[i] != full[j]));
    if merges { full } else { short }
}

/// The finite `(x, y)` points of two columns.
fn points(table: &Table, file: &Path, x: &str, y: &str) -> Result<Vec<(f64, f64)>> {
    let xs = table.column(x).ok_or_else(|| Error::file(file, Some(1), format!("no column '{x}'")))?;
    let ys = table.column(y).ok_or_else(|| Error::file(file, Some(1), format!("no column '{y}'")))?;
    Ok(xs.into_iter().zip(ys).filter(|(x, y)| x.is_finite() && y.is_finite()).collect())
}

/// A curve's points `(x, y)`.
type Curve = Vec<(f64, f64)>;

/// Reads one run folder: its label and both candidate curves (success per epoch, return per step).
fn read_run(run: &Path) -> Result<(Label, Curve, Curve)> {
    crate::io::run_dir::check_run_folder(run)?;
    let label = read_label(run)?;
    let file = run.join("progress.csv");
    if !file.is_file() {
        return Err(Error::file(&file, None, "missing: the run has not finished an epoch yet"));
    }
    let table = Table::read(&file, true)?;
    if table.rows.is_empty() {
        return Err(Error::file(&file, None, "empty: the run has not finished an epoch yet"));
    }
    let success = points(&table, &file, "epoch", "success_rate")?;
    let returns = points(&table, &file, "env_steps", "mean_return")?;
    if success.is_empty() && returns.is_empty() {
        return Err(Error::file(&file, None, "no success_rate or mean_return values"));
    }
    Ok((label, success, returns))
}

/// Reads every run and picks the metric: success rate when every run has one, return when none has.
fn read_curves(runs: &[PathBuf]) -> Result<(Metric, Vec<RunCurve>)> {
    if runs.is_empty() {
        return Err(Error("plot: give at least one run folder".into()));
    }
    let mut read = Vec::new();
    for run in runs {
        read.push(read_run(run)?);
    }
    let with_success = read.iter().filter(|r| !r.1.is_empty()).count();
    let metric = if with_success == read.len() {
        Metric::Success
    } else if with_success == 0 {
        Metric::Return
    } else {
        return Err(Error(
            "plot: some runs have a success rate (goal tasks) and some only a return (half-cheetah): plot them separately"
                .into(),
        ));
    };
    let (labels, curves): (Vec<Label>, Vec<(Curve, Curve)>) = read.into_iter().map(|(l, s, r)| (l, (s, r))).unzip();
    let curves = group_names(&labels)
        .into_iter()
        .zip(labels.iter().zip(curves))
        .map(|(group, (label, (success, returns)))| RunCurve {
            task: label.task.clone(),
            group,
            seed: label.seed,
            points: if metric == Metric::Success { success } else { returns },
        })
        .collect();
    Ok((metric, curves))
}

/// A published learning curve drawn beside the runs, one curve per seed on shared x values.
#[derive(Debug, Clone)]
pub struct Reference {
    /// The legend's name: the file's stem (`sfujim-TD3-HalfCheetah-v1`).
    pub name: String,
    /// What it plots: `success_rate` against `epoch`, or `mean_return` against `env_steps`.
    metric: Metric,
    /// One curve per seed column.
    pub seeds: Vec<RunCurve>,
}

/// Reads a reference curve: a CSV whose first column is the x axis, `epoch` (success rates) or
/// `env_steps` (returns), and whose every other column is one seed's values. Empty cells are skipped,
/// so seeds may have been evaluated at different x.
pub fn read_reference(file: &Path) -> Result<Reference> {
    let table = Table::read(file, true)?;
    let x_name = table.columns[0].as_str();
    let metric = match x_name {
        "epoch" => Metric::Success,
        "env_steps" => Metric::Return,
        other => {
            return Err(Error::file(
                file,
                Some(1),
                format!("the first column must be 'epoch' (success rates) or 'env_steps' (returns), not '{other}'"),
            ));
        }
    };
    if table.columns.len() < 2 {
        return Err(Error::file(file, Some(1), "no seed columns after the x column"));
    }
    let name = file.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "reference".into());
    let mut seeds = Vec::new();
    for (i, column) in table.columns.iter().enumerate().skip(1) {
        let curve = RunCurve {
            task: name.clone(),
            group: name.clone(),
            seed: (i - 1) as u64,
            points: points(&table, file, x_name, column)?,
        };
        if curve.points.is_empty() {
            return Err(Error::file(file, None, format!("column '{column}' has no values")));
        }
        seeds.push(curve);
    }
    Ok(Reference { name, metric, seeds })
}

/// Mean, min and max over runs at every x that all of them have.
pub fn band(curves: &[&RunCurve]) -> Vec<(f64, f64, f64, f64)> {
    let Some(first) = curves.first() else { return Vec::new() };
    let mut out = Vec::new();
    for &(x, _) in &first.points {
        let ys: Vec<f64> = curves.iter().filter_map(|c| c.points.iter().find(|p| p.0 == x).map(|p| p.1)).collect();
        if ys.len() == curves.len() {
            let mean = ys.iter().sum::<f64>() / ys.len() as f64;
            let lo = ys.iter().cloned().fold(f64::INFINITY, f64::min);
            let hi = ys.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
            out.push((x, mean, lo, hi));
        }
    }
    out
}

/// The outline of a band's area: its maxima left to right, then its minima back.
fn band_outline(band: &[(f64, f64, f64, f64)]) -> Vec<(f64, f64)> {
    band.iter().map(|p| (p.0, p.3)).chain(band.iter().rev().map(|p| (p.0, p.2))).collect()
}

/// Line colours, one per run (Tableau 10).
const PALETTE: [(u8, u8, u8); 10] = [
    (31, 119, 180),
    (255, 127, 14),
    (44, 160, 44),
    (214, 39, 40),
    (148, 103, 189),
    (140, 86, 75),
    (227, 119, 194),
    (127, 127, 127),
    (188, 189, 34),
    (23, 190, 207),
];

fn plot_error(out: &Path, e: impl std::fmt::Display) -> Error {
    Error::file(out, None, format!("cannot draw the plot: {e}"))
}

// The chart's layout in pixels, which `legend_corner` also reads to size the legend against the
// plotting area.
/// The image's width and height.
const IMAGE_SIZE: (u32, u32) = (900, 560);
/// The margin on every side.
const MARGIN: u32 = 16;
/// The height of the x axis's labels, below the plot.
const X_LABEL_AREA: u32 = 44;
/// The width of the y axis's labels, left of the plot.
const Y_LABEL_AREA: u32 = 64;
/// The caption's font size.
const CAPTION_FONT: u32 = 22;
/// The legend's font size.
const LEGEND_FONT: u32 = 14;

/// The grey of reference curves, apart from every run's colour.
const REFERENCE_GREY: RGBColor = RGBColor(110, 110, 110);

/// The chart's plotting area, in data units on both axes.
type Chart<'a, 'b> = ChartContext<'a, SVGBackend<'b>, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// A band: `(x, mean, min, max)` at each x ([`band`]).
type Band = Vec<(f64, f64, f64, f64)>;

/// Renders the curves, and the reference curves beside them, as SVG text.
fn render_svg(metric: Metric, curves: &[RunCurve], references: &[Reference], out: &Path) -> Result<String> {
    let series = Series::new(curves, references);
    // Every run's and reference seed's points: the axes' ranges, and where the legend can go.
    let lines: Vec<&[(f64, f64)]> =
        curves.iter().chain(references.iter().flat_map(|r| r.seeds.iter())).map(|c| c.points.as_slice()).collect();
    let ranges = axis_ranges(metric, &lines);
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, IMAGE_SIZE).into_drawing_area();
        root.fill(&WHITE).map_err(|e| plot_error(out, e))?;
        let mut chart = build_chart(&root, metric, curves, ranges, out)?;
        let labels = series.draw(&mut chart, out)?;
        chart
            .configure_series_labels()
            .position(legend_corner(metric, &lines, &labels, ranges))
            .background_style(WHITE.mix(0.85))
            .border_style(RGBColor(160, 160, 160))
            .label_font(("sans-serif", LEGEND_FONT))
            .draw()
            .map_err(|e| plot_error(out, e))?;
        root.present().map_err(|e| plot_error(out, e))?;
    }
    Ok(svg)
}

/// The axes' ranges `(x0, x1, y0, y1)` over every point of `lines`: success rates from 0 to 1 and from
/// epoch 0 at most, returns padded by 5 % of their range.
fn axis_ranges(metric: Metric, lines: &[&[(f64, f64)]]) -> (f64, f64, f64, f64) {
    let (mut x0, mut x1, mut y0, mut y1) = (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY);
    for &(x, y) in lines.iter().flat_map(|line| line.iter()) {
        x0 = x0.min(x);
        x1 = x1.max(x);
        y0 = y0.min(y);
        y1 = y1.max(y);
    }
    if metric == Metric::Success {
        x0 = x0.min(0.0);
        (y0, y1) = (0.0, 1.0);
    } else {
        let pad = ((y1 - y0) * 0.05).max(1e-3);
        (y0, y1) = (y0 - pad, y1 + pad);
    }
    if x1 <= x0 {
        x1 = x0 + 1.0;
    }
    (x0, x1, y0, y1)
}

/// The chart on `root`: its caption (the tasks, the metric, the number of runs), the axes over `ranges`
/// with their descriptions, and the grid.
fn build_chart<'a, 'b>(
    root: &'a DrawingArea<SVGBackend<'b>, Shift>,
    metric: Metric,
    curves: &[RunCurve],
    (x0, x1, y0, y1): (f64, f64, f64, f64),
    out: &Path,
) -> Result<Chart<'a, 'b>> {
    let (x_desc, y_desc, what) = match metric {
        Metric::Success => ("epoch", "evaluation success rate", "success rate"),
        Metric::Return => ("environment steps", "mean evaluation return", "return"),
    };
    // The title names the tasks only: group names can be long, and the legend carries them.
    let tasks: std::collections::BTreeSet<&str> = curves.iter().map(|c| c.task.as_str()).collect();
    let tasks: Vec<&str> = tasks.into_iter().collect();
    let title =
        format!("{}: {what} ({} run{})", tasks.join(", "), curves.len(), if curves.len() == 1 { "" } else { "s" });
    let mut chart = ChartBuilder::on(root)
        .caption(&title, ("sans-serif", CAPTION_FONT))
        .margin(MARGIN)
        .x_label_area_size(X_LABEL_AREA)
        .y_label_area_size(Y_LABEL_AREA)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(|e| plot_error(out, e))?;
    chart
        .configure_mesh()
        .x_desc(x_desc)
        .y_desc(y_desc)
        .light_line_style(RGBColor(246, 246, 246))
        .draw()
        .map_err(|e| plot_error(out, e))?;
    Ok(chart)
}

/// What the chart draws: the runs, their groups with each group's band (two runs or more), and the
/// reference curves with theirs, each band computed once for its area and its mean line.
struct Series<'c> {
    curves: &'c [RunCurve],
    references: &'c [Reference],
    groups: BTreeMap<&'c str, Vec<&'c RunCurve>>,
    group_bands: BTreeMap<&'c str, Band>,
    reference_bands: Vec<Band>,
}

impl<'c> Series<'c> {
    fn new(curves: &'c [RunCurve], references: &'c [Reference]) -> Self {
        let mut groups: BTreeMap<&str, Vec<&RunCurve>> = BTreeMap::new();
        for c in curves {
            groups.entry(c.group.as_str()).or_default().push(c);
        }
        let group_bands =
            groups.iter().filter(|(_, group)| group.len() >= 2).map(|(g, group)| (*g, band(group))).collect();
        let reference_bands = references.iter().map(|r| band(&r.seeds.iter().collect::<Vec<_>>())).collect();
        Series { curves, references, groups, group_bands, reference_bands }
    }

    /// Draws every series, bands first so that every line stays visible on top of them (the
    /// references' first of all), and returns the legend's entries in order, for placing the legend.
    fn draw(&self, chart: &mut Chart, out: &Path) -> Result<Vec<String>> {
        let mut labels = Vec::new();
        self.draw_reference_bands(chart, &mut labels, out)?;
        self.draw_reference_means(chart, &mut labels, out)?;
        self.draw_group_bands(chart, &mut labels, out)?;
        self.draw_runs(chart, &mut labels, out)?;
        self.draw_group_means(chart, &mut labels, out)?;
        Ok(labels)
    }

    /// The colour of a group's band and mean line.
    fn group_colour(&self, group: &str) -> RGBColor {
        group_colour(&self.groups.keys().cloned().collect::<Vec<_>>(), group)
    }

    /// Each reference's min-max band over its seeds (two seeds or more).
    fn draw_reference_bands(&self, chart: &mut Chart, labels: &mut Vec<String>, out: &Path) -> Result<()> {
        for (reference, b) in self.references.iter().zip(&self.reference_bands) {
            if reference.seeds.len() < 2 || b.len() < 2 {
                continue;
            }
            chart
                .draw_series(std::iter::once(Polygon::new(band_outline(b), REFERENCE_GREY.mix(0.15).filled())))
                .map_err(|e| plot_error(out, e))?
                .label(legend_entry(labels, format!("{} min-max ({} seeds)", reference.name, reference.seeds.len())))
                .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 20, y + 5)], REFERENCE_GREY.mix(0.15).filled()));
        }
        Ok(())
    }

    /// Each reference's mean over its seeds, dashed.
    fn draw_reference_means(&self, chart: &mut Chart, labels: &mut Vec<String>, out: &Path) -> Result<()> {
        for (reference, b) in self.references.iter().zip(&self.reference_bands) {
            let n = reference.seeds.len();
            let what = if n == 1 { String::new() } else { format!(" mean of {n} seeds") };
            chart
                .draw_series(DashedLineSeries::new(b.iter().map(|p| (p.0, p.1)), 8, 5, REFERENCE_GREY.stroke_width(3)))
                .map_err(|e| plot_error(out, e))?
                .label(legend_entry(labels, format!("{}{what}", reference.name)))
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], REFERENCE_GREY.stroke_width(3)));
        }
        Ok(())
    }

    /// Each group's min-max band over its runs.
    fn draw_group_bands(&self, chart: &mut Chart, labels: &mut Vec<String>, out: &Path) -> Result<()> {
        for (g, b) in &self.group_bands {
            if b.len() < 2 {
                continue;
            }
            let colour = self.group_colour(g);
            let seeds = self.groups[g].len();
            chart
                .draw_series(std::iter::once(Polygon::new(band_outline(b), colour.mix(0.18).filled())))
                .map_err(|e| plot_error(out, e))?
                .label(legend_entry(labels, format!("{g} min-max ({seeds} seeds)")))
                .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 20, y + 5)], colour.mix(0.18).filled()));
        }
        Ok(())
    }

    /// Every run as a thin line, in a colour of its own.
    fn draw_runs(&self, chart: &mut Chart, labels: &mut Vec<String>, out: &Path) -> Result<()> {
        for (i, c) in self.curves.iter().enumerate() {
            let (r, g, b) = PALETTE[i % PALETTE.len()];
            let colour = RGBColor(r, g, b);
            chart
                .draw_series(LineSeries::new(c.points.iter().cloned(), colour.stroke_width(1)))
                .map_err(|e| plot_error(out, e))?
                .label(legend_entry(labels, format!("{} seed {}", c.group, c.seed)))
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(2)));
        }
        Ok(())
    }

    /// Each group's mean over its runs, thick.
    fn draw_group_means(&self, chart: &mut Chart, labels: &mut Vec<String>, out: &Path) -> Result<()> {
        for (g, b) in &self.group_bands {
            if b.is_empty() {
                continue;
            }
            let colour = self.group_colour(g);
            let seeds = self.groups[g].len();
            chart
                .draw_series(LineSeries::new(b.iter().map(|p| (p.0, p.1)), colour.stroke_width(3)))
                .map_err(|e| plot_error(out, e))?
                .label(legend_entry(labels, format!("{g} mean of {seeds} seeds")))
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(3)));
        }
        Ok(())
    }
}

/// Records a legend entry in `labels` (for placing the legend) and returns it, for the series' label.
fn legend_entry(labels: &mut Vec<String>, label: String) -> String {
    labels.push(label.clone());
    label
}

/// The corner for the legend that covers the fewest points of the curves (each segment sampled, so a
/// line crossing a corner counts), the legend's size estimated from its labels; on a tie, success
/// curves keep the legend lower right (they rise toward the upper right) and returns upper left.
fn legend_corner(
    metric: Metric,
    lines: &[&[(f64, f64)]],
    labels: &[String],
    (x0, x1, y0, y1): (f64, f64, f64, f64),
) -> SeriesLabelPosition {
    // The plotting area in pixels (the image less margins, label areas and the caption, about 30 px
    // high at its font), and the legend's: its 14 px text in rows of about 19 px, about 7.5 px a
    // character, beside a 20 px sample.
    let margins = 2.0 * f64::from(MARGIN);
    let area_w = f64::from(IMAGE_SIZE.0) - margins - f64::from(Y_LABEL_AREA);
    let area_h = f64::from(IMAGE_SIZE.1) - margins - f64::from(X_LABEL_AREA) - 30.0;
    let longest = labels.iter().map(|l| l.chars().count()).max().unwrap_or(0) as f64;
    let w = ((longest * 7.5 + 45.0) / area_w).min(1.0) * (x1 - x0);
    let h = ((labels.len() as f64 * 19.0 + 12.0) / area_h).min(1.0) * (y1 - y0);
    use SeriesLabelPosition::*;
    let preference = match metric {
        Metric::Success => [LowerRight, UpperLeft, UpperRight, LowerLeft],
        Metric::Return => [UpperLeft, LowerRight, UpperRight, LowerLeft],
    };
    let covered = |corner: &SeriesLabelPosition| {
        let (left, bottom) = match corner {
            UpperLeft => (true, false),
            UpperRight => (false, false),
            LowerLeft => (true, true),
            _ => (false, true),
        };
        let (xa, xb) = if left { (x0, x0 + w) } else { (x1 - w, x1) };
        let (ya, yb) = if bottom { (y0, y0 + h) } else { (y1 - h, y1) };
        let inside = |(x, y): (f64, f64)| (xa..=xb).contains(&x) && (ya..=yb).contains(&y);
        lines
            .iter()
            .flat_map(|line| line.windows(2))
            .flat_map(|pair| {
                let ((xp, yp), (xq, yq)) = (pair[0], pair[1]);
                (0..8).map(move |k| {
                    let t = f64::from(k) / 8.0;
                    (xp + t * (xq - xp), yp + t * (yq - yp))
                })
            })
            .chain(lines.iter().filter_map(|line| line.last().copied()))
            .filter(|&p| inside(p))
            .count()
    };
    // `min_by_key` keeps the first of equal counts: the preferred corner.
    preference.into_iter().min_by_key(covered).expect("four corners")
}

/// The colour of a group's mean line and band: black for one group, a dark shade per group otherwise.
fn group_colour(groups: &[&str], group: &str) -> RGBColor {
    const DARK: [(u8, u8, u8); 5] = [(20, 20, 20), (150, 20, 20), (20, 90, 150), (20, 120, 40), (110, 40, 140)];
    let i = groups.iter().position(|g| *g == group).unwrap_or(0);
    let (r, g, b) = DARK[i % DARK.len()];
    RGBColor(r, g, b)
}

/// Draws the learning curves of `runs` (run folders with `config.json` and `progress.csv`), and beside
/// them the published curves of `references` ([`read_reference`]), to `out`, which must end in `.svg`.
/// The file is written atomically.
pub fn plot_runs(runs: &[PathBuf], references: &[PathBuf], out: &Path) -> Result<()> {
    let ext = out.extension().and_then(|e| e.to_str()).map(|e| e.to_ascii_lowercase());
    match ext.as_deref() {
        Some("svg") => {}
        Some("png") => {
            return Err(Error::file(
                out,
                None,
                "PNG output is not supported (it would need a font library): use --out FILE.svg, which any browser opens",
            ));
        }
        _ => return Err(Error::file(out, None, "the plot is written as SVG: the file name must end in .svg")),
    }
    let (metric, curves) = read_curves(runs)?;
    let references = references
        .iter()
        .map(|file| {
            let reference = read_reference(file)?;
            if reference.metric != metric {
                let (theirs, ours) = (reference.metric.described(), metric.described());
                return Err(Error::file(file, Some(1), format!("holds {theirs}, but the runs are plotted as {ours}")));
            }
            Ok(reference)
        })
        .collect::<Result<Vec<_>>>()?;
    let svg = render_svg(metric, &curves, &references, out)?;
    write_atomic(out, svg.as_bytes())
}

#[cfg(test)]
mod tests {
    use super::{Label, Metric, RunCurve, band, flatten_settings, group_names, legend_corner, plot_runs, render_svg};
    use plotters::prelude::SeriesLabelPosition;
    use std::collections::BTreeMap;
    use std::path::{Path, PathBuf};

    fn curve(group: &str, seed: u64, ys: &[f64]) -> RunCurve {
        RunCurve {
            task: group.split(' ').next().unwrap_or_default().into(),
            group: group.into(),
            seed,
            points: ys.iter().enumerate().map(|(i, y)| ((i + 1) as f64, *y)).collect(),
        }
    }

    #[test]
    fn band_is_mean_min_max_over_common_x() {
        let a = curve("push", 1, &[0.0, 0.5, 1.0]);
        let b = curve("push", 2, &[0.2, 0.3]);
        let got = band(&[&a, &b]);
        assert_eq!(got.len(), 2);
        assert_eq!(got[0], (1.0, 0.1, 0.0, 0.2));
        assert!((got[1].1 - 0.4).abs() < 1e-12 && got[1].2 == 0.3 && got[1].3 == 0.5);
    }

    #[test]
    fn svg_has_labels_lines_and_band() {
        let curves = vec![curve("reach", 1, &[0.1, 0.6, 1.0]), curve("reach", 2, &[0.0, 0.8, 0.9])];
        let svg = render_svg(Metric::Success, &curves, &[], Path::new("x.svg")).unwrap();
        for text in ["reach seed 1", "reach seed 2", "reach mean of 2 seeds", "evaluation success rate", "epoch"] {
            assert!(svg.contains(text), "missing {text}");
        }
        assert!(svg.contains("<polygon"), "no band");
    }

    #[test]
    fn legend_goes_where_the_curves_are_not() {
        let labels = vec!["pick-place seed 0".to_string(), "pick-place seed 1".to_string()];
        let corner = |ys: &[f64]| {
            let c = curve("pick-place", 0, ys);
            let x1 = ys.len() as f64;
            legend_corner(Metric::Success, &[c.points.as_slice()], &labels, (0.0, x1, 0.0, 1.0))
        };
        let rising: Vec<f64> = (0..20).map(|i| f64::from(i) / 19.0).collect();
        assert_eq!(corner(&rising), SeriesLabelPosition::LowerRight);
        // Low curves, which a lower-right legend would hide: the legend goes above them.
        assert_eq!(corner(&[0.0, 0.1, 0.0, 0.2, 0.1, 0.3, 0.1, 0.2, 0.3, 0.1]), SeriesLabelPosition::UpperLeft);
        // High from the start: below them, on the right.
        assert_eq!(corner(&[0.9, 1.0, 0.95, 1.0, 1.0, 0.98, 1.0, 1.0]), SeriesLabelPosition::LowerRight);
        let returns = curve("half-cheetah", 0, &[-500.0, 1000.0, 3000.0, 4500.0, 5200.0, 5600.0]);
        let return_corner =
            legend_corner(Metric::Return, &[returns.points.as_slice()], &labels, (0.0, 7.0, -600.0, 5700.0));
        assert_eq!(return_corner, SeriesLabelPosition::UpperLeft);
    }

    fn label(task: &str, seed: u64, settings: &[(&str, &str)]) -> Label {
        Label {
            task: task.into(),
            seed,
            settings: settings.iter().map(|(k, v)| (k.to_string(), v.to_string())).collect(),
        }
    }

    #[test]
    fn runs_are_grouped_by_the_settings_that_differ() {
        let labels = [
            label("push", 0, &[("--algo", "td3"), ("--tau", "0.005")]),
            label("push", 1, &[("--algo", "td3"), ("--tau", "0.005")]),
            label("push", 0, &[("--algo", "ddpg"), ("--tau", "0.005")]),
            label("reach", 0, &[("--algo", "ddpg")]),
            label("push", 2, &[("--tau", "0.005")]),
        ];
        assert_eq!(
            group_names(&labels),
            ["push --algo td3", "push --algo td3", "push --algo ddpg", "reach", "push --algo ?"]
        );
        let many: Vec<(String, String)> = (0..5).map(|i| (format!("--s{i}"), "1".to_string())).collect();
        let many: Vec<(&str, &str)> = many.iter().map(|(k, v)| (k.as_str(), v.as_str())).collect();
        let two_presets = [label("reach", 0, &many), label("reach", 1, &[])];
        assert_eq!(
            group_names(&two_presets),
            ["reach --s0 1 --s1 1 --s2 1 +2 more", "reach --s0 ? --s1 ? --s2 ? +2 more"]
        );
    }

    #[test]
    fn config_leaves_become_flags_and_seed_does_not() {
        let config = serde_json::json!({
            "task": "push", "seed": 4, "threads": 2, "rarity_priority": 1.0,
            "td3": {"hidden": [256, 256], "algo": "ddpg"}
        });
        let mut settings = BTreeMap::new();
        flatten_settings(&config, &mut settings);
        let got: Vec<(&str, &str)> = settings.iter().map(|(k, v)| (k.as_str(), v.as_str())).collect();
        assert_eq!(got, [("--algo", "ddpg"), ("--hidden", "256,256"), ("--rarity-priority", "1"), ("env", "rapier")]);
        // A run on another env (fetch_rapier.train(env=...)) groups apart from rapier's.
        let mut settings = BTreeMap::new();
        flatten_settings(&serde_json::json!({"task": "push", "env": "FetchPush-v4"}), &mut settings);
        assert_eq!(settings.get("env").map(String::as_str), Some("FetchPush-v4"));
    }

    #[test]
    fn png_is_refused_with_a_hint() {
        let e = plot_runs(&[PathBuf::from("nowhere")], &[], Path::new("out.png")).unwrap_err();
        assert!(e.0.contains(".svg"), "{e}");
    }
}
