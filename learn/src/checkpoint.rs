//! Checkpoints: what a run writes so it can resume, and the inference export a shipped policy needs.
//!
//! A run directory `OUT/` holds:
//! ```text
//! OUT/metrics.jsonl          one JSON line per iteration (appended, also on resume)
//! OUT/latest.json            {"checkpoint": "ckpt-00000040", "iteration": 40, "global_step": 81920}
//! OUT/ckpt-00000040/         a complete checkpoint (the newest `keep_checkpoints` are kept)
//!     config.json            the whole TrainConfig (env, networks, PPO, APS, robot, motions, seed)
//!     agent.bpk              burn record (burnpack) of the actor and the critic
//!     optimizer.bpk          burn's optimizer record of the Adam state (`AdamConfig::init().load` reads it)
//!     state.json             TrainState: counters, normalisers, reward scaler, APS, random streams
//!     discriminator.bpk      AMP runs only: the discriminator (burn record) and its Adam state
//!     discriminator-optimizer.bpk
//!     policy/                the inference export (a few MB): what `CheckpointPolicy::load` reads
//!         config.json        PolicyConfig: robot, joints, actor network config, δ, motions
//!         actor.bpk          burn record of the actor only
//!         normalizer.json    the actor observation normaliser
//! ```
//! Atomicity: a checkpoint is staged in `OUT/ckpt-….tmp-<pid>-<n>/` (every file written and synced), the
//! directory is renamed to its final name, and only then `latest.json` is replaced (temp file + rename).
//! A crash at any point leaves `latest.json` naming a complete checkpoint; leftovers are removed by the
//! next save. Readers follow `latest.json`, never the newest-looking directory.

use std::fs::{self, File};
use std::io::Write;
use std::path::{Path, PathBuf};

use burn::module::Module;
use burn::prelude::*;
use burn::store::ModuleRecord;
use ictrl_robots::SolverSettings;
use ictrl_sim::env::{ActionMode, Delta, ObsVersion, RewardConfig};
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};

use crate::amp::AmpState;
use crate::aps::ApsState;
use crate::config::{Method, TrainConfig};
use crate::error::{LearnError, Result, require_file};
use crate::fused::FusedAgent;
use crate::networks::{ActorConfig, CriticConfig};
use crate::ppo::{LearnerState, Ppo};

/// Version of the checkpoint layout; bumped when files change incompatibly.
pub const CHECKPOINT_FORMAT: u32 = 1;

pub const LATEST_FILE: &str = "latest.json";
pub const CONFIG_FILE: &str = "config.json";
pub const AGENT_FILE: &str = "agent.bpk";
pub const OPTIMIZER_FILE: &str = "optimizer.bpk";
pub const STATE_FILE: &str = "state.json";
pub const POLICY_DIR: &str = "policy";
pub const ACTOR_FILE: &str = "actor.bpk";
pub const NORMALIZER_FILE: &str = "normalizer.json";

/// `OUT/latest.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Latest {
    /// Directory name of the newest complete checkpoint inside the run directory.
    pub checkpoint: String,
    pub iteration: u64,
    pub global_step: u64,
}

/// Everything of a run besides weights and optimizer state (`state.json`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrainState {
    pub format: u32,
    /// PPO iterations done.
    pub iteration: u64,
    /// Environment steps done (CleanRL's `global_step`).
    pub global_step: u64,
    /// Training wall time over all calls (s).
    pub elapsed_s: f64,
    /// Episodes started (index of the next episode seed).
    pub episodes_started: u64,
    /// The motion each environment was working on (Algorithm 1 keeps a motion until it is completed).
    pub env_motions: Vec<usize>,
    /// The learner's normalisers, reward scaler and random streams (written at this level of the file).
    #[serde(flatten)]
    pub learner: LearnerState,
    pub aps: ApsState,
    /// The current learning rate when it adapts to the KL ([`crate::PpoConfig::desired_kl`]).
    #[serde(default)]
    pub adaptive_lr: Option<f64>,
    /// The AMP discriminator's random stream and step count (AMP runs only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub amp: Option<AmpState>,
}

