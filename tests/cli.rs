//! The command line's contract: bad input gets one clear line naming the file or flag, a failure exit,
//! and no half-written output. Commands run in-process through `agent::cli::run`, which returns what
//! `main` prints.

use agent::cli::{RunError, run};
use std::fs;
use std::path::PathBuf;

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("agent-cli-{}-{name}", std::process::id()));
    let _ = fs::remove_dir_all(&dir);
    fs::create_dir_all(&dir).unwrap();
    dir
}

fn failure(args: &[&str]) -> String {
    match run(std::iter::once("agent").chain(args.iter().copied())) {
        Err(RunError::Failed(e) | RunError::Setting(e)) => e.to_string(),
        Err(RunError::Usage(e)) => panic!("expected a command failure, got usage error: {e}"),
        Ok(()) => panic!("expected {args:?} to fail"),
    }
}

fn usage_error(args: &[&str]) -> String {
    match run(std::iter::once("agent").chain(args.iter().copied())) {
        Err(RunError::Usage(e)) => e.to_string(),
        other => panic!("expected a usage error, got {other:?}"),
    }
}

#[test]
fn rollout_writes_a_trace_with_one_row_per_step_plus_the_reset() {
    let dir = scratch("rollout-ok");
    let actions = dir.join("A.csv");
    fs::write(&actions, "a0,a1,a2,a3\n1,0,0,1\n0,0,-1,-1\n").unwrap();
    let out = dir.join("T.csv");
    run([
        "agent",
        "rollout",
        "--env",
        "pick-place",
        "--object",
        "1.25,0.7",
        "--goal",
        "1.3,0.8,0.5",
        "--seed",
        "3",
        "--actions",
        actions.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ])
    .unwrap();
    let text = fs::read_to_string(&out).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len(), 4);
    assert!(lines[0].starts_with("t,obs_0,obs_1,"));
    // The simulated arm (the default) adds its joint angles after the existing columns.
    assert!(lines[0].ends_with("obs_24,ag_0,ag_1,ag_2,dg_0,dg_1,dg_2,reward,success,q_0,q_1,q_2,q_3,q_4,q_5,q_6"));
    let reset: Vec<f64> = lines[1].split(',').map(|v| v.parse().unwrap()).collect();
    let as_f32 = |v: &[f64]| v.iter().map(|x| *x as f32).collect::<Vec<_>>();
    assert_eq!(as_f32(&reset[4..6]), vec![1.25, 0.7]);
    assert_eq!(as_f32(&reset[29..32]), vec![1.3, 0.8, 0.5]);
    assert!(lines[1].contains(",0.7,"), "values are written in their shortest exact form: {}", lines[1]);
}

#[test]
fn rollout_rejects_bad_actions_without_writing_output() {
    let dir = scratch("rollout-bad");
    let out = dir.join("T.csv");
    let cases = [
        ("a0,a1,a2,a3\n1,0,0\n", "A.csv:2: expected 4 columns, found 3"),
        ("a0,a1,a2,a3\n1,0,zero,0\n", "A.csv:2: column 'a2': 'zero' is not a number"),
        ("a0,a1,a2,a3\n0,0,0,0\nnan,0,0,0\n", "A.csv:3: column 'a0': 'nan' is not a finite number"),
        ("x,y\n1,2\n", "A.csv:1: header must be 'a0,a1,a2,a3', found 'x,y'"),
    ];
    for (text, expected) in cases {
        let actions = dir.join("A.csv");
        fs::write(&actions, text).unwrap();
        let message = failure(&[
            "rollout",
            "--env",
            "push",
            "--actions",
            actions.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ]);
        assert_eq!(message.replace(&format!("{}/", dir.display()), ""), expected);
        assert!(!out.exists(), "no output after a failure");
    }
    let missing = failure(&["rollout", "--env", "push", "--actions", "/no/such/A.csv", "--out", out.to_str().unwrap()]);
    assert!(missing.starts_with("/no/such/A.csv: cannot read"), "{missing}");
    assert_eq!(fs::read_dir(&dir).unwrap().count(), 1, "only A.csv remains");
}

