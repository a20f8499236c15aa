//! A run folder (`config.json`, `progress.csv`, `checkpoint.safetensors`, `best.safetensors`) and what a person watching a run
//! sees: a progress bar with ETA on a terminal, plain log lines otherwise, and one summary line per epoch.

use crate::config::TrainConfig;
use crate::error::{Error, Result};
use crate::io::csv::{Table, append_row, write_atomic};
use crate::learn::td3::{Td3, UpdateStats};
use indicatif::{ProgressBar, ProgressStyle};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};

/// The columns of `progress.csv`; those that do not apply to a task stay empty.
pub const PROGRESS_COLUMNS: [&str; 9] =
    ["epoch", "env_steps", "updates", "success_rate", "mean_return", "critic_loss", "actor_loss", "mean_q", "wall_s"];

/// File names inside a run folder.
pub const CONFIG_FILE: &str = "config.json";
/// See [`CONFIG_FILE`].
pub const PROGRESS_FILE: &str = "progress.csv";

/// Sums of what the updates of one epoch (or evaluation period) measured: the loss columns of
/// `progress.csv`.
#[derive(Debug, Clone, Copy, Default, serde::Serialize, serde::Deserialize)]
pub struct UpdateTotals {
    critic: f64,
    actor: f64,
    actor_updates: u64,
    q: f64,
    updates: u64,
}

impl UpdateTotals {
    /// Adds one update's measurements.
    pub fn add(&mut self, stats: &UpdateStats) {
        self.critic += stats.critic_loss as f64;
        self.q += stats.mean_q as f64;
        if let Some(actor) = stats.actor_loss {
            self.actor += actor as f64;
            self.actor_updates += 1;
        }
        self.updates += 1;
    }

    /// Adds another period's totals.
    pub fn merge(&mut self, other: &UpdateTotals) {
        self.critic += other.critic;
        self.actor += other.actor;
        self.actor_updates += other.actor_updates;
        self.q += other.q;
        self.updates += other.updates;
    }

    fn mean(sum: f64, n: u64) -> f64 {
        if n == 0 { f64::NAN } else { sum / n as f64 }
    }

    /// Whether every mean is finite (NaN only where no update ran).
    pub fn finite(&self) -> bool {
        self.updates == 0 || (self.critic.is_finite() && self.q.is_finite() && self.actor.is_finite())
    }

    /// The `progress.csv` row (see [`PROGRESS_COLUMNS`]); `success_rate` is NaN where it does not apply.
    pub fn progress_row(
        &self,
        epoch: usize,
        env_steps: u64,
        updates: u64,
        success_rate: f64,
        mean_return: f64,
        wall_s: f64,
    ) -> [f64; 9] {
        [
            epoch as f64,
            env_steps as f64,
            updates as f64,
            success_rate,
            mean_return,
            Self::mean(self.critic, self.updates),
            Self::mean(self.actor, self.actor_updates),
            Self::mean(self.q, self.updates),
            wall_s,
        ]
    }
}

/// Whether every weight of the learner is finite: checked before a checkpoint replaces the last good one.
pub fn weights_finite(td3: &Td3) -> bool {
    td3.named_parameters().iter().all(|(_, _, v)| v.iter().all(|x| x.is_finite()))
}

/// What is called with each row appended to `progress.csv` (in [`PROGRESS_COLUMNS`]' order), after the
/// row and its epoch's checkpoint are on disk: how an embedder (the Python package) follows a run epoch
/// by epoch. The trainer goes on when the hook returns, so a hook that waits keeps the folder as it is.
pub type RowHook = std::sync::Arc<dyn Fn(&[f64]) + Send + Sync>;

/// A run folder being written.
pub struct RunDir {
    path: PathBuf,
    elapsed_before: f64,
    on_row: Option<RowHook>,
}

impl RunDir {
    /// Creates a new run folder and writes its `config.json`. Fails if the folder already holds a run.
    pub fn create(path: &Path, config: &TrainConfig) -> Result<Self> {
        if path.join(CONFIG_FILE).exists() {
            return Err(Error::file(path, None, "already holds a run (use --resume to continue it)"));
        }
        std::fs::create_dir_all(path).map_err(|e| Error::file(path, None, format!("cannot create: {e}")))?;
        let run = RunDir { path: path.to_path_buf(), elapsed_before: 0.0, on_row: None };
        run.write_config(config)?;
        Ok(run)
    }

    /// Opens an existing run: its configuration, and the folder positioned to continue after `epochs`
    /// completed rows (rows of later epochs, written after the checkpoint, are dropped).
    pub fn open(path: &Path) -> Result<(Self, TrainConfig)> {
        let config = read_config(path)?;
        // A process killed mid-write leaves its temporary file; the real file is intact.
        if let Ok(entries) = std::fs::read_dir(path) {
            for entry in entries.flatten() {
                if entry.file_name().to_string_lossy().ends_with(".tmp") {
                    let _ = std::fs::remove_file(entry.path());
                }
            }
        }
        Ok((RunDir { path: path.to_path_buf(), elapsed_before: 0.0, on_row: None }, config))
    }

    /// Rewrites `config.json` where `config` differs from the `recorded` one (a resumed run given a new
    /// length), so that `agent eval` and the next `--resume` read what the run now is.
    pub fn update_config(&self, config: &TrainConfig, recorded: &TrainConfig) -> Result<()> {
        if config == recorded {
            return Ok(());
        }
        self.write_config(config)
    }