/// `policy/config.json`: what an inference user needs to know about a policy.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PolicyConfig {
    pub format: u32,
    pub robot: String,
    /// Actuated joint names in action order.
    pub joints: Vec<String>,
    /// Actor network (observation size, action size, layers).
    pub actor: ActorConfig,
    /// The δ the policy was trained with (a good default for playing it).
    pub delta: Delta,
    /// Motions it was trained on.
    pub motions: Vec<String>,
    pub seed: u64,
    pub iteration: u64,
    pub global_step: u64,
    /// The physics solver settings it was trained in; absent in policies written before they were recorded
    /// (those run in the robot's current settings).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub solver: Option<SolverSettings>,
    /// The observation layout the actor reads; policies written before it was recorded read `v1`.
    #[serde(default = "ObsVersion::legacy")]
    pub observation: ObsVersion,
    /// How its actions become PD targets: the residual (I-CTRL; absent in the file) or the targets themselves
    /// (DeepMimic).
    #[serde(default, skip_serializing_if = "ActionMode::is_residual")]
    pub action: ActionMode,
    /// The reward it was trained with, when not I-CTRL's default (a DeepMimic policy's): its rollouts and
    /// evaluations report that reward.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rewards: Option<RewardConfig>,
    /// The method that trained it, for every method but I-CTRL (absent: I-CTRL, or for a policy written
    /// before the field existed, the method of its action mode).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub method: Option<Method>,
}

impl PolicyConfig {
    /// The method that trained the policy.
    pub fn method(&self) -> Method {
        self.method.unwrap_or(Method::of(self.action))
    }
}

/// Writes a complete checkpoint of iteration `state.iteration` into `run_dir` and makes it the latest.
/// Returns the checkpoint directory. Keeps the newest `keep` checkpoints.
pub fn save(
    run_dir: &Path,
    config: &TrainConfig,
    ppo: &Ppo,
    state: &TrainState,
    joints: Vec<String>,
) -> Result<PathBuf> {
    fs::create_dir_all(run_dir).map_err(LearnError::io(format!("creating {}", run_dir.display())))?;
    let name = checkpoint_name(state.iteration);
    let stage = run_dir.join(format!("{name}.tmp-{}-{}", std::process::id(), unique()));
    let policy_dir = stage.join(POLICY_DIR);
    fs::create_dir_all(&policy_dir).map_err(LearnError::io(format!("creating {}", policy_dir.display())))?;

    write_json(&stage.join(CONFIG_FILE), config)?;
    let agent = ppo.agent.to_burn();
    save_record(agent.clone().into_record(), &stage.join(AGENT_FILE))?;
    let opt_path = stage.join(OPTIMIZER_FILE);
    ppo.agent.save_optimizer(&opt_path)?;
    sync_file(&opt_path)?;
    write_json(&stage.join(STATE_FILE), state)?;
    if let Some(amp) = &ppo.amp {
        amp.save(&stage)?;
    }

    let policy = PolicyConfig {
        format: CHECKPOINT_FORMAT,
        robot: config.robot.clone(),
        joints,
        actor: ppo.actor_config.clone(),
        delta: config.env.delta,
        motions: config.motions.clone(),
        seed: config.seed,
        iteration: state.iteration,
        global_step: state.global_step,
        solver: config.env.solver,
        observation: config.env.observation,
        action: config.env.action,
        rewards: (config.env.rewards != RewardConfig::default()).then_some(config.env.rewards),
        method: Some(config.method()).filter(|m| *m != Method::Ictrl),
    };
    write_json(&policy_dir.join(CONFIG_FILE), &policy)?;
    save_record(agent.actor.into_record(), &policy_dir.join(ACTOR_FILE))?;
    write_json(&policy_dir.join(NORMALIZER_FILE), &ppo.actor_norm)?;
    sync_dir(&policy_dir);
    sync_dir(&stage);

    let final_dir = run_dir.join(&name);
    if final_dir.exists() {
        // The same iteration saved before (e.g. by an earlier call that crashed before updating
        // latest.json): that copy is not the latest unless latest.json says so, in which case keep it.
        if read_latest(run_dir)?.is_some_and(|l| l.checkpoint == name) {
            let _ = fs::remove_dir_all(&stage);
            return Ok(final_dir);
        }
        fs::remove_dir_all(&final_dir).map_err(LearnError::io(format!("removing {}", final_dir.display())))?;
    }
    fs::rename(&stage, &final_dir).map_err(LearnError::io(format!(
        "renaming {} to {}",
        stage.display(),
        final_dir.display()
    )))?;
    sync_dir(run_dir);
    let latest = Latest { checkpoint: name, iteration: state.iteration, global_step: state.global_step };
    write_json_atomic(&run_dir.join(LATEST_FILE), &latest)?;
    prune(run_dir, &latest.checkpoint, config.keep_checkpoints);
    Ok(final_dir)
}

