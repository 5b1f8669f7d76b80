//! Every shipped robot loads from its real URDF with the paper's DoF, and bad input fails clearly.

use std::path::Path;

use ictrl_robots::{DataDir, Robot, RobotConfig, RobotError, robot_names};

fn data() -> DataDir {
    DataDir::resolve(None).expect("data directory (set ICTRL_DATA or put shared/ beside the checkout)")
}

#[test]
fn every_robot_loads_with_paper_dof_and_urdf_mass() {
    let data = data();
    let expected_dof = [("bruce", 16), ("h1", 19), ("g1", 21), ("atlas", 23), ("jvrc1", 23)];
    assert_eq!(robot_names(), expected_dof.iter().map(|(n, _)| *n).collect::<Vec<_>>());
    for (name, dof) in expected_dof {
        let robot = Robot::load(&data, name).expect(name);
        assert_eq!(robot.dof(), dof, "{name} dof");
        let urdf = urdf_rs::read_file(data.robots_dir().join(&robot.config.urdf)).expect("urdf");
        let urdf_mass: f64 = urdf.links.iter().map(|l| l.inertial.mass.value).sum();
        assert!((robot.model.total_mass_kg() - urdf_mass).abs() < 1e-9, "{name} mass");
        assert_eq!(robot.model.links.len(), urdf.links.len(), "{name} keeps every link");
        for (i, link) in robot.model.links.iter().enumerate() {
            if let Some(p) = link.parent {
                assert!(p < i, "{name}: parent of {} comes after it", link.name);
            }
        }
        for j in &robot.model.joints {
            assert!(j.lower_rad < j.upper_rad && j.effort_nm > 0.0, "{name}/{}", j.name);
        }
        for g in &robot.gains {
            assert!(g.kp.is_finite() && g.kp > 0.0 && g.kd.is_finite() && g.kd > 0.0, "{name} gains {g:?}");
        }
        let h = robot.height_m();
        assert!((h - robot.config.paper.height_m).abs() < 0.4, "{name} height {h}");
    }
}

#[test]
fn unknown_robot_is_named_with_the_known_ones() {
    let err = Robot::load(&data(), "r2d2").expect_err("unknown robot");
    let msg = err.to_string();
    assert!(matches!(err, RobotError::UnknownRobot { .. }));
    assert!(msg.contains("r2d2") && msg.contains("bruce") && msg.contains("jvrc1"), "{msg}");
}

/// Copies one robot's URDF into a temporary data dir, edited by `edit`, and loads it.
fn load_edited(robot: &str, edit: impl Fn(&str) -> String) -> Result<Robot, RobotError> {
    let data = data();
    let tmp = std::env::temp_dir().join(format!("ictrl-robot-test-{}-{robot}-{}", std::process::id(), rand_suffix()));
    let dir = tmp.join("robots").join(robot);
    std::fs::create_dir_all(&dir).expect("tmp");
    std::fs::create_dir_all(tmp.join("motions")).expect("tmp");
    std::fs::write(tmp.join("motions/manifest.json"), "[]").expect("tmp");
    let config = RobotConfig::builtin(robot).expect("config");
    let src = data.robots_dir().join(&config.urdf);
    let text = std::fs::read_to_string(&src).expect("urdf");
    std::fs::write(tmp.join("robots").join(&config.urdf), edit(&text)).expect("write");
    let meshes = src.parent().expect("dir").join("meshes");
    symlink_dir(&meshes, &dir.join("meshes"));
    let tmp_data = DataDir::open(&tmp).expect("tmp data");
    let out = Robot::from_config(&tmp_data, config);
    std::fs::remove_dir_all(&tmp).ok();
    out
}

fn rand_suffix() -> u64 {
    use std::sync::atomic::{AtomicU64, Ordering};
    static N: AtomicU64 = AtomicU64::new(0);
    N.fetch_add(1, Ordering::Relaxed)
}

fn symlink_dir(src: &Path, dst: &Path) {
    #[cfg(unix)]
    std::os::unix::fs::symlink(src, dst).expect("symlink");
}

#[test]
fn malformed_urdf_names_the_file() {
    let err = load_edited("h1", |t| t[..t.len() / 2].to_string()).expect_err("truncated URDF");
    let msg = err.to_string();
    assert!(msg.contains("h1.urdf") && msg.contains("not a valid URDF"), "{msg}");
}

#[test]
fn missing_mesh_names_the_mesh_and_link() {
    let err = load_edited("bruce", |t| t.replace("meshes/knee_pitch_link_l.STL", "meshes/no_such_knee.STL"))
        .expect_err("missing mesh");
    let msg = err.to_string();
    assert!(msg.contains("no_such_knee.STL") && msg.contains("knee_pitch_link_l"), "{msg}");
}

#[test]
fn joint_missing_from_urdf_is_named() {
    let err = load_edited("g1", |t| t.replace("\"left_knee_joint\"", "\"left_knee_renamed\"")).expect_err("renamed");
    let msg = err.to_string();
    assert!(msg.contains("left_knee"), "{msg}");
}

#[test]
fn missing_data_dir_says_what_was_looked_for() {
    let err = DataDir::resolve(Some(Path::new("/nonexistent/ictrl-data"))).expect_err("missing");
    let msg = err.to_string();
    assert!(msg.contains("/nonexistent/ictrl-data") && msg.contains("not a directory"), "{msg}");
    let empty = std::env::temp_dir().join(format!("ictrl-empty-data-{}", std::process::id()));
    std::fs::create_dir_all(&empty).expect("tmp");
    let msg = DataDir::resolve(Some(&empty)).expect_err("empty").to_string();
    assert!(msg.contains("robots/") && msg.contains("motions/manifest.json"), "{msg}");
    std::fs::remove_dir_all(&empty).ok();
}

#[test]
fn solver_settings_out_of_range_are_named() {
    let text = |edit: &str| format!("{edit}\n{}", include_str!("../config/bruce.toml"));
    for (edit, name) in [("solver_iterations = 0", "solver_iterations"), ("pgs_iterations = 65", "pgs_iterations")] {
        let err = RobotConfig::from_toml("bruce", &text(edit)).expect_err(edit);
        let msg = err.to_string();
        assert!(msg.contains(name) && msg.contains("between 1 and 64"), "{msg}");
    }
    let ok = RobotConfig::from_toml("bruce", &text("pgs_iterations = 8")).expect("valid");
    assert_eq!((ok.solver().solver_iterations, ok.solver().pgs_iterations), (1, 8));
}
