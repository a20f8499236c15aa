//! A real training process killed with SIGKILL in the middle of an epoch, then resumed with `--resume`:
//! the run ends with every epoch once in `progress.csv` and a loadable checkpoint.

use std::path::Path;
use std::process::Command;
use std::time::{Duration, Instant};

const AGENT: &str = env!("CARGO_BIN_EXE_agent");

fn small_reach(out: &Path) -> Command {
    let mut cmd = Command::new(AGENT);
    cmd.args(["reach", "--epochs", "3", "--cycles", "3", "--episodes-per-cycle", "4", "--envs", "4"])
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

#[test]
fn sigkill_mid_run_then_resume_completes_the_run() {
    let dir = std::env::temp_dir().join(format!("agent-resume-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let mut child = small_reach(&dir).stdout(std::process::Stdio::null()).spawn().unwrap();
    let start = Instant::now();
    while progress_rows(&dir).is_empty() {
        assert!(start.elapsed() < Duration::from_secs(120), "first epoch never finished");
        if let Some(status) = child.try_wait().unwrap() {
            panic!("training ended before it could be killed: {status}");
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    // Epoch 2 is under way: kill the process without warning.
    child.kill().unwrap();
    child.wait().unwrap();
    let rows_at_kill = progress_rows(&dir).len();
    assert!(rows_at_kill < 3, "killed after the run ended");

    let status = Command::new(AGENT).args(["reach", "--resume"]).arg(&dir).stdout(std::process::Stdio::null()).status().unwrap();
    assert!(status.success());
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
    let leftovers: Vec<_> = std::fs::read_dir(&dir).unwrap().map(|e| e.unwrap().file_name()).filter(|n| n.to_string_lossy().ends_with(".tmp")).collect();
    assert!(leftovers.is_empty(), "temporary files left: {leftovers:?}");
    std::fs::remove_dir_all(&dir).unwrap();
}
