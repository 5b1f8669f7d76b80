//! Checkpoints: a real run (trained here for two iterations with small networks) and the shipped
//! `bruce-walk` policy, with one or two of their files mutated (the JSON files as trees or text, the burn
//! records byte by byte, the metrics log line by line) or deleted. Accepted means: the policy loads and acts
//! with finite actions, and the run resumes through the trainer's own resume path.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

use ictrl_learn::{Budget, CheckpointPolicy, TrainConfig, train_with};
use ictrl_sim::physics::RobotTemplate;
use ictrl_robots::{DataDir, Robot};
use ictrl_sim::env::{Randomization, Track};
use rand::Rng;
use rand::seq::IndexedMutRandom;
use serde_json::Value;

use crate::{FuzzRng, Target, Verdict, mutate, scratch_dir};

/// Iterations of the seed run.
const SEED_ITERATIONS: u64 = 2;

/// A folder's files, relative path → contents.
type Files = Vec<(String, Vec<u8>)>;

pub struct CheckpointTarget {
    /// The seed run directory's files.
    run: Files,
    /// The shipped policy export's files.
    shipped: Files,
    config: TrainConfig,
    tracks: Vec<Arc<Track>>,
    template: Arc<RobotTemplate>,
    scratch: PathBuf,
    last: Files,
}

fn read_tree(dir: &Path) -> Result<Files, String> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for entry in std::fs::read_dir(&d).map_err(|e| format!("{}: {e}", d.display()))? {
            let path = entry.map_err(|e| e.to_string())?.path();
            if path.is_dir() {
                stack.push(path);
            } else {
                let rel = path.strip_prefix(dir).map_err(|e| e.to_string())?.to_string_lossy().to_string();
                out.push((rel, std::fs::read(&path).map_err(|e| format!("{}: {e}", path.display()))?));
            }
        }
    }
    out.sort();
    Ok(out)
}

fn write_tree(dir: &Path, files: &Files) -> Result<(), String> {
    let _ = std::fs::remove_dir_all(dir);
    for (rel, bytes) in files {
        let path = dir.join(rel);
        if let Some(parent) = path.parent() {
            std::fs::create_dir_all(parent).map_err(|e| format!("{}: {e}", parent.display()))?;
        }
        std::fs::write(&path, bytes).map_err(|e| format!("{}: {e}", path.display()))?;
    }
    std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))
}

impl CheckpointTarget {
    /// Trains the seed run (a few seconds) and reads the shipped `bruce-walk` policy.
    pub fn new(data: &DataDir) -> Result<Self, String> {
        let robot = Arc::new(Robot::load(data, "bruce").map_err(|e| e.to_string())?);
        let template = Arc::new(RobotTemplate::new(robot.clone()).map_err(|e| e.to_string())?);
        let mut stand = Track::standing(&robot, 40, 1.0 / 60.0).map_err(|e| e.to_string())?;
        stand.motion = "stand".into();
        let tracks = vec![Arc::new(stand)];
        let mut config = TrainConfig::new("bruce");
        config.ppo.num_envs = 2;
        config.ppo.num_steps = 16;
        config.ppo.num_minibatches = 2;
        config.ppo.update_epochs = 1;
        config.network.hidden_size = 16;
        config.network.hidden_layers = 2;
        config.env.randomization = Randomization::OFF;
        config.budget = Budget::steps(SEED_ITERATIONS * 32);
        config.checkpoint_every = 1;
        config.data_dir = Some(data.root().to_path_buf());
        let scratch = scratch_dir("checkpoint");
        let seed_dir = scratch.join("seed");
        train_with(template.clone(), config.clone(), tracks.clone(), &seed_dir, false, Arc::new(AtomicBool::new(false)), |_| {})
            .map_err(|e| format!("training the seed run: {e}"))?;
        let run = read_tree(&seed_dir)?;
        let shipped_dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../checkpoints/bruce-walk/policy");
        let shipped = read_tree(&shipped_dir)?;
        Ok(Self { run, shipped, config, tracks, template, scratch: scratch.join("input"), last: Vec::new() })
    }
}

/// `files` with one or two of them mutated or deleted.
fn mutated(files: &Files, rng: &mut FuzzRng) -> Files {
    let mut out = files.clone();
    for _ in 0..rng.random_range(1..=2) {
        let i = rng.random_range(0..out.len());
        if rng.random_bool(0.04) {
            out.remove(i);
            continue;
        }
        let (name, bytes) = &mut out[i];
        let text = std::str::from_utf8(bytes).ok();
        *bytes = match (name.rsplit('.').next(), text) {
            (Some("json"), Some(text)) => match serde_json::from_str::<Value>(text) {
                Ok(v) if rng.random_bool(0.9) => mutate::json_text(&v, &[], rng).into_bytes(),
                _ => {
                    let mut t = text.to_string();
                    mutate::text_edit(&mut t, rng);
                    t.into_bytes()
                }
            },
            (Some("jsonl"), Some(text)) => {
                let mut lines: Vec<String> = text.lines().map(str::to_owned).collect();
                if let Some(line) = lines.choose_mut(rng) {
                    *line = match serde_json::from_str::<Value>(line) {
                        Ok(v) => mutate::json_text(&v, &[], rng),
                        Err(_) => mutate::lines(line, rng),
                    };
                }
                (lines.join("\n") + "\n").into_bytes()
            }
            _ => mutate::bytes(bytes, rng),
        };
    }
    out
}

/// A loaded policy must act: finite actions for a zero observation.
fn acts(policy: &CheckpointPolicy) -> Result<(), String> {
    let actions = policy
        .act_batch(&vec![0.0; policy.obs_dim()])
        .map_err(|e| format!("accepted, but it cannot act: {e}"))?;
    if actions.len() != policy.dof() || !actions.iter().all(|a| a.is_finite()) {
        return Err(format!("accepted, but it acts with non-finite or missing actions: {actions:?}"));
    }
    Ok(())
}

impl Target for CheckpointTarget {
    fn name(&self) -> &'static str {
        "checkpoint"
    }

    fn one(&mut self, rng: &mut FuzzRng) -> Result<Verdict, String> {
        let shipped = rng.random_bool(0.1);
        self.last = mutated(if shipped { &self.shipped } else { &self.run }, rng);
        write_tree(&self.scratch, &self.last)?;
        let policy = match CheckpointPolicy::load(&self.scratch) {
            Ok(p) => p,
            Err(e) => return Ok(Verdict::refused("policy loader", e)),
        };
        acts(&policy)?;
        if shipped {
            return Ok(Verdict::Accepted);
        }
        // Resume to the budget the run already reached: the whole resume path (config, state, weights,
        // optimizer, normalisers, APS, random streams, environments), and iterations only when the saved
        // counters were changed to fewer steps.
        let mut config = self.config.clone();
        config.budget = Budget::steps(SEED_ITERATIONS * 32);
        let cancel = Arc::new(AtomicBool::new(false));
        match train_with(self.template.clone(), config, self.tracks.clone(), &self.scratch, true, cancel, |_| {}) {
            Ok(_) => {}
            Err(e) => return Ok(Verdict::refused("resume", e)),
        }
        // What the resume left behind is a run that loads.
        let policy = CheckpointPolicy::load(&self.scratch).map_err(|e| format!("resumed, but then: {e}"))?;
        acts(&policy)?;
        Ok(Verdict::Accepted)
    }

    fn last_input(&self) -> Vec<(String, Vec<u8>)> {
        self.last.clone()
    }
}