#[test]
fn rollout_rejects_an_object_off_the_table_and_bad_flags() {
    let dir = scratch("rollout-flags");
    let actions = dir.join("A.csv");
    fs::write(&actions, "a0,a1,a2,a3\n0,0,0,0\n").unwrap();
    let out = dir.join("T.csv");
    let a = actions.to_str().unwrap();
    let o = out.to_str().unwrap();
    let off = failure(&["rollout", "--env", "push", "--object", "3,0.75", "--actions", a, "--out", o]);
    assert!(off.starts_with("object position (3, 0.75) is off the table"), "{off}");
    assert!(!out.exists());
    assert!(
        usage_error(&["rollout", "--env", "walk", "--actions", a, "--out", o])
            .contains("invalid value 'walk' for '--env")
    );
    assert!(
        usage_error(&["rollout", "--env", "push", "--object", "1,x", "--actions", a, "--out", o])
            .contains("--object: 'x' is not a number")
    );
    assert!(
        usage_error(&["rollout", "--env", "push", "--goal", "1,2", "--actions", a, "--out", o])
            .contains("--goal takes 3 comma-separated numbers")
    );
}

#[test]
fn training_flags_and_run_folders_are_checked() {
    assert_eq!(
        usage_error(&["pick-place", "--epochs", "-3"]),
        "error: --epochs must be a whole number of at least 1\n"
    );
    assert_eq!(usage_error(&["pick-place", "--epochs", "0"]), "error: --epochs must be at least 1\n");
    assert!(usage_error(&["fly"]).contains("unrecognized subcommand 'fly'"));
    let dir = scratch("train-flags");
    let out = dir.join("run");
    let bad_tau = failure(&["reach", "--tau", "1.5", "--out", out.to_str().unwrap()]);
    assert_eq!(bad_tau, "--tau must be in (0, 1], got 1.5");
    assert!(!out.exists(), "no run folder for rejected flags");
    let o = out.to_str().unwrap();
    assert_eq!(
        failure(&["pick-place", "--stop-at-success", "1.5", "--out", o]),
        "--stop-at-success must be in (0, 1], got 1.5"
    );
    assert_eq!(
        failure(&["half-cheetah", "--stop-at-success", "0.5", "--out", o]),
        "--stop-at-success applies to the goal tasks (the half-cheetah has no success rate)"
    );
    assert_eq!(
        failure(&["push", "--random-action-prob", "2", "--out", o]),
        "--random-action-prob must be in [0, 1], got 2"
    );
    assert_eq!(
        failure(&["pick-place", "--grasped-starts", "1.5", "--out", o]),
        "--grasped-starts must be in [0, 1], got 1.5"
    );
    assert_eq!(
        failure(&["push", "--grasped-starts", "0.5", "--out", o]),
        "--grasped-starts applies to pick-place only (the gripper is blocked or absent in push)"
    );
    assert!(usage_error(&["push", "--preset", "slow"]).contains("invalid value 'slow' for '--preset"));
    let physics = usage_error(&["push", "--physics", "wheels", "--out", o]);
    assert!(physics.contains("invalid value 'wheels' for '--physics <PHYSICS>': unknown physics model"), "{physics}");
    assert!(!out.exists(), "no run folder for rejected flags");
    let no_run = failure(&["eval", "--run", "/no/such/run"]);
    assert_eq!(no_run, "/no/such/run: no such run folder");
}