    fn write_config(&self, config: &TrainConfig) -> Result<()> {
        let json = serde_json::to_string_pretty(config).expect("config serialises");
        write_atomic(&self.path.join(CONFIG_FILE), json.as_bytes())
    }

    /// Keeps the first `rows` rows of `progress.csv` (those the checkpoint covers) and remembers their
    /// wall time, so a resumed run neither duplicates nor loses rows.
    pub fn truncate_progress(&mut self, rows: usize) -> Result<()> {
        let file = self.path.join(PROGRESS_FILE);
        if !file.exists() {
            if rows == 0 {
                return Ok(());
            }
            return Err(Error::file(&file, None, format!("missing, but the checkpoint is at epoch {rows}")));
        }
        let mut table = Table::read(&file, true)?;
        if table.rows.len() < rows {
            return Err(Error::file(
                &file,
                None,
                format!("has {} rows, but the checkpoint is at epoch {rows}", table.rows.len()),
            ));
        }
        table.rows.truncate(rows);
        let wall = table.column_index("wall_s").and_then(|i| table.rows.last().map(|r| r[i]));
        self.elapsed_before = wall.filter(|w| w.is_finite()).unwrap_or(0.0);
        table.write(&file)
    }

    /// The folder.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Wall time of the earlier invocations of a resumed run (0 for a new run).
    pub fn elapsed_before(&self) -> f64 {
        self.elapsed_before
    }

    /// Calls `hook` with each row [`RunDir::append_progress`] appends from now on.
    pub fn with_row_hook(mut self, hook: Option<RowHook>) -> Self {
        self.on_row = hook;
        self
    }

    /// Appends one complete row to `progress.csv`, then hands it to the row hook.
    pub fn append_progress(&self, row: &[f64]) -> Result<()> {
        append_row(&self.path.join(PROGRESS_FILE), &PROGRESS_COLUMNS, row)?;
        if let Some(hook) = &self.on_row {
            hook(row);
        }
        Ok(())
    }
}

/// Checks that `run` is a folder; the message names the folder to give instead when it is a file in one
/// (`runs/x/config.json`).
pub fn check_run_folder(run: &Path) -> Result<()> {
    if run.is_file() {
        let parent = run.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
        let what = format!("is a file: give the run folder that holds it ({})", parent.display());
        return Err(Error::file(run, None, what));
    }
    if !run.is_dir() {
        return Err(Error::file(run, None, "no such run folder"));
    }
    Ok(())
}

/// Reads a run's `config.json`, naming the file in errors.
pub fn read_config(run: &Path) -> Result<TrainConfig> {
    check_run_folder(run)?;
    let file = run.join(CONFIG_FILE);
    let text = std::fs::read_to_string(&file).map_err(|e| Error::file(&file, None, format!("cannot read: {e}")))?;
    let config: TrainConfig = serde_json::from_str(&text)
        .map_err(|e| Error::file(&file, Some(e.line() as u64), format!("bad config: {e}")))?;
    config.validate().map_err(|e| Error::file(&file, None, e))?;
    Ok(config)
}

/// Progress reporting for a run.
pub struct Progress {
    bar: Option<ProgressBar>,
    units_per_epoch: usize,
}

impl Progress {
    /// A progress display over `epochs` epochs of `units_per_epoch` units (cycles), starting at
    /// `start_epoch`. Draws a bar only when stdout is a terminal.
    pub fn new(epochs: usize, units_per_epoch: usize, start_epoch: usize) -> Self {
        let bar = std::io::stdout().is_terminal().then(|| {
            let bar = ProgressBar::new((epochs * units_per_epoch) as u64);
            bar.set_style(
                ProgressStyle::with_template("{elapsed_precise} [{wide_bar}] {percent}% ETA {eta_precise} {msg}")
                    .expect("valid template"),
            );
            bar.set_position((start_epoch * units_per_epoch) as u64);
            bar
        });
        Progress { bar, units_per_epoch }
    }

    /// One unit of `epoch` done.
    pub fn tick(&mut self, epoch: usize, unit: usize) {
        if let Some(bar) = &self.bar {
            bar.set_position((epoch * self.units_per_epoch + unit) as u64);
        }
    }

    /// Prints a line above the bar.
    pub fn message(&self, line: &str) {
        match &self.bar {
            Some(bar) => bar.println(line),
            None => println!("{line}"),
        }
    }

    /// The one-line summary of an epoch.
    #[allow(clippy::too_many_arguments)]
    pub fn epoch_done(
        &mut self,
        epoch: usize,
        epochs: usize,
        success: f64,
        mean_return: f64,
        env_steps: u64,
        wall: f64,
        unstable: usize,
    ) {
        let unstable = if unstable > 0 { format!(" unstable_episodes {unstable}") } else { String::new() };
        let line = format!(
            "epoch {epoch}/{epochs} success_rate {success:.3} mean_return {mean_return:.2} env_steps {env_steps} wall_s {wall:.1}{unstable}"
        );
        if let Some(bar) = &self.bar {
            bar.set_message(format!("success {success:.2}"));
        }
        self.message(&line);
    }

    /// Removes the bar.
    pub fn finish(&self) {
        if let Some(bar) = &self.bar {
            bar.finish_and_clear();
        }
    }
}
