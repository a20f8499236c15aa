//! The viewers: `agent plot` (learning curves as SVG) and `agent replay --html` (a 3D replay page).
//! The headless-browser check is `#[ignore]`d: it needs chromium (see tools/browser_check/check.sh).

use agent::io::csv::Table;
use agent::view::html::{replay_from_fetch_trace, replay_html, write_replay_html};
use agent::view::plot::plot_runs;
use sim::TaskKind;
use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// A fresh folder for one test's files.
fn scratch(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("viewer").join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn mujoco_trace(name: &str) -> (Table, PathBuf) {
    let path = root().join("tests/data/mujoco").join(name);
    (Table::read(&path, false).unwrap(), path)
}

/// The replay page of MuJoCo's pick-and-place trace 0, with trace 1 overlaid.
fn pick_page(dir: &Path) -> PathBuf {
    let (trace, path) = mujoco_trace("pick_0.trace.csv");
    let (other, other_path) = mujoco_trace("pick_1.trace.csv");
    let data = replay_from_fetch_trace(&trace, &path, TaskKind::PickAndPlace).unwrap();
    let overlay = replay_from_fetch_trace(&other, &other_path, TaskKind::PickAndPlace).unwrap();
    let data = data.with_overlay(overlay, "pick_1");
    let out = dir.join("pick.html");
    write_replay_html(&data, &out).unwrap();
    out
}

#[test]
fn replay_page_is_self_contained_and_holds_every_frame() {
    let dir = scratch("replay");
    let out = pick_page(&dir);
    let html = std::fs::read_to_string(&out).unwrap();
    let (trace, path) = mujoco_trace("pick_0.trace.csv");
    let frames = trace.rows.len();
    let data = replay_from_fetch_trace(&trace, &path, TaskKind::PickAndPlace).unwrap();
    assert_eq!(data.frames(), frames);
    // The observed bodies first, then the arm's links (solved from the gripper, left out of overlays).
    let observed: Vec<&str> = data.bodies.iter().filter(|b| !b.arm).map(|b| b.name.as_str()).collect();
    assert_eq!(observed, ["palm", "right finger", "left finger", "block"]);
    assert!(data.bodies[..4].iter().all(|b| !b.arm) && data.bodies[4..].iter().all(|b| b.arm));
    assert!(data.bodies.iter().any(|b| b.name == "shoulder_pan_link"));
    // Nothing is fetched: no external script, stylesheet, image or URL at all.
    for needle in ["http://", "https://", "src=", "<link", "import("] {
        assert!(!html.contains(needle), "the page references '{needle}'");
    }
    assert!(html.contains("<canvas") && html.contains("data-status"));
    assert!(!html.contains("/*REPLAY_DATA*/"), "data placeholder left in");
    // Every frame is embedded: the goal list has one entry per trace row.
    let start = html.find("const D = ").unwrap() + "const D = ".len();
    let end = start + html[start..].find(";\n").unwrap();
    let json: serde_json::Value = serde_json::from_str(&html[start..end]).unwrap();
    assert_eq!(json["goal"].as_array().unwrap().len(), frames);
    assert_eq!(json["bodies"][3]["poses"].as_array().unwrap().len(), frames);
    assert_eq!(json["overlay"].as_array().unwrap().len(), 4);
    assert_eq!(json["overlay_label"], "pick_1");
    // The first block pose is the trace's obs_3..5.
    let p = &json["bodies"][3]["poses"][0][0];
    for (i, col) in ["obs_3", "obs_4", "obs_5"].iter().enumerate() {
        let want = trace.rows[0][trace.column_index(col).unwrap()];
        assert!((p[i].as_f64().unwrap() - want).abs() < 1e-6);
    }
}

#[test]
fn replay_of_reach_and_slide_traces() {
    let (trace, path) = mujoco_trace("free_reach_sine.trace.csv");
    let data = replay_from_fetch_trace(&trace, &path, TaskKind::Reach).unwrap();
    let observed: Vec<&str> = data.bodies.iter().filter(|b| !b.arm).map(|b| b.name.as_str()).collect();
    assert_eq!(observed, ["palm", "right finger", "left finger"], "reach has no block");
    assert!(replay_html(&data).is_ok());
    let err = replay_from_fetch_trace(&trace, &path, TaskKind::Slide).unwrap_err();
    assert!(err.0.contains("free_reach_sine.trace.csv") && err.0.contains("25 observations"), "{err}");
    let (trace, path) = mujoco_trace("slide_0.trace.csv");
    let data = replay_from_fetch_trace(&trace, &path, TaskKind::Slide).unwrap();
    assert_eq!(data.table.1, [0.625, 0.45, 0.2]);
    assert_eq!(data.bodies[3].name, "puck");
}

/// A run folder with a config.json and a progress.csv of these success rates (NaN: an empty cell, as
/// the half-cheetah writes; its return then grows with the epoch).
fn fake_run(dir: &Path, task: &str, seed: u64, success: &[f64]) -> PathBuf {
    let run = dir.join(format!("{task}-{seed}"));
    std::fs::create_dir_all(&run).unwrap();
    let mut config = agent::config::TrainConfig::for_task(task.parse().unwrap());
    config.seed = seed;
    std::fs::write(run.join("config.json"), serde_json::to_string_pretty(&config).unwrap()).unwrap();
    let mut table = Table::new(
        "epoch,env_steps,updates,success_rate,mean_return,critic_loss,actor_loss,mean_q,wall_s"
            .split(',')
            .map(String::from)
            .collect(),
    );
    for (i, s) in success.iter().enumerate() {
        let e = (i + 1) as f64;
        let mean_return = if s.is_nan() { 100.0 * e } else { -50.0 * (1.0 - s) };
        table.rows.push(vec![e, e * 8000.0, e * 6400.0, *s, mean_return, 0.1, 1.0, -3.0, e * 10.0]);
    }
    table.write(&run.join("progress.csv")).unwrap();
    run
}

#[test]
fn plot_draws_runs_mean_and_band() {
    let dir = scratch("plot");
    let a = fake_run(&dir, "reach", 1, &[0.1, 0.5, 0.9, 1.0]);
    let b = fake_run(&dir, "reach", 2, &[0.0, 0.7, 1.0, 1.0]);
    let out = dir.join("curves.svg");
    plot_runs(&[a.clone(), b.clone()], &[], &out).unwrap();
    let svg = std::fs::read_to_string(&out).unwrap();
    assert!(svg.starts_with("<svg") || svg.contains("<svg"), "not an SVG");
    for text in
        ["reach seed 1", "reach seed 2", "reach mean of 2 seeds", "reach min-max (2 seeds)", "epoch", "success rate"]
    {
        assert!(svg.contains(text), "the SVG lacks '{text}'");
    }
    assert!(svg.contains("<polygon"), "no min-max band");
    assert!(svg.matches("<polyline").count() >= 3, "expected two run lines and a mean line");

    // A cheetah-like run (no success rate) plots its return against environment steps.
    let c = fake_run(&dir, "half-cheetah", 3, &[f64::NAN, f64::NAN]);
    let out2 = dir.join("cheetah.svg");
    plot_runs(std::slice::from_ref(&c), &[], &out2).unwrap();
    let svg = std::fs::read_to_string(&out2).unwrap();
    assert!(svg.contains("environment steps") && svg.contains("half-cheetah seed 3"));
    // ... but not together with a goal task.
    let err = plot_runs(&[a.clone(), c.clone()], &[], &dir.join("mixed.svg")).unwrap_err();
    assert!(err.0.contains("separately"), "{err}");

    // TD3's published curves beside it: a dashed mean and a band over their ten seeds.
    let reference = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/data/sfujim-TD3-HalfCheetah-v1.csv");
    let out3 = dir.join("cheetah-td3.svg");
    plot_runs(std::slice::from_ref(&c), std::slice::from_ref(&reference), &out3).unwrap();
    let svg = std::fs::read_to_string(&out3).unwrap();
    for text in ["sfujim-TD3-HalfCheetah-v1 mean of 10 seeds", "sfujim-TD3-HalfCheetah-v1 min-max (10 seeds)"] {
        assert!(svg.contains(text), "the SVG lacks '{text}'");
    }
    assert!(svg.contains("half-cheetah seed 3") && svg.contains("<polygon"));
    // A reference must plot the runs' metric.
    let err = plot_runs(std::slice::from_ref(&a), std::slice::from_ref(&reference), &dir.join("bad.svg")).unwrap_err();
    assert!(err.0.contains("sfujim-TD3-HalfCheetah-v1.csv") && err.0.contains("success rates"), "{err}");
    assert!(!dir.join("bad.svg").exists());
}

#[test]
fn plot_errors_name_the_file() {
    let dir = scratch("plot_errors");
    let missing = dir.join("no-such-run");
    let err = plot_runs(std::slice::from_ref(&missing), &[], &dir.join("x.svg")).unwrap_err();
    assert!(err.0.contains("no-such-run") && err.0.contains("no such run folder"), "{err}");

    let run = fake_run(&dir, "push", 1, &[]);
    let err = plot_runs(std::slice::from_ref(&run), &[], &dir.join("x.svg")).unwrap_err();
    assert!(err.0.contains("progress.csv") && err.0.contains("empty"), "{err}");
    std::fs::remove_file(run.join("progress.csv")).unwrap();
    let err = plot_runs(std::slice::from_ref(&run), &[], &dir.join("x.svg")).unwrap_err();
    assert!(err.0.contains("progress.csv") && err.0.contains("missing"), "{err}");

    let bad = dir.join("bad-reference.csv");
    std::fs::write(&bad, "step,seed_0\n0,1.0\n").unwrap();
    let good = fake_run(&dir, "push", 2, &[0.5]);
    let err = plot_runs(&[good], std::slice::from_ref(&bad), &dir.join("x.svg")).unwrap_err();
    assert!(err.0.contains("bad-reference.csv") && err.0.contains("'env_steps'"), "{err}");

    let err = plot_runs(&[run], &[], &dir.join("x.png")).unwrap_err();
    assert!(err.0.contains("x.png") && err.0.contains(".svg"), "{err}");
    assert!(!dir.join("x.svg").exists(), "a failed plot must not leave a file");
}

/// Renders the pick-and-place page in headless Chromium: no JS error, a non-blank screenshot with
/// the scene's colours. Needs chromium and python3: `cargo test --test viewer -- --ignored`.
#[test]
#[ignore]
fn replay_page_renders_in_headless_chromium() {
    let dir = scratch("browser");
    let html = pick_page(&dir);
    let png = dir.join("pick.png");
    let status = std::process::Command::new("bash")
        .arg(root().join("tools/browser_check/check.sh"))
        .arg(&html)
        .arg(&png)
        .status()
        .expect("cannot run bash");
    assert!(status.success(), "browser check failed; screenshot (if any) at {}", png.display());
}