#[test]
fn whole_number_flags_name_their_range_in_one_line() {
    // Each refusal is clap's usage error (exit status 2) with one line of its own, negative numbers included.
    let cases: [(&[&str], &str); 12] = [
        (&["eval", "--run", "r", "--episodes", "0"], "--episodes must be at least 1"),
        (&["eval", "--run", "r", "--episodes", "-1"], "--episodes must be a whole number of at least 1"),
        (&["eval", "--run", "r", "--seed", "-1"], "--seed must be a whole number, 0 or more"),
        (&["expert", "--env", "push", "--episodes", "0"], "--episodes must be at least 1"),
        (&["replay", "--run", "r", "--html", "x.html", "--episodes", "1001"], "--episodes must be between 1 and 1000"),
        (&["bench", "env", "--env", "push", "--steps", "0"], "--steps must be at least 1"),
        (&["bench", "updates", "--batch", "0"], "--batch must be between 1 and 65536"),
        (&["bench", "updates", "--threads", "3"], "--threads must be between 1 and 2"),
        (&["bench", "updates", "--obs-dim", "x"], "--obs-dim must be a whole number between 1 and 4096"),
        (&["push", "--cycles", "1.5"], "--cycles must be a whole number of at least 1"),
        (&["push", "--policy-delay", "99999999999"], "--policy-delay must be at most 4294967295"),
        (&["crosscheck", "--substeps", "0"], "--substeps must be between 1 and 200"),
    ];
    for (args, expected) in cases {
        assert_eq!(usage_error(args), format!("error: {expected}\n"), "{args:?}");
    }
    // Negative values of the other numeric settings reach their range checks.
    let dir = scratch("negative-flags");
    let out = dir.join("run");
    let o = out.to_str().unwrap();
    assert_eq!(failure(&["reach", "--tau", "-0.5", "--out", o]), "--tau must be in (0, 1], got -0.5");
    assert_eq!(failure(&["bench", "updates", "--seconds", "-1"]), "--seconds must be positive, got -1");
    assert!(!out.exists(), "no run folder for rejected flags");
}

#[test]
fn a_file_given_for_a_run_folder_names_the_folder_that_holds_it() {
    let dir = scratch("run-file");
    let file = dir.join("config.json");
    fs::write(&file, "{}").unwrap();
    let expected = format!("{}: is a file: give the run folder that holds it ({})", file.display(), dir.display());
    assert_eq!(failure(&["eval", "--run", file.to_str().unwrap()]), expected);
    assert_eq!(failure(&["reach", "--resume", file.to_str().unwrap()]), expected);
    assert_eq!(failure(&["plot", file.to_str().unwrap(), "--out", dir.join("c.svg").to_str().unwrap()]), expected);
}

