//! The `ictrl` command line on real robots, clips and the shipped checkpoint: physics solver settings and the
//! options that are refused with a message.

use std::path::PathBuf;
use std::process::{Command, Output};

fn ictrl(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_ictrl")).args(args).output().expect("run ictrl")
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn shipped(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../checkpoints").join(name)
}

fn json(o: &Output) -> serde_json::Value {
    assert!(o.status.success(), "ictrl failed: {}", stderr(o));
    serde_json::from_str(&stdout(o)).unwrap_or_else(|e| panic!("not JSON ({e}): {}", stdout(o)))
}

/// The shipped policy was trained with 4 substeps of 1 Gauss-Seidel iteration (its `policy/config.json` says
/// so) and walks its clip in that physics, while BRUCE's own settings are 1 substep of 4 iterations: an
/// evaluation must run the policy in the physics it was trained in, and a baseline can be asked for the same.
#[test]
fn the_shipped_policy_walks_its_clip_in_the_physics_it_was_trained_in() {
    let ckpt = shipped("bruce-walk");
    let policy: serde_json::Value =
        serde_json::from_slice(&std::fs::read(ckpt.join("policy/config.json")).expect("policy config")).expect("json");
    assert_eq!(policy["solver"], serde_json::json!({"solver_iterations": 4, "pgs_iterations": 1}));
    let ckpt = ckpt.to_str().expect("path");
    let eval = |extra: &[&str]| {
        let mut args = vec!["eval", "--robot", "bruce", "--motions", "cmu_07_01", "--json"];
        args.extend_from_slice(extra);
        json(&ictrl(&args))["levels"][0]["mean"].clone()
    };
    let own = eval(&["--checkpoint", ckpt]);
    assert_eq!(own["success_rate"], 1.0, "{own}");
    // δ not given is the policy's own; given groups replace it.
    let report = json(&ictrl(&["eval", "--robot", "bruce", "--motions", "cmu_07_01", "--json", "--checkpoint", ckpt, "--delta-legs", "20"]));
    assert_eq!(report["options"]["env"]["delta"], serde_json::json!({"legs_deg": 20.0, "torso_deg": 30.0, "arms_deg": 10.0}));
    // Settings given on the command line replace the policy's: other physics, another episode.
    let forced = eval(&["--checkpoint", ckpt, "--solver-iterations", "1", "--pgs-iterations", "4"]);
    assert_ne!(forced["root_pos_dist_m"], own["root_pos_dist_m"], "{forced} vs {own}");
    // The zero baseline in the policy's physics falls well before the end.
    let zero = eval(&["--baseline", "zero", "--solver-iterations", "4", "--pgs-iterations", "1"]);
    assert_eq!(zero["success_rate"], 0.0, "{zero}");
    assert!(zero["frames_mean"].as_f64() < own["frames_mean"].as_f64(), "{zero} vs {own}");
}

/// The shipped δ = ∞ policy plays unbounded unless told otherwise, and its episode differs when squashed into
/// the paper's bounds.
#[test]
fn the_unbounded_policy_is_evaluated_unbounded() {
    let ckpt = shipped("bruce-walk-ablation-unbounded");
    let ckpt = ckpt.to_str().expect("path");
    let eval = |extra: &[&str]| {
        let mut args = vec!["eval", "--robot", "bruce", "--motions", "cmu_07_01", "--json", "--checkpoint", ckpt];
        args.extend_from_slice(extra);
        json(&ictrl(&args))
    };
    let own = eval(&[]);
    assert_eq!(own["options"]["env"]["delta"], serde_json::json!({"legs_deg": null, "torso_deg": null, "arms_deg": null}));
    let bounded = eval(&["--delta-legs", "30", "--delta-torso", "30", "--delta-arms", "10"]);
    assert_ne!(own["levels"][0]["mean"]["root_pos_dist_m"], bounded["levels"][0]["mean"]["root_pos_dist_m"]);
}

#[test]
fn solver_settings_change_what_stand_measures() {
    let stand = |pgs: &str| json(&ictrl(&["stand", "--robot", "bruce", "--seconds", "1", "--pgs-iterations", pgs, "--json"]));
    let (four, one) = (stand("4"), stand("1"));
    assert_eq!(four["fell"], false, "{four}");
    assert_ne!(four["max_abs_joint_err_rad"], one["max_abs_joint_err_rad"], "the setting reaches the physics");
    // The prediction distance too. Speculative contacts that never push leave a stance as it is (1.5 and 2 cm
    // stand alike), but with none at all the feet meet the ground later as BRUCE is set down.
    let at = |m: &str| json(&ictrl(&["stand", "--robot", "bruce", "--seconds", "1", "--prediction-distance-m", m, "--json"]));
    assert_ne!(at("0")["max_abs_joint_err_rad"], at("0.02")["max_abs_joint_err_rad"], "the distance reaches the physics");
}

#[test]
fn bad_solver_and_training_options_are_refused_with_a_message() {
    let kl_dir = std::env::temp_dir().join(format!("ictrl-cli-kl-{}", std::process::id())).display().to_string();
    let cases: [(&[&str], &str); 14] = [
        (&["stand", "--robot", "bruce", "--pgs-iterations", "0"], "--pgs-iterations must be between 1 and 64, got 0"),
        (&["bench", "policy", "--checkpoint", "bruce-walk", "--batch", "0"], "--batch must be at least 1"),
        (&["bench", "sim", "--robot", "bruce", "--prediction-distance-m", "NaN"], "--prediction-distance-m must be between 0 and 0.1 (m), got NaN"),
        (&["stand", "--robot", "bruce", "--dynamics", "semi"], "unknown dynamics 'semi' (one of rapier, crb, crb_explicit, fast, implicit_pd)"),
        (&["bench", "sim", "--robot", "bruce", "--steps", "0"], "--steps must be at least 1"),
        (&["stand", "--robot", "bruce", "--solver-iterations", "65"], "--solver-iterations must be between 1 and 64"),
        (&["bench", "env", "--robot", "bruce", "--solver-iterations", "0"], "--solver-iterations"),
        (
            &["eval", "--baseline", "zero", "--robot", "bruce", "--motions", "cmu_07_01", "--pgs-iterations", "0"],
            "--pgs-iterations",
        ),
        (
            &["train", "--robot", "bruce", "--motions", "cmu_07_01", "--steps", "64", "--out", &kl_dir, "--desired-kl", "nan"],
            "desired_kl must be a positive number, or 0 for a constant learning rate, got NaN",
        ),
        (
            &["train", "--robot", "bruce", "--motions", "cmu_07_01", "--steps", "64", "--out", &kl_dir, "--ref-noise-deg", "100"],
            "noise must be between 0 and 90 degrees",
        ),
        (
            &["train", "--robot", "bruce", "--motions", "cmu_07_01", "--steps", "64", "--out", &kl_dir, "--method", "gail"],
            "unknown method 'gail': ictrl, deepmimic or amp",
        ),
        (
            &["train", "--robot", "bruce", "--motions", "cmu_07_01", "--steps", "64", "--out", &kl_dir, "--init-log-std", "-11"],
            "init_log_std must be in [-10, 2], got -11",
        ),
        (
            &["train", "--robot", "bruce", "--motions", "cmu_07_01", "--steps", "64", "--out", &kl_dir, "--hidden-layers", "0"],
            "hidden_layers must be between 1 and 16, got 0",
        ),
        (
            &["train", "--robot", "bruce", "--motions", "cmu_07_01", "--steps", "64", "--out", &kl_dir, "--env-group", "300"],
            "env_group must be at most 256 (0: all environments at once), got 300",
        ),
    ];
    for (args, expected) in cases {
        let o = ictrl(args);
        assert!(!o.status.success(), "{args:?} succeeded");
        assert!(stderr(&o).contains(expected), "{args:?}: {}", stderr(&o));
    }
    assert!(!std::path::Path::new(&kl_dir).join("latest.json").exists(), "a refused run writes no checkpoint");
}

/// `bench policy --batch N` times calls of N observations (the batch sizes a rollout could use).
#[test]
fn the_policy_benchmark_times_the_batch_it_is_given() {
    let walk = shipped("bruce-walk").display().to_string();
    let o = ictrl(&["bench", "policy", "--checkpoint", &walk, "--batch", "8", "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let r = json(&o);
    assert_eq!(r["batch"], 8, "{r}");
    let (per_call_us, obs_per_s) = (r["batch_median_us"].as_f64().unwrap(), r["batch_obs_per_s"].as_f64().unwrap());
    assert!(per_call_us > 0.0 && (obs_per_s * per_call_us / 1e6 - 8.0).abs() < 1e-6, "{r}");
}

/// `bench sim --steps N` does exactly N steps per world (what instruction counts compare between builds).
#[test]
fn a_fixed_step_physics_benchmark_takes_exactly_its_steps() {
    let o = ictrl(&["bench", "sim", "--robot", "bruce", "--envs", "2", "--steps", "75", "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let report = json(&o);
    assert_eq!(report["steps"], 150, "{report}");
    assert!(report["sim_steps_per_s"].as_f64().is_some_and(|r| r > 0.0), "{report}");
}

/// The paper's setting for its comparison of methods, from the command line: an AMP run with a critic that
/// sees what the actor sees, recorded in the run's config.
#[test]
fn an_amp_run_without_a_privileged_critic_records_both() {
    let dir = std::env::temp_dir().join(format!("ictrl-cli-amp-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let out = dir.to_str().expect("utf-8");
    let o = ictrl(&[
        "train", "--robot", "bruce", "--motions", "cmu_07_01", "--steps", "64", "--envs", "2", "--num-steps", "32",
        "--method", "amp", "--no-privileged-critic", "--no-dr", "--out", out,
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let latest: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("latest.json")).expect("latest")).expect("json");
    let ckpt = dir.join(latest["checkpoint"].as_str().expect("name"));
    let config: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(ckpt.join("config.json")).expect("config")).expect("json");
    assert_eq!((config["env"]["privileged_critic"].as_bool(), config["env"]["action"].as_str()), (Some(false), Some("targets")));
    assert!(config["amp"]["hidden"].is_array(), "{config}");
    let policy: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(ckpt.join("policy/config.json")).expect("policy")).expect("json");
    assert_eq!(policy["method"], "amp");
    let _ = std::fs::remove_dir_all(&dir);
}

/// `--exclude` takes clips out of a selection (a held-out split), and an evaluation over several categories
/// prints a row per category and one for all.
#[test]
fn motions_can_be_held_out_and_evaluations_are_summarised_per_category() {
    let report = json(&ictrl(&["eval", "--baseline", "zero", "--robot", "bruce", "--category", "run", "--exclude", "cmu_09_05,cmu_02_03", "--json"]));
    let motions: Vec<&str> =
        report["levels"][0]["motions"].as_array().expect("motions").iter().filter_map(|m| m["motion"].as_str()).collect();
    assert_eq!(motions.len(), 8, "{motions:?}");
    assert!(!motions.contains(&"cmu_09_05") && !motions.contains(&"cmu_02_03"), "{motions:?}");
    let o = ictrl(&["eval", "--baseline", "zero", "--robot", "bruce", "--motions", "cmu_07_01,cmu_09_01,cmu_08_01"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = stdout(&o);
    let row = |label: &str| text.lines().find(|l| l.split_whitespace().nth(3) == Some(label)).map(str::to_string);
    assert!(row("walk").is_some_and(|l| l.contains("(2 rollouts)")), "{text}");
    assert!(row("run").is_some_and(|l| l.contains("(1 rollouts)")), "{text}");
    assert!(row("all").is_some_and(|l| l.contains("(3 rollouts)")), "{text}");
    for (exclude, expected) in [("nope", "unknown motion 'nope'"), ("cmu_07_01", "leaves no motions")] {
        let o = ictrl(&["eval", "--baseline", "zero", "--robot", "bruce", "--motions", "cmu_07_01", "--exclude", exclude]);
        assert!(!o.status.success() && stderr(&o).contains(expected), "{exclude}: {}", stderr(&o));
    }
}

/// A run parked with `scripts/park-run` (its latest checkpoint and metrics, nothing else) resumes exactly as the
/// run itself does: the same metrics and the same weights, to the bit. A folder that is not a run is refused.
#[test]
fn a_parked_run_resumes_exactly_as_the_run_itself() {
    let dir = std::env::temp_dir().join(format!("ictrl-cli-park-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let (run, parked) = (dir.join("run"), dir.join("parked"));
    let train = |out: &std::path::Path, steps: &str, resume: bool| {
        let mut args = vec![
            "train", "--robot", "bruce", "--motions", "cmu_07_01,cmu_09_01", "--envs", "2", "--num-steps", "32",
            "--steps", steps, "--seed", "3", "--aps-redraw", "true", "--out", out.to_str().expect("utf-8"),
        ];
        if resume {
            args.push("--resume");
        }
        let o = ictrl(&args);
        assert!(o.status.success(), "{}", stderr(&o));
    };
    train(&run, "128", false);
    let script = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../scripts/park-run");
    let park = |from: &std::path::Path, to: &std::path::Path| Command::new(&script).arg(from).arg(to).output().expect("park-run");
    let o = park(&run, &parked);
    assert!(o.status.success(), "{}", stderr(&o));
    let names = |d: &std::path::Path| {
        let mut n: Vec<String> =
            std::fs::read_dir(d).expect("dir").flatten().map(|e| e.file_name().to_string_lossy().into_owned()).collect();
        n.sort();
        n
    };
    assert_eq!(names(&parked), vec!["ckpt-00000002", "latest.json", "metrics.jsonl"]);
    train(&run, "192", true);
    train(&parked, "192", true);

    // Every metric of the resumed iteration but the clocks, and the weights after it.
    let third = |d: &std::path::Path| {
        let text = std::fs::read_to_string(d.join("metrics.jsonl")).expect("metrics");
        let mut line: serde_json::Map<String, serde_json::Value> =
            serde_json::from_str(text.lines().nth(2).expect("three lines")).expect("json");
        line.retain(|k, _| !(k.starts_with("perf/") || k == "time_s" || k == "charts/SPS"));
        line
    };
    let (a, b) = (third(&run), third(&parked));
    assert_eq!(a["iteration"], 3);
    assert_eq!(a, b, "the parked run's third iteration");
    let weights = |d: &std::path::Path| std::fs::read(d.join("ckpt-00000003/agent.bpk")).expect("agent.bpk");
    assert!(weights(&run) == weights(&parked), "the same actor and critic after the resumed iteration");

    let o = park(&dir, &dir.join("elsewhere"));
    assert!(!o.status.success() && stderr(&o).contains("latest.json not found"), "{}", stderr(&o));
    let before = names(&parked);
    std::fs::remove_file(run.join("ckpt-00000003/optimizer.bpk")).expect("remove");
    let o = park(&run, &parked);
    assert!(!o.status.success() && stderr(&o).contains("optimizer.bpk not found"), "{}", stderr(&o));
    assert_eq!(names(&parked), before, "the earlier park is kept");
    let _ = std::fs::remove_dir_all(&dir);
}

/// `--reward` on a resume starts a stage: the weight is the call's from the resumed iteration on, in the
/// run's config and its logged reward, and the run's other weights stay. A bad one is refused, the run left as
/// it was.
#[test]
fn a_reward_weight_given_on_resume_changes_the_run_from_there_on() {
    let dir = std::env::temp_dir().join(format!("ictrl-cli-reward-stage-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let out = dir.to_str().expect("utf-8");
    let train = |steps: &str, extra: &[&str]| {
        let mut args = vec![
            "train", "--robot", "bruce", "--motions", "cmu_07_01", "--envs", "2", "--num-steps", "32", "--steps", steps,
            "--reward", "joint=2", "--out", out,
        ];
        args.extend_from_slice(extra);
        ictrl(&args)
    };
    let o = train("64", &[]);
    assert!(o.status.success(), "{}", stderr(&o));
    let o = train("128", &["--resume", "--reward", "root_follow=0.5"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let read = |p: PathBuf| -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))).expect("json")
    };
    let config = |ckpt: &str| read(dir.join(ckpt).join("config.json"))["env"]["rewards"].clone();
    assert!(config("ckpt-00000001").get("root_follow").is_none(), "{}", config("ckpt-00000001"));
    let stage = config("ckpt-00000002");
    assert_eq!(stage["root_follow"]["weight"], 0.5, "{stage}");
    assert_eq!(stage["joint"]["weight"], 2.0, "the run's other weights stay: {stage}");
    let metrics = std::fs::read_to_string(dir.join("metrics.jsonl")).expect("metrics");
    let lines: Vec<serde_json::Value> = metrics.lines().map(|l| serde_json::from_str(l).expect("json")).collect();
    assert!(lines[0].get("reward/root_follow").is_none(), "{}", lines[0]);
    assert!(lines[1]["reward/root_follow"].as_f64().is_some_and(|r| r > 0.0), "{}", lines[1]);

    let before = std::fs::read_to_string(dir.join("latest.json")).expect("latest");
    let o = train("192", &["--resume", "--reward", "root_follow=-1"]);
    assert!(!o.status.success() && stderr(&o).contains("root_follow=-1 must be finite and non-negative"), "{}", stderr(&o));
    assert_eq!(std::fs::read_to_string(dir.join("latest.json")).expect("latest"), before, "the run is left as it was");
    let _ = std::fs::remove_dir_all(&dir);
}
