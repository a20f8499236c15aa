//! A real training process killed with SIGKILL in the middle of an epoch (or stopped with Ctrl-C), then
//! resumed with `--resume`: the run ends with every epoch once in `progress.csv` and a loadable
//! checkpoint, and with `--save-buffer` with the same weights as an uninterrupted run.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

const AGENT: &str = env!("CARGO_BIN_EXE_agent");

fn small_reach(out: &Path) -> Command {
    small_reach_for(3, out)
}

fn small_reach_for(epochs: usize, out: &Path) -> Command {
    let mut cmd = Command::new(AGENT);
    cmd.stdout(std::process::Stdio::null());
    cmd.args(["reach", "--epochs", &epochs.to_string(), "--cycles", "3", "--episodes-per-cycle", "4", "--envs", "4"])
        .args(["--updates-per-episode", "5", "--random-steps", "200", "--batch-size", "32", "--hidden", "32,32"])
        .args(["--eval-episodes", "4", "--threads", "1", "--seed", "9", "--out"])
        .arg(out);
    cmd
}

fn progress_rows(dir: &Path) -> Vec<String> {
    std::fs::read_to_string(dir.join("progress.csv"))
        .map(|t| t.lines().skip(1).map(str::to_string).collect())
        .unwrap_or_default()
}

fn small_cheetah(out: &Path) -> Command {
    let mut cmd = Command::new(AGENT);
    cmd.stdout(std::process::Stdio::null());
    cmd.args(["half-cheetah", "--steps", "3000", "--eval-every", "1000", "--random-steps", "500"])
        .args(["--batch-size", "32", "--hidden", "32,32", "--eval-episodes", "1", "--threads", "1", "--seed", "4"])
        .arg("--out")
        .arg(out);
    cmd
}

/// Starts `cmd`, waits for its first `progress.csv` row and kills it with SIGKILL while epoch 2 runs.
fn kill_after_first_epoch(cmd: Command) {
    stop_after_first_epoch(cmd, libc::SIGKILL);
}

