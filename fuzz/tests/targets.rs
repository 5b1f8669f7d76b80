//! The bounded fuzz runs of the test command: 10,000 mutated inputs per target (`ICTRL_FUZZ_FILE_INPUTS`
//! changes it). Each input is refused with a named error or accepted and then works; the mutations must
//! reach both sides, or the test measures nothing.

use ictrl_fuzz::targets::checkpoint::CheckpointTarget;
use ictrl_fuzz::targets::reference::ReferenceTarget;
use ictrl_fuzz::targets::robot::RobotTarget;
use ictrl_fuzz::{Summary, Target, run};
use ictrl_robots::DataDir;

fn inputs() -> usize {
    std::env::var("ICTRL_FUZZ_FILE_INPUTS").ok().and_then(|v| v.parse().ok()).unwrap_or(10_000)
}

fn check(target: &mut dyn Target) -> Summary {
    let n = inputs();
    let summary = run(target, n, 2026).unwrap_or_else(|failure| panic!("{failure}"));
    eprintln!("{summary}");
    let refused: usize = summary.refused.values().sum();
    assert_eq!(summary.accepted + refused, n);
    assert!(summary.accepted > n / 100, "too few inputs accepted to test the use of what loads: {summary}");
    assert!(refused > n / 10, "too few inputs refused to test the loaders: {summary}");
    summary
}

fn data() -> DataDir {
    DataDir::resolve(None).expect("data directory")
}

#[test]
fn mutated_robot_configs_and_urdfs_are_refused_by_name_or_simulate() {
    let summary = check(&mut RobotTarget::new(&data()).expect("seeds"));
    for stage in ["config", "urdf"] {
        assert!(summary.refused.get(stage).is_some_and(|&n| n > 0), "nothing refused by the {stage} reader: {summary}");
    }
}

#[test]
fn mutated_cached_references_are_refused_by_name_or_simulate() {
    let summary = check(&mut ReferenceTarget::new(&data()).expect("seeds"));
    assert!(summary.refused.get("cache reader").is_some_and(|&n| n > 0), "{summary}");
}

#[test]
fn mutated_checkpoints_are_refused_by_name_or_act_and_resume() {
    let summary = check(&mut CheckpointTarget::new(&data()).expect("seeds"));
    for stage in ["policy loader", "resume"] {
        assert!(summary.refused.get(stage).is_some_and(|&n| n > 0), "nothing refused by the {stage}: {summary}");
    }
}