#[test]
fn eval_rejects_corrupt_run_folders() {
    let dir = scratch("eval-corrupt");
    fs::write(dir.join("config.json"), "{ not json").unwrap();
    let message = failure(&["eval", "--run", dir.to_str().unwrap()]);
    assert!(message.starts_with(&format!("{}/config.json:1: bad config", dir.display())), "{message}");
    let config = agent::config::TrainConfig::for_task(agent::Task::Reach);
    let json = serde_json::to_string(&config).unwrap();
    fs::write(dir.join("config.json"), json.replace(r#""physics":"arm""#, r#""physics":"wheels""#)).unwrap();
    let message = failure(&["eval", "--run", dir.to_str().unwrap()]);
    assert!(message.starts_with(&format!("{}/config.json:1: bad config", dir.display())), "{message}");
    assert!(message.contains("unknown physics model 'wheels' (expected one of: arm, single-body)"), "{message}");
    fs::write(dir.join("config.json"), json).unwrap();
    assert_eq!(
        failure(&["eval", "--run", dir.to_str().unwrap()]),
        format!("{}: has no checkpoint yet (no epoch finished)", dir.display())
    );
    let html = dir.join("replay.html");
    let replay = failure(&["replay", "--run", dir.to_str().unwrap(), "--html", html.to_str().unwrap()]);
    assert_eq!(replay, format!("{}: has no checkpoint yet (no epoch finished)", dir.display()));
    assert!(!html.exists(), "no page for a run without a checkpoint");
    fs::write(dir.join("checkpoint.safetensors"), b"\x08\x00\x00\x00\x00\x00\x00\x00{}garbage").unwrap();
    let message = failure(&["eval", "--run", dir.to_str().unwrap()]);
    assert!(
        message.starts_with(&format!("{}/checkpoint.safetensors: not a valid safetensors file", dir.display())),
        "{message}"
    );
}

#[test]
fn flags_a_task_does_not_use_are_refused_before_any_output() {
    let dir = scratch("task-flags");
    let out = dir.join("run");
    let out = out.to_str().unwrap();
    assert_eq!(
        failure(&["half-cheetah", "--her-k", "8", "--out", out]),
        "--her-k applies to the goal tasks (reach, push, pick-place, slide), not half-cheetah, which trains for \
         --steps with one update per step"
    );
    assert_eq!(
        failure(&["reach", "--steps", "100", "--out", out]),
        "--steps applies to half-cheetah only; reach trains for --epochs of --cycles"
    );
    assert!(!dir.join("run").exists(), "no run folder for a refused command");
}

#[test]
fn replay_names_its_two_sources_as_alternatives() {
    let message = usage_error(&["replay", "--html", "x.html"]);
    assert!(message.contains("<--run <RUN>|--trace <TRACE>>"), "{message}");
    assert!(usage_error(&["replay", "--trace", "t.csv", "--html", "x.html"]).contains("--env <ENV>"));
}

#[test]
fn replay_draws_a_policys_episodes_as_a_gif() {
    let dir = scratch("replay-gif");
    let run_dir = dir.join("reach");
    let args = ["reach", "--epochs", "1", "--cycles", "1", "--episodes-per-cycle", "2", "--eval-episodes", "2"];
    let rest = ["--random-steps", "100", "--envs", "2", "--threads", "1", "--out", run_dir.to_str().unwrap()];
    run(std::iter::once("agent").chain(args.iter().chain(rest.iter()).copied())).unwrap();
    let gif = dir.join("reach.gif");
    let replay = ["replay", "--run", run_dir.to_str().unwrap(), "--gif", gif.to_str().unwrap(), "--size", "40"];
    run(std::iter::once("agent").chain(replay.iter().copied())).unwrap();
    let bytes = fs::read(&gif).unwrap();
    assert_eq!(&bytes[..6], b"GIF89a");
    // The screen descriptor's width and height, little-endian.
    assert_eq!((bytes[6], bytes[8]), (40, 40));
    assert!(usage_error(&["replay", "--run", run_dir.to_str().unwrap()]).contains("<--html <HTML>|--gif <GIF>>"));
    let from_trace = failure(&["replay", "--trace", "t.csv", "--env", "reach", "--gif", gif.to_str().unwrap()]);
    assert!(from_trace.starts_with("--gif draws a policy's episodes: give the run with --run"), "{from_trace}");
    let steps =
        failure(&["replay", "--run", run_dir.to_str().unwrap(), "--gif", gif.to_str().unwrap(), "--steps", "5"]);
    assert_eq!(steps, "--steps applies to half-cheetah runs (a Fetch episode is drawn whole)");
    // A half-cheetah run is drawn too, with --steps frames an episode (and the reset's).
    let cheetah = dir.join("cheetah");
    let train =
        ["half-cheetah", "--steps", "1000", "--eval-every", "1000", "--random-steps", "500", "--eval-episodes", "1"];
    let rest = ["--threads", "1", "--hidden", "8", "--out", cheetah.to_str().unwrap()];
    run(std::iter::once("agent").chain(train.iter().chain(rest.iter()).copied())).unwrap();
    let cheetah_gif = dir.join("cheetah.gif");
    let replay = ["replay", "--run", cheetah.to_str().unwrap(), "--gif", cheetah_gif.to_str().unwrap(), "--size", "32"];
    run(std::iter::once("agent").chain(replay.iter().copied()).chain(["--steps", "4"])).unwrap();
    assert_eq!(&fs::read(&cheetah_gif).unwrap()[..6], b"GIF89a");
    let html = failure(&["replay", "--run", cheetah.to_str().unwrap(), "--html", dir.join("c.html").to_str().unwrap()]);
    assert!(html.ends_with("is a half-cheetah run: --html replays the Fetch tasks; give --gif"), "{html}");
}

#[test]
fn several_seeds_run_one_after_another_each_in_its_own_folder() {
    let dir = scratch("seeds");
    let out = dir.join("runs");
    let args = ["reach", "--seeds", "0,1", "--epochs", "1", "--cycles", "1", "--episodes-per-cycle", "2"];
    let rest = ["--eval-episodes", "2", "--random-steps", "100", "--envs", "2", "--threads", "1"];
    let mut all: Vec<&str> = args.iter().chain(rest.iter()).copied().collect();
    all.extend(["--out", out.to_str().unwrap()]);
    run(std::iter::once("agent").chain(all.iter().copied())).unwrap();
    for seed in [0, 1] {
        let progress = fs::read_to_string(out.join(format!("seed-{seed}/progress.csv"))).unwrap();
        assert_eq!(progress.lines().count(), 2, "a header and one epoch for seed {seed}");
    }
    assert!(usage_error(&["reach", "--seeds", "0,1", "--seed", "2"]).contains("cannot be used with"));
}

#[test]
fn a_run_on_the_single_body_model_takes_its_contacts() {
    // The arm solves its contacts with the weld by default; `--physics single-body` alone takes rapier's.
    let dir = scratch("gripper-contacts");
    let tiny = ["--epochs", "1", "--cycles", "1", "--episodes-per-cycle", "2", "--eval-episodes", "2", "--envs", "2"];
    for (physics, contacts) in [("arm", "with-weld"), ("single-body", "rapier")] {
        let out = dir.join(physics);
        let mut args = vec!["agent", "reach", "--physics", physics, "--threads", "1", "--out", out.to_str().unwrap()];
        args.extend(tiny);
        run(args).unwrap();
        let config: serde_json::Value =
            serde_json::from_str(&fs::read_to_string(out.join("config.json")).unwrap()).unwrap();
        assert_eq!(config["contacts"], contacts, "--physics {physics}");
    }
}

#[test]
fn contacts_with_the_weld_need_the_arm() {
    assert_eq!(
        failure(&["expert", "--env", "push", "--episodes", "1", "--physics", "single-body", "--contacts", "with-weld"]),
        "--contacts with-weld applies to --physics arm"
    );
    let dir = scratch("contacts");
    let out = dir.join("run");
    assert_eq!(
        failure(&["pick-place", "--physics", "single-body", "--contacts", "with-weld", "--out", out.to_str().unwrap()]),
        "--contacts with-weld applies to --physics arm"
    );
    assert!(!out.exists(), "no run folder for rejected flags");
    let message = usage_error(&["crosscheck", "--contacts", "glue"]);
    assert!(message.contains("unknown contact solve 'glue' (expected one of: rapier, with-weld)"), "{message}");
}

#[test]
fn the_best_scoring_epoch_is_kept_beside_the_last() {
    let dir = scratch("best");
    let out = dir.join("run");
    let tiny = ["--epochs", "3", "--cycles", "1", "--episodes-per-cycle", "4", "--envs", "4", "--eval-episodes", "10"];
    let mut args = vec!["agent", "reach", "--seed", "3", "--random-steps", "200", "--threads", "1"];
    args.extend(["--out", out.to_str().unwrap()]);
    args.extend(tiny);
    run(args).unwrap();
    // The latest of the highest success rates in progress.csv, as openai/baselines' HER keeps its best policy.
    let progress = fs::read_to_string(out.join("progress.csv")).unwrap();
    let success: Vec<f64> = progress.lines().skip(1).map(|l| l.split(',').nth(3).unwrap().parse().unwrap()).collect();
    let top = success.iter().cloned().fold(f64::MIN, f64::max);
    let best_epoch = success.iter().rposition(|&s| s == top).unwrap() + 1;
    assert!(best_epoch < success.len(), "this seed's best epoch is not its last: {success:?}");
    let recorded = |file: &str| agent::io::checkpoint::read_best(&out.join(file)).unwrap().unwrap();
    let best = recorded("best.safetensors");
    assert_eq!((best.epoch, best.score), (best_epoch, top));
    // The last checkpoint names the best epoch too, so that a resumed run goes on comparing against it.
    assert_eq!(recorded("checkpoint.safetensors"), best);
    let tail = |file: &str| fs::read(out.join(file)).map(|b| b[b.len() - 4096..].to_vec()).unwrap();
    assert!(tail("best.safetensors") != tail("checkpoint.safetensors"), "the best epoch's tensors are its own");

    run(["agent", "eval", "--run", out.to_str().unwrap(), "--checkpoint", "best", "--episodes", "2"]).unwrap();
    fs::remove_file(out.join("best.safetensors")).unwrap();
    assert_eq!(
        failure(&["eval", "--run", out.to_str().unwrap(), "--checkpoint", "best"]),
        format!(
            "{}: has no best.safetensors (runs trained before it existed have only checkpoint.safetensors)",
            out.display()
        )
    );
    let message = usage_error(&["eval", "--run", out.to_str().unwrap(), "--checkpoint", "first"]);
    assert!(message.contains("invalid value 'first' for '--checkpoint <CHECKPOINT>'"), "{message}");
}

#[test]
fn an_exported_policy_acts_as_its_run_from_a_fraction_of_the_checkpoint() {
    use agent::io::checkpoint::Checkpoint;
    let dir = scratch("export");
    let (reach, cheetah) = (dir.join("reach"), dir.join("cheetah"));
    let path = |p: &PathBuf| p.to_str().unwrap().to_string();
    let tiny = ["--epochs", "1", "--cycles", "1", "--episodes-per-cycle", "4", "--envs", "4", "--eval-episodes", "4"];
    let mut args = vec!["agent", "reach", "--seed", "3", "--random-steps", "200", "--threads", "1"];
    let reach_out = path(&reach);
    args.extend(["--out", &reach_out]);
    args.extend(tiny);
    run(args).unwrap();
    let cheetah_out = path(&cheetah);
    run([
        "agent",
        "half-cheetah",
        "--steps",
        "1500",
        "--eval-every",
        "1500",
        "--random-steps",
        "500",
        "--batch-size",
        "32",
        "--hidden",
        "32,32",
        "--eval-episodes",
        "1",
        "--threads",
        "1",
        "--out",
        &cheetah_out,
    ])
    .unwrap();
    let actor = |td3: &agent::learn::td3::Td3| -> Vec<(String, Vec<f32>)> {
        let named = td3.named_parameters().into_iter().filter(|(name, _, _)| name.starts_with("actor."));
        named.map(|(name, _, values)| (name, values.to_vec())).collect()
    };
    for (run_dir, exported) in [(&reach, dir.join("reach-policy")), (&cheetah, dir.join("cheetah-policy"))] {
        run(["agent", "export", "--run", &path(run_dir), "--out", &path(&exported)]).unwrap();
        assert_eq!(fs::read(run_dir.join("config.json")).unwrap(), fs::read(exported.join("config.json")).unwrap());
        let size = |file: PathBuf| fs::metadata(file).unwrap().len();
        let (whole, policy) = (size(run_dir.join("checkpoint.safetensors")), size(exported.join("policy.safetensors")));
        assert!(policy * 5 < whole, "policy {policy} bytes, checkpoint {whole}");
        run(["agent", "eval", "--run", &path(&exported), "--episodes", "2"]).unwrap();
        assert_eq!(
            failure(&["export", "--run", &path(run_dir), "--out", &path(&exported)]),
            format!("{}: already holds config.json", exported.display())
        );
        assert_eq!(
            failure(&["eval", "--run", &path(&exported), "--checkpoint", "best"]),
            format!("{}: holds an exported policy (policy.safetensors) and no best.safetensors", exported.display())
        );
    }
    let (trained, _) = agent::GoalAgent::from_run_dir(&reach, Checkpoint::Last).unwrap();
    let (exported, _) = agent::GoalAgent::from_run_dir(&dir.join("reach-policy"), Checkpoint::Last).unwrap();
    assert_eq!(actor(&trained.td3), actor(&exported.td3));
    assert_eq!(
        (trained.obs_norm.mean(), trained.goal_norm.std()),
        (exported.obs_norm.mean(), exported.goal_norm.std())
    );
    let trained = agent::train::flat::policy_from_run_dir(&cheetah, Checkpoint::Last).unwrap();
    let exported = agent::train::flat::policy_from_run_dir(&dir.join("cheetah-policy"), Checkpoint::Last).unwrap();
    assert_eq!(actor(&trained), actor(&exported));
}
