//! Cached references (the JSON files the retargeter writes and the server reads back): each input is a real
//! cache entry, cut to its first frames, with its payload mutated as a tree and signed again (so that the
//! payload's parser and checks are reached, not only the checksum), its header mutated, or its bytes edited.
//! Accepted means: the cache reader takes it, and the reference becomes a track a robot simulates.

use std::path::PathBuf;
use std::sync::Arc;

use ictrl_motions::MotionLibrary;
use ictrl_motions::retarget::{CacheOutcome, KinematicConfig, KinematicRetargeter, default_cache_dir, load_or_retarget_traced, read_cached};
use ictrl_robots::{DataDir, Robot};
use ictrl_sim::env::Track;
use ictrl_sim::physics::RobotTemplate;
use rand::Rng;
use serde_json::Value;

use super::simulate;
use crate::{FuzzRng, Target, Verdict, mutate, scratch_dir};

/// (robot, clip) pairs whose cache entries seed the corpus: a walk, a run and a dance on three robots.
const SEEDS: &[(&str, &str)] = &[("bruce", "cmu_07_01"), ("g1", "cmu_09_01"), ("h1", "cmu_05_02")];

/// Frames kept of each seed reference, so that an input parses in well under a millisecond.
const SEED_FRAMES: usize = 12;

struct Seed {
    robot: Arc<Robot>,
    template: Arc<RobotTemplate>,
    clip: String,
    header: Value,
    payload: Value,
}

pub struct ReferenceTarget {
    seeds: Vec<Seed>,
    retargeter: KinematicRetargeter,
    path: PathBuf,
    last: Vec<u8>,
}

impl ReferenceTarget {
    /// The seeds: the cache entries of [`SEEDS`] (retargeted into the user's cache first when missing).
    pub fn new(data: &DataDir) -> Result<Self, String> {
        let library = MotionLibrary::from_data(data).map_err(|e| e.to_string())?;
        let cache = default_cache_dir().map_err(|e| e.to_string())?;
        let retargeter = KinematicRetargeter::new(KinematicConfig::default());
        let mut seeds = Vec::new();
        for (robot, clip) in SEEDS {
            let robot = Arc::new(Robot::load(data, robot).map_err(|e| e.to_string())?);
            let cached =
                load_or_retarget_traced(&cache, &robot, &library, clip, &retargeter).map_err(|e| e.to_string())?;
            let text = std::fs::read_to_string(&cached.path).map_err(|e| format!("{}: {e}", cached.path.display()))?;
            let (header, payload) = text.split_once('\n').ok_or("a cache file without a header line")?;
            let header: Value = serde_json::from_str(header).map_err(|e| e.to_string())?;
            let mut payload: Value = serde_json::from_str(payload).map_err(|e| e.to_string())?;
            if let Some(frames) = payload.pointer_mut("/reference/frames").and_then(Value::as_array_mut) {
                frames.truncate(SEED_FRAMES);
            }
            let template = Arc::new(RobotTemplate::new(robot.clone()).map_err(|e| e.to_string())?);
            seeds.push(Seed { robot, template, clip: clip.to_string(), header, payload });
        }
        Ok(Self { seeds, retargeter, path: scratch_dir("reference").join("entry.json"), last: Vec::new() })
    }
}

/// A cache file: the header (its checksum over `payload` when `sign`) and the payload.
fn file_text(header: &Value, payload: &str, sign: bool) -> String {
    let mut header = header.clone();
    if sign && let Value::Object(map) = &mut header {
        map.insert("payload_sha256".into(), Value::String(ictrl_motions::retarget::sha256_hex(payload.as_bytes())));
    }
    format!("{header}\n{payload}")
}

impl Target for ReferenceTarget {
    fn name(&self) -> &'static str {
        "reference"
    }

    fn one(&mut self, rng: &mut FuzzRng) -> Result<Verdict, String> {
        let seed = &self.seeds[rng.random_range(0..self.seeds.len())];
        let key = seed.header["key"].as_str().unwrap_or_default().to_string();
        let bytes = match rng.random_range(0..20) {
            0..=15 => {
                let mut payload = seed.payload.clone();
                for _ in 0..rng.random_range(1..=3) {
                    mutate::json_value(&mut payload, rng, &[]);
                }
                file_text(&seed.header, &payload.to_string(), true).into_bytes()
            }
            16 | 17 => {
                let mut header = seed.header.clone();
                mutate::json_value(&mut header, rng, &[]);
                file_text(&header, &seed.payload.to_string(), false).into_bytes()
            }
            18 => {
                let mut payload = seed.payload.to_string();
                mutate::text_edit(&mut payload, rng);
                file_text(&seed.header, &payload, true).into_bytes()
            }
            _ => mutate::bytes(file_text(&seed.header, &seed.payload.to_string(), true).as_bytes(), rng),
        };
        std::fs::write(&self.path, &bytes).map_err(|e| format!("writing {}: {e}", self.path.display()))?;
        self.last = bytes;

        let reference = match read_cached(&self.path, &key, &seed.robot, &seed.clip, &self.retargeter) {
            Ok((reference, _report)) => reference,
            Err(CacheOutcome::Corrupt(why)) => return Ok(Verdict::refused("cache reader", format!("corrupt: {why}"))),
            Err(other) => return Ok(Verdict::refused("cache reader", format!("{other:?}").to_lowercase())),
        };
        let track = match Track::from_reference(&seed.robot, &reference) {
            Ok(t) => Arc::new(t),
            Err(e) => return Ok(Verdict::refused("track", e)),
        };
        simulate(seed.template.clone(), track, 5)?;
        Ok(Verdict::Accepted)
    }

    fn last_input(&self) -> Vec<(String, Vec<u8>)> {
        vec![("entry.json".into(), self.last.clone())]
    }
}