/// The directory name of iteration `iteration`'s checkpoint.
pub fn checkpoint_name(iteration: u64) -> String {
    format!("ckpt-{iteration:08}")
}

/// `OUT/latest.json`, if the run has a checkpoint.
pub fn read_latest(run_dir: &Path) -> Result<Option<Latest>> {
    let path = run_dir.join(LATEST_FILE);
    if !path.exists() {
        return Ok(None);
    }
    read_json(&path).map(Some)
}

/// The newest complete checkpoint directory of a run, if any.
pub fn latest_dir(run_dir: &Path) -> Result<Option<PathBuf>> {
    let Some(latest) = read_latest(run_dir)? else { return Ok(None) };
    let dir = run_dir.join(&latest.checkpoint);
    if !dir.is_dir() {
        return Err(LearnError::MissingCheckpoint {
            path: dir,
            detail: format!("{LATEST_FILE} names it but it does not exist"),
        });
    }
    Ok(Some(dir))
}

/// What a listing of checkpoints shows about a run (from `latest.json` and the policy export).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CheckpointInfo {
    /// The run directory's name.
    pub id: String,
    pub robot: String,
    pub motions: Vec<String>,
    pub iteration: u64,
    pub global_step: u64,
    /// The latest complete checkpoint directory.
    pub dir: PathBuf,
}

/// Describes the latest checkpoint of a run directory.
pub fn describe(run_dir: &Path) -> Result<CheckpointInfo> {
    let Some(dir) = latest_dir(run_dir)? else {
        return Err(LearnError::MissingCheckpoint { path: run_dir.to_path_buf(), detail: "no checkpoint yet".into() });
    };
    let policy: PolicyConfig = read_json(&dir.join(POLICY_DIR).join(CONFIG_FILE))?;
    Ok(CheckpointInfo {
        id: run_dir.file_name().map_or_else(String::new, |n| n.to_string_lossy().to_string()),
        robot: policy.robot,
        motions: policy.motions,
        iteration: policy.iteration,
        global_step: policy.global_step,
        dir,
    })
}

/// A checkpoint read back for resuming.
#[derive(Debug, Clone)]
pub struct LoadedCheckpoint {
    pub dir: PathBuf,
    pub config: TrainConfig,
    pub state: TrainState,
}

/// Reads the latest checkpoint's config and state (not the weights) of a run directory.
pub fn load(run_dir: &Path) -> Result<LoadedCheckpoint> {
    if !run_dir.is_dir() {
        return Err(LearnError::MissingCheckpoint { path: run_dir.to_path_buf(), detail: "no such directory".into() });
    }
    let Some(dir) = latest_dir(run_dir)? else {
        return Err(LearnError::MissingCheckpoint {
            path: run_dir.to_path_buf(),
            detail: format!("no {LATEST_FILE}: the run has no checkpoint yet"),
        });
    };
    let config: TrainConfig = read_json(&dir.join(CONFIG_FILE))?;
    let state: TrainState = read_json(&dir.join(STATE_FILE))?;
    if state.format != CHECKPOINT_FORMAT {
        return Err(LearnError::Mismatch {
            path: dir,
            detail: format!("checkpoint format {} (this build reads {CHECKPOINT_FORMAT})", state.format),
        });
    }
    Ok(LoadedCheckpoint { dir, config, state })
}

