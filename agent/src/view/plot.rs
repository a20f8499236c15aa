//! `agent plot`: learning curves of one or more run folders as an SVG file.
//!
//! Goal tasks are drawn as evaluation success rate against epoch; runs without a success rate (the
//! half-cheetah) as mean evaluation return against environment steps. Every run is one thin line,
//! labelled `<task> seed <seed>`; runs that share a task also get their mean (thick line) and a min-max
//! band. Text is left to the SVG viewer's fonts (plotters' SVG backend without a font library), so no
//! system font or C library is needed.

use crate::error::{Error, Result};
use crate::io::csv::{Table, write_atomic};
use plotters::prelude::*;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// One run's curve, read from its folder.
#[derive(Debug, Clone)]
pub struct RunCurve {
    /// The run's task (`config.json`'s "task").
    pub task: String,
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

/// Reads `task` and `seed` from a run's `config.json` (only those two fields, so that a config written
/// by another version of the program still plots).
fn read_label(run: &Path) -> Result<(String, u64)> {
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
    Ok((task, seed))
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
fn read_run(run: &Path) -> Result<(String, u64, Curve, Curve)> {
    if !run.is_dir() {
        return Err(Error::file(run, None, "no such run folder"));
    }
    let (task, seed) = read_label(run)?;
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
    Ok((task, seed, success, returns))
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
    let with_success = read.iter().filter(|r| !r.2.is_empty()).count();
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
    let curves = read
        .into_iter()
        .map(|(task, seed, success, returns)| RunCurve {
            task,
            seed,
            points: if metric == Metric::Success { success } else { returns },
        })
        .collect();
    Ok((metric, curves))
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

/// Renders the curves as SVG text.
fn render_svg(metric: Metric, curves: &[RunCurve], out: &Path) -> Result<String> {
    let mut tasks: BTreeMap<&str, Vec<&RunCurve>> = BTreeMap::new();
    for c in curves {
        tasks.entry(c.task.as_str()).or_default().push(c);
    }
    let task_names: Vec<&str> = tasks.keys().cloned().collect();
    let (x_desc, y_desc, what) = match metric {
        Metric::Success => ("epoch", "evaluation success rate", "success rate"),
        Metric::Return => ("environment steps", "mean evaluation return", "return"),
    };
    let title =
        format!("{}: {what} ({} run{})", task_names.join(", "), curves.len(), if curves.len() == 1 { "" } else { "s" });

    let all = curves.iter().flat_map(|c| c.points.iter());
    let (mut x0, mut x1, mut y0, mut y1) = (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY);
    for &(x, y) in all {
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

    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (900, 560)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| plot_error(out, e))?;
        let mut chart = ChartBuilder::on(&root)
            .caption(&title, ("sans-serif", 22))
            .margin(16)
            .x_label_area_size(44)
            .y_label_area_size(64)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(|e| plot_error(out, e))?;
        chart
            .configure_mesh()
            .x_desc(x_desc)
            .y_desc(y_desc)
            .light_line_style(RGBColor(246, 246, 246))
            .draw()
            .map_err(|e| plot_error(out, e))?;

        // Bands first, so every line stays visible on top of them.
        for (t, group) in &tasks {
            if group.len() < 2 {
                continue;
            }
            let b = band(group);
            if b.len() < 2 {
                continue;
            }
            let colour = group_colour(&task_names, t);
            let mut outline: Vec<(f64, f64)> = b.iter().map(|p| (p.0, p.3)).collect();
            outline.extend(b.iter().rev().map(|p| (p.0, p.2)));
            chart
                .draw_series(std::iter::once(Polygon::new(outline, colour.mix(0.18).filled())))
                .map_err(|e| plot_error(out, e))?
                .label(format!("{t} min-max ({} seeds)", group.len()))
                .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 20, y + 5)], colour.mix(0.18).filled()));
        }
        for (i, c) in curves.iter().enumerate() {
            let (r, g, b) = PALETTE[i % PALETTE.len()];
            let colour = RGBColor(r, g, b);
            chart
                .draw_series(LineSeries::new(c.points.iter().cloned(), colour.stroke_width(1)))
                .map_err(|e| plot_error(out, e))?
                .label(format!("{} seed {}", c.task, c.seed))
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(2)));
        }
        for (t, group) in &tasks {
            if group.len() < 2 {
                continue;
            }
            let b = band(group);
            if b.is_empty() {
                continue;
            }
            let colour = group_colour(&task_names, t);
            chart
                .draw_series(LineSeries::new(b.iter().map(|p| (p.0, p.1)), colour.stroke_width(3)))
                .map_err(|e| plot_error(out, e))?
                .label(format!("{t} mean of {} seeds", group.len()))
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(3)));
        }
        chart
            .configure_series_labels()
            .position(if metric == Metric::Success {
                SeriesLabelPosition::LowerRight
            } else {
                SeriesLabelPosition::UpperLeft
            })
            .background_style(WHITE.mix(0.85))
            .border_style(RGBColor(160, 160, 160))
            .label_font(("sans-serif", 14))
            .draw()
            .map_err(|e| plot_error(out, e))?;
        root.present().map_err(|e| plot_error(out, e))?;
    }
    Ok(svg)
}

/// The colour of a task's mean line and band: black for one task, a dark shade per task otherwise.
fn group_colour(tasks: &[&str], task: &str) -> RGBColor {
    const DARK: [(u8, u8, u8); 5] = [(20, 20, 20), (150, 20, 20), (20, 90, 150), (20, 120, 40), (110, 40, 140)];
    let i = tasks.iter().position(|t| *t == task).unwrap_or(0);
    let (r, g, b) = DARK[i % DARK.len()];
    RGBColor(r, g, b)
}

/// Draws the learning curves of `runs` (run folders with `config.json` and `progress.csv`) to `out`,
/// which must end in `.svg`. The file is written atomically.
pub fn plot_runs(runs: &[PathBuf], out: &Path) -> Result<()> {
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
    let svg = render_svg(metric, &curves, out)?;
    write_atomic(out, svg.as_bytes())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn curve(task: &str, seed: u64, ys: &[f64]) -> RunCurve {
        RunCurve { task: task.into(), seed, points: ys.iter().enumerate().map(|(i, y)| ((i + 1) as f64, *y)).collect() }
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
        let svg = render_svg(Metric::Success, &curves, Path::new("x.svg")).unwrap();
        for text in ["reach seed 1", "reach seed 2", "reach mean of 2 seeds", "evaluation success rate", "epoch"] {
            assert!(svg.contains(text), "missing {text}");
        }
        assert!(svg.contains("<polygon"), "no band");
    }

    #[test]
    fn png_is_refused_with_a_hint() {
        let e = plot_runs(&[PathBuf::from("nowhere")], Path::new("out.png")).unwrap_err();
        assert!(e.0.contains(".svg"), "{e}");
    }
}