/// Starts `cmd`, waits for its first `progress.csv` row and sends it `signal`; waits for it to end.
fn stop_after_first_epoch(mut cmd: Command, signal: i32) -> std::process::ExitStatus {
    let out = cmd.get_args().skip_while(|a| *a != "--out").nth(1).map(PathBuf::from).expect("--out");
    let mut child = cmd.spawn().unwrap();
    let start = Instant::now();
    while progress_rows(&out).is_empty() {
        assert!(start.elapsed() < Duration::from_secs(120), "first epoch never finished");
        if let Some(status) = child.try_wait().unwrap() {
            panic!("training ended before it could be killed: {status}");
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    // SAFETY: signalling our own child, which has not been waited for (its pid is still ours).
    assert_eq!(unsafe { libc::kill(child.id() as i32, signal) }, 0);
    let status = child.wait().unwrap();
    assert!(progress_rows(&out).len() < 3, "stopped after the run ended");
    status
}

fn weights(dir: &Path) -> Vec<(String, Vec<u8>)> {
    weights_in(dir, "checkpoint.safetensors")
}

/// The tensors of checkpoint `file` in run folder `dir`, by name.
fn weights_in(dir: &Path, file: &str) -> Vec<(String, Vec<u8>)> {
    let bytes = std::fs::read(dir.join(file)).unwrap();
    let tensors = safetensors::SafeTensors::deserialize(&bytes).unwrap();
    let mut names: Vec<String> = tensors.names().into_iter().map(str::to_string).collect();
    names.sort();
    names.into_iter().map(|n| (n.clone(), tensors.tensor(&n).unwrap().data().to_vec())).collect()
}

fn resume(task: &str, dir: &Path) {
    let status =
        Command::new(AGENT).args([task, "--resume"]).arg(dir).stdout(std::process::Stdio::null()).status().unwrap();
    assert!(status.success());
}

/// Runs `make(dir)` with `--save-buffer` once uninterrupted and once stopped by `signal` after its first
/// epoch and resumed; asserts both end with the same rows (wall time aside) and the same weights.
/// Calls `check_stopped` on the stopped run's folder before resuming it. Returns the resumed folder.
fn stopped_and_resumed_equals_uninterrupted(
    name: &str,
    task: &str,
    make: fn(&Path) -> Command,
    signal: i32,
    check_stopped: impl Fn(&Path, std::process::ExitStatus),
) -> PathBuf {
    let base = std::env::temp_dir().join(format!("agent-resume-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&base);
    let (whole, resumed) = (base.join("whole"), base.join("resumed"));
    let mut uninterrupted = make(&whole);
    uninterrupted.arg("--save-buffer");
    assert!(uninterrupted.status().unwrap().success());
    let mut interrupted = make(&resumed);
    interrupted.arg("--save-buffer");
    let status = stop_after_first_epoch(interrupted, signal);
    check_stopped(&resumed, status);
    resume(task, &resumed);
    assert_eq!(without_wall_time(&progress_rows(&whole)), without_wall_time(&progress_rows(&resumed)));
    assert!(weights(&whole) == weights(&resumed), "final weights differ from the uninterrupted run's");
    // The best epoch's checkpoint too: the resumed run compares against the score it stopped with.
    let best = |dir: &Path| weights_in(dir, "best.safetensors");
    assert!(best(&whole) == best(&resumed), "best checkpoints differ from the uninterrupted run's");
    resumed
}

#[test]
fn ctrl_c_mid_epoch_checkpoints_where_it_stands_and_resume_continues_exactly() {
    let dir =
        stopped_and_resumed_equals_uninterrupted("ctrlc", "reach", small_reach, libc::SIGINT, |stopped, status| {
            assert!(status.success(), "Ctrl-C is a clean exit: {status}");
            // The checkpoint sits inside the unfinished epoch, after at least one cycle of it.
            let bytes = std::fs::read(stopped.join("checkpoint.safetensors")).unwrap();
            let (_, header) = safetensors::SafeTensors::read_metadata(&bytes).unwrap();
            let position: usize = header.metadata().as_ref().unwrap()["epoch_collects"].parse().unwrap();
            assert!(position >= 1, "Ctrl-C checkpoint at cycle {position}");
        });
    std::fs::remove_dir_all(dir.parent().unwrap()).unwrap();
}

#[test]
fn half_cheetah_resumes_exactly_with_a_saved_buffer() {
    let dir =
        stopped_and_resumed_equals_uninterrupted("cheetah", "half-cheetah", small_cheetah, libc::SIGKILL, |_, _| {});
    let rows = progress_rows(&dir);
    let epochs: Vec<&str> = rows.iter().map(|r| r.split(',').next().unwrap()).collect();
    assert_eq!(epochs, ["1", "2", "3"], "each evaluation exactly once: {rows:?}");
    std::fs::remove_dir_all(dir.parent().unwrap()).unwrap();
}

fn without_wall_time(rows: &[String]) -> Vec<String> {
    rows.iter().map(|r| r.rsplit_once(',').unwrap().0.to_string()).collect()
}

#[test]
fn with_a_saved_buffer_a_resumed_run_equals_an_uninterrupted_one() {
    let dir = stopped_and_resumed_equals_uninterrupted("exact", "reach", small_reach, libc::SIGKILL, |_, _| {});
    std::fs::remove_dir_all(dir.parent().unwrap()).unwrap();
}

#[test]
fn a_finished_run_extended_with_epochs_equals_one_started_that_long() {
    let base = std::env::temp_dir().join(format!("agent-resume-extend-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&base);
    let (long, extended) = (base.join("long"), base.join("extended"));
    assert!(small_reach_for(4, &long).arg("--save-buffer").status().unwrap().success());
    assert!(small_reach_for(3, &extended).arg("--save-buffer").status().unwrap().success());

    let extend = |epochs: &str| {
        Command::new(AGENT).args(["reach", "--resume"]).arg(&extended).args(["--epochs", epochs]).output().unwrap()
    };
    let out = extend("4");
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert_eq!(without_wall_time(&progress_rows(&long)), without_wall_time(&progress_rows(&extended)));
    assert!(weights(&long) == weights(&extended), "final weights differ from the run started with --epochs 4");
    assert_eq!(std::fs::read(long.join("config.json")).unwrap(), std::fs::read(extended.join("config.json")).unwrap());

    // A length the run has already passed is refused, and the folder is left as it was.
    let out = extend("2");
    assert!(!out.status.success());
    assert_eq!(String::from_utf8_lossy(&out.stderr).trim(), "error: --epochs 2: the run has already trained 4 epochs");
    assert_eq!(progress_rows(&extended).len(), 4);
    std::fs::remove_dir_all(&base).unwrap();
}

#[test]
fn sigkill_mid_run_then_resume_completes_the_run() {
    let dir = std::env::temp_dir().join(format!("agent-resume-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    kill_after_first_epoch(small_reach(&dir));
    resume("reach", &dir);
    let rows = progress_rows(&dir);
    let epochs: Vec<&str> = rows.iter().map(|r| r.split(',').next().unwrap()).collect();
    assert_eq!(epochs, ["1", "2", "3"], "each epoch exactly once: {rows:?}");
    let env_steps: Vec<&str> = rows.iter().map(|r| r.split(',').nth(1).unwrap()).collect();
    assert_eq!(env_steps, ["600", "1200", "1800"]);

    // A conflicting flag on resume names itself.
    let out = Command::new(AGENT).args(["reach", "--resume"]).arg(&dir).args(["--seed", "10"]).output().unwrap();
    assert!(!out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(stderr.trim(), "error: --seed 10 conflicts with the run's recorded value 9");

    let eval = Command::new(AGENT).args(["eval", "--episodes", "4", "--run"]).arg(&dir).output().unwrap();
    assert!(eval.status.success());
    let stdout = String::from_utf8_lossy(&eval.stdout);
    assert!(stdout.lines().last().unwrap().starts_with("success_rate: "), "{stdout}");
    let leftovers: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .filter(|n| n.to_string_lossy().ends_with(".tmp"))
        .collect();
    assert!(leftovers.is_empty(), "temporary files left: {leftovers:?}");
    std::fs::remove_dir_all(&dir).unwrap();
}