/// Rebuilds the learner of a checkpoint: weights, optimizer state, normalisers, reward scaler and random
/// streams. `actor` and `critic` are the configs the run uses (from its saved config).
pub fn restore_ppo(ckpt: &LoadedCheckpoint, actor: &ActorConfig, critic: &CriticConfig) -> Result<Ppo> {
    let agent_path = ckpt.dir.join(AGENT_FILE);
    let record = load_record(&agent_path)?;
    let agent = crate::networks::Agent::for_record(actor, critic, &Device::flex())
        .try_load_record(record)
        .map_err(|e| LearnError::corrupt(&agent_path, e))?;
    let agent = FusedAgent::from_burn(&agent).map_err(|e| LearnError::corrupt(&agent_path, e))?;
    let mut ppo = Ppo::with_agent(ckpt.config.ppo.clone(), actor, critic, ckpt.config.seed, agent)?;
    ppo.agent.load_optimizer(&ckpt.dir.join(OPTIMIZER_FILE))?;
    ppo.restore(&ckpt.state.learner)
        .map_err(|detail| LearnError::CorruptCheckpoint { path: ckpt.dir.join(STATE_FILE), detail })?;
    Ok(ppo)
}

/// Keeps the newest `keep` complete checkpoints (always `current`) and removes staging leftovers.
fn prune(run_dir: &Path, current: &str, keep: usize) {
    let Ok(entries) = fs::read_dir(run_dir) else { return };
    let mut complete = Vec::new();
    for entry in entries.flatten() {
        let name = entry.file_name().to_string_lossy().to_string();
        if !name.starts_with("ckpt-") {
            continue;
        }
        if name.contains(".tmp-") {
            // Staging of this process is finished by now; staging of a dead process is garbage. A second
            // live writer into the same run directory is not supported.
            let _ = fs::remove_dir_all(entry.path());
        } else if name != current {
            complete.push(name);
        }
    }
    complete.sort();
    let excess = (complete.len() + 1).saturating_sub(keep.max(1));
    for name in complete.iter().take(excess) {
        let _ = fs::remove_dir_all(run_dir.join(name));
    }
}

pub(crate) fn save_record(record: ModuleRecord, path: &Path) -> Result<()> {
    record.save(path).map_err(|e| LearnError::corrupt(path, e))?;
    sync_file(path)
}

/// Reads a burn record into memory (burn's own `load` reads a file's tensors lazily, when they are first
/// used: a checkpoint directory pruned in between would lose them).
pub(crate) fn load_record(path: &Path) -> Result<ModuleRecord> {
    ModuleRecord::from_bytes(read_bytes(path)?).map_err(|e| LearnError::corrupt(path, e))
}

/// A file's bytes, for burn's readers.
pub(crate) fn read_bytes(path: &Path) -> Result<burn::tensor::Bytes> {
    require_file(path)?;
    let bytes = fs::read(path).map_err(LearnError::io(format!("reading {}", path.display())))?;
    Ok(burn::tensor::Bytes::from_bytes_vec(bytes))
}

pub(crate) fn read_json<T: DeserializeOwned>(path: &Path) -> Result<T> {
    require_file(path)?;
    let text = fs::read_to_string(path).map_err(LearnError::io(format!("reading {}", path.display())))?;
    serde_json::from_str(&text).map_err(|e| LearnError::corrupt(path, e))
}

/// Writes `value` as pretty JSON and syncs it (inside a staging directory).
fn write_json<T: Serialize>(path: &Path, value: &T) -> Result<()> {
    let text = serde_json::to_string_pretty(value)
        .map_err(|e| LearnError::Invalid(format!("serialising {}: {e}", path.display())))?;
    let mut f = File::create(path).map_err(LearnError::io(format!("creating {}", path.display())))?;
    f.write_all(text.as_bytes()).map_err(LearnError::io(format!("writing {}", path.display())))?;
    f.sync_all().map_err(LearnError::io(format!("syncing {}", path.display())))
}

/// Replaces `path` atomically: write a sibling temp file, sync, rename.
pub(crate) fn write_json_atomic<T: Serialize>(path: &Path, value: &T) -> Result<()> {
    let file_name = path.file_name().map(|n| n.to_string_lossy().to_string()).unwrap_or_default();
    let tmp = path.with_file_name(format!(".{file_name}.tmp-{}-{}", std::process::id(), unique()));
    write_json(&tmp, value)?;
    fs::rename(&tmp, path).map_err(LearnError::io(format!("renaming {} to {}", tmp.display(), path.display())))?;
    if let Some(parent) = path.parent() {
        sync_dir(parent);
    }
    Ok(())
}

