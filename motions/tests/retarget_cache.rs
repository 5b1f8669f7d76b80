//! The reference cache: a miss builds and stores, a hit returns identical data, a stale or corrupt entry is
//! rebuilt and never trusted.

mod common;

use ictrl_motions::MotionLibrary;
use ictrl_motions::retarget::{
    CacheOutcome, KinematicConfig, KinematicRetargeter, cache_path, load_or_retarget,
    load_or_retarget_traced,
};
use ictrl_robots::{DataDir, Robot};
use std::path::PathBuf;

/// A fresh, empty directory under the system temp dir (removed on drop).
struct TempDir(PathBuf);

impl TempDir {
    fn new(name: &str) -> Self {
        let dir = std::env::temp_dir().join(format!(
            "ictrl-retarget-cache-{name}-{}",
            std::process::id()
        ));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).expect("temp dir");
        Self(dir)
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

fn bruce() -> Robot {
    Robot::load(&DataDir::resolve(None).expect("data"), "bruce").expect("bruce")
}

/// A short clip keeps these tests fast.
const CLIP: &str = "cmu_09_03";

#[test]
fn miss_then_hit_returns_identical_data() {
    let dir = TempDir::new("hit");
    let (library, robot, retargeter) = (common::library(), bruce(), KinematicRetargeter::default());
    let first = load_or_retarget_traced(&dir.0, &robot, &library, CLIP, &retargeter).expect("miss");
    assert_eq!(first.outcome, CacheOutcome::Missing);
    assert_eq!(first.path, cache_path(&dir.0, &robot, CLIP, &retargeter));
    assert!(first.path.is_file());
    assert_eq!(first.reference.motion_id, CLIP);
    let second = load_or_retarget_traced(&dir.0, &robot, &library, CLIP, &retargeter).expect("hit");
    assert_eq!(second.outcome, CacheOutcome::Hit);
    assert_eq!(second.reference, first.reference);
    assert_eq!(second.report, first.report);
    let (reference, report) =
        load_or_retarget(&dir.0, &robot, &library, CLIP, &retargeter).expect("hit");
    assert_eq!((reference, report), (first.reference, first.report));
}

#[test]
fn corrupt_entries_are_rebuilt() {
    let dir = TempDir::new("corrupt");
    let (library, robot, retargeter) = (common::library(), bruce(), KinematicRetargeter::default());
    let good = load_or_retarget_traced(&dir.0, &robot, &library, CLIP, &retargeter).expect("build");
    let text = std::fs::read_to_string(&good.path).expect("read");
    let header_end = text.find('\n').expect("header line");

    // One digit of the payload changed: the checksum no longer matches.
    let digit = header_end
        + text[header_end..]
            .find(|c: char| c.is_ascii_digit() && c != '9')
            .expect("a digit");
    let mut flipped = text.clone().into_bytes();
    flipped[digit] += 1;
    // A truncated file, garbage, an empty file, and a valid checksum over a payload that does not fit BRUCE.
    let truncated = text[..text.len() / 2].to_string();
    let reference_json = &text[header_end + 1..];
    let foreign = reference_json.replacen("\"robot\":\"bruce\"", "\"robot\":\"g1\"", 1);
    let header: serde_json::Value = serde_json::from_str(&text[..header_end]).expect("header");
    let mut foreign_header = header.clone();
    foreign_header["payload_sha256"] = serde_json::Value::String(sha256_hex(foreign.as_bytes()));
    let foreign_file = format!("{}\n{foreign}", foreign_header);
    for (what, bytes) in [
        ("flipped digit", flipped),
        ("truncated", truncated.into_bytes()),
        ("garbage", b"not a cache file".to_vec()),
        ("empty", Vec::new()),
        ("foreign robot", foreign_file.into_bytes()),
    ] {
        std::fs::write(&good.path, &bytes).expect("write");
        let rebuilt =
            load_or_retarget_traced(&dir.0, &robot, &library, CLIP, &retargeter).expect("rebuild");
        assert!(
            matches!(rebuilt.outcome, CacheOutcome::Corrupt(_)),
            "{what}: {:?}",
            rebuilt.outcome
        );
        assert_eq!(rebuilt.reference, good.reference, "{what}");
        // The file is rewritten (its report's timing differs from the first build's, its key does not).
        let new_text = std::fs::read_to_string(&good.path).expect("read");
        let new_header: serde_json::Value =
            serde_json::from_str(new_text.split('\n').next().expect("header")).expect("header");
        assert_eq!(new_header["key"], header["key"], "{what}");
        let hit =
            load_or_retarget_traced(&dir.0, &robot, &library, CLIP, &retargeter).expect("hit");
        assert_eq!(hit.outcome, CacheOutcome::Hit, "{what}");
        assert_eq!(hit.reference, good.reference, "{what}");
    }
}

#[test]
fn changed_inputs_make_entries_stale() {
    let dir = TempDir::new("stale");
    let (library, robot) = (common::library(), bruce());
    let default = KinematicRetargeter::default();
    let built = load_or_retarget_traced(&dir.0, &robot, &library, CLIP, &default).expect("build");

    // Other retargeter settings: same file, different key.
    let other = KinematicRetargeter::new(KinematicConfig {
        smoothness_weight: 0.2,
        ..KinematicConfig::default()
    });
    assert_eq!(cache_path(&dir.0, &robot, CLIP, &other), built.path);
    let rebuilt = load_or_retarget_traced(&dir.0, &robot, &library, CLIP, &other).expect("rebuild");
    assert_eq!(rebuilt.outcome, CacheOutcome::Stale);
    assert_ne!(rebuilt.reference, built.reference);

    // A changed robot config.
    let mut config = robot.config.clone();
    config.scale *= 1.01;
    let scaled = Robot::from_config(&DataDir::resolve(None).expect("data"), config).expect("robot");
    let rebuilt =
        load_or_retarget_traced(&dir.0, &scaled, &library, CLIP, &other).expect("rebuild");
    assert_eq!(rebuilt.outcome, CacheOutcome::Stale);

    // A changed BVH file, in a private copy of the library (outside the repository).
    let motions = dir.0.join("motions");
    std::fs::create_dir_all(motions.join("cmu")).expect("dir");
    let entry = library.get(CLIP).expect("entry").clone();
    std::fs::write(
        motions.join("manifest.json"),
        serde_json::to_string(&[&entry]).expect("json"),
    )
    .expect("manifest");
    let bvh = common::clip_text(&library, CLIP);
    std::fs::write(motions.join(&entry.file), &bvh).expect("bvh");
    let private = MotionLibrary::load(&motions).expect("private library");
    let cache = dir.0.join("cache");
    let first = load_or_retarget_traced(&cache, &robot, &private, CLIP, &default).expect("build");
    assert_eq!(first.outcome, CacheOutcome::Missing);
    assert_eq!(
        first.reference, built.reference,
        "the same BVH gives the same reference"
    );
    let last_line_start = bvh.trim_end().rfind('\n').expect("lines") + 1;
    let edited = format!(
        "{}{}",
        &bvh[..last_line_start],
        bvh[last_line_start..].replacen(' ', " 1", 1)
    );
    std::fs::write(motions.join(&entry.file), edited).expect("bvh");
    let second =
        load_or_retarget_traced(&cache, &robot, &private, CLIP, &default).expect("rebuild");
    assert_eq!(second.outcome, CacheOutcome::Stale);
}

#[test]
fn unknown_clip_is_an_error() {
    let dir = TempDir::new("unknown");
    let err = load_or_retarget(
        &dir.0,
        &bruce(),
        &common::library(),
        "cmu_99_99",
        &KinematicRetargeter::default(),
    );
    assert!(err.is_err());
}

fn sha256_hex(bytes: &[u8]) -> String {
    use sha2::Digest;
    sha2::Sha256::digest(bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}