pub(crate) fn sync_file(path: &Path) -> Result<()> {
    File::open(path).and_then(|f| f.sync_all()).map_err(LearnError::io(format!("syncing {}", path.display())))
}

/// Best effort: directory fsync is not available everywhere.
fn sync_dir(path: &Path) {
    if let Ok(d) = File::open(path) {
        let _ = d.sync_all();
    }
}

/// A process-unique counter for temp names.
fn unique() -> u64 {
    use std::sync::atomic::{AtomicU64, Ordering};
    static NEXT: AtomicU64 = AtomicU64::new(0);
    NEXT.fetch_add(1, Ordering::Relaxed)
}

/// Writes what a shipped checkpoint needs into the new folder `out_dir`: the checkpoint's `policy/` (the
/// inference export), its `config.json` (the whole training config) and the run's `metrics.jsonl` up to the
/// checkpoint's iteration. `from` is a run directory (its latest checkpoint is exported) or one `ckpt-…`
/// directory inside a run. Nothing of the run is changed; `out_dir` must not exist yet (it is staged under a
/// temporary name and renamed, so a failed export leaves nothing behind). Returns the checkpoint exported.
pub fn export(from: &Path, out_dir: &Path) -> Result<PathBuf> {
    let (ckpt, run_dir) = if from.join(LATEST_FILE).is_file() {
        let Some(ckpt) = latest_dir(from)? else {
            return Err(LearnError::MissingCheckpoint { path: from.to_path_buf(), detail: "no checkpoint yet".into() });
        };
        (ckpt, from.to_path_buf())
    } else if from.join(STATE_FILE).is_file() && from.join(POLICY_DIR).join(CONFIG_FILE).is_file() {
        (from.to_path_buf(), from.parent().map(Path::to_path_buf).unwrap_or_default())
    } else {
        return Err(LearnError::MissingCheckpoint {
            path: from.to_path_buf(),
            detail: format!("neither a run ({LATEST_FILE}) nor a checkpoint ({STATE_FILE} and {POLICY_DIR}/)"),
        });
    };
    let iteration = read_json::<TrainState>(&ckpt.join(STATE_FILE))?.iteration;
    if out_dir.exists() {
        return Err(LearnError::Invalid(format!("{} already exists; export into a new folder", out_dir.display())));
    }
    let name = out_dir.file_name().map(|n| n.to_string_lossy().to_string()).unwrap_or_default();
    let stage = out_dir.with_file_name(format!(".{name}.export-{}", std::process::id()));
    let _ = fs::remove_dir_all(&stage);
    let copy = |from: &Path, to: &Path| -> Result<()> {
        fs::copy(from, to).map_err(LearnError::io(format!("copying {} to {}", from.display(), to.display())))?;
        sync_file(to)
    };
    let result = (|| -> Result<()> {
        let policy = stage.join(POLICY_DIR);
        fs::create_dir_all(&policy).map_err(LearnError::io(format!("creating {}", policy.display())))?;
        for file in [CONFIG_FILE, ACTOR_FILE, NORMALIZER_FILE] {
            copy(&ckpt.join(POLICY_DIR).join(file), &policy.join(file))?;
        }
        copy(&ckpt.join(CONFIG_FILE), &stage.join(CONFIG_FILE))?;
        if run_dir.join(crate::metrics::METRICS_FILE).is_file() {
            // The lines of the run up to this checkpoint (a run goes on after the checkpoint it ships).
            let lines: Vec<serde_json::Value> = crate::metrics::read_metrics(&run_dir)?
                .into_iter()
                .filter(|l| l.iteration <= iteration)
                .map(|l| serde_json::to_value(l).map_err(|e| LearnError::Invalid(e.to_string())))
                .collect::<Result<_>>()?;
            let path = stage.join(crate::metrics::METRICS_FILE);
            let mut text = String::new();
            for l in lines {
                text.push_str(&l.to_string());
                text.push('\n');
            }
            fs::write(&path, text).map_err(LearnError::io(format!("writing {}", path.display())))?;
            sync_file(&path)?;
        }
        sync_dir(&stage);
        fs::rename(&stage, out_dir).map_err(LearnError::io(format!("renaming {} to {}", stage.display(), out_dir.display())))
    })();
    if result.is_err() {
        let _ = fs::remove_dir_all(&stage);
    }
    result.map(|()| ckpt)
}
