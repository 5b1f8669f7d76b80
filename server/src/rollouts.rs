//! Rollout sessions: a policy playing a motion in its own thread, streamed to any number of viewers.
//!
//! The session thread owns the environment and the policy. It starts when the first viewer connects (so no
//! frame is missed), paces itself at real time × speed (speed 0: as fast as it can), takes control messages
//! (δ, noise, pause, resume, seek, restart, speed) between steps, and broadcasts one JSON message per step.
//! A slow viewer skips frames (latest frame wins); the simulation never waits for viewers.

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{Receiver, Sender, channel};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use anyhow::Result;
use ictrl_motions::HumanMotion;
use ictrl_robots::Robot;
use ictrl_sim::env::{
    Delta, EnvConfig, ImitationEnv, Policy, RewardTerms, RolloutReport, StepErrors, TerrainKind, Track, delta_for,
};
use ictrl_sim::physics::RobotTemplate;
use serde::{Deserialize, Serialize};
use tokio::sync::broadcast;

use crate::recording::{Recorder, Sink};

/// Milliseconds since the Unix epoch (frames carry it as `wall_ms`, for latency measurements).
pub fn unix_ms() -> f64 {
    std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map(|d| d.as_secs_f64() * 1e3).unwrap_or(0.0)
}

/// What a client asks for when it creates a rollout.
#[derive(Debug, Clone, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
pub struct RolloutSpec {
    pub robot: String,
    pub motion: String,
    /// A checkpoint id, `zero` for the reference tracked by PD alone, or `default` (also when absent): the
    /// robot's library policy (checkpoint `<robot>-library`) when one exists, else `zero`. The session's spec
    /// names the policy chosen.
    #[serde(default = "default_policy")]
    pub policy: String,
    /// The residual bound `{legs_deg, torso_deg, arms_deg}` (null: unbounded); absent: the policy's own (the
    /// paper's for `zero`).
    #[serde(default)]
    #[schema(value_type = Option<Object>)]
    pub delta: Option<Delta>,
    #[serde(default)]
    pub noise_deg: f64,
    #[serde(default)]
    pub seed: u64,
    /// `flat` or `rough`.
    #[serde(default)]
    #[schema(value_type = String)]
    pub terrain: TerrainKind,
    /// Playback speed relative to real time; 0 runs as fast as possible. Default 1.
    #[serde(default = "one")]
    pub speed: f64,
    /// Record the rollout as a rerun `.rrd` file.
    #[serde(default)]
    pub record: bool,
}

fn default_policy() -> String {
    crate::api::checkpoints::DEFAULT_POLICY.into()
}

fn one() -> f64 {
    1.0
}

/// Control messages from viewers.
#[derive(Debug, Clone, Deserialize, utoipa::ToSchema)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum Control {
    /// The residual bound in degrees per group; null or absent: unbounded.
    SetDelta {
        #[serde(default = "inf", deserialize_with = "de_delta")]
        #[schema(value_type = Option<f64>)]
        legs_deg: f64,
        #[serde(default = "inf", deserialize_with = "de_delta")]
        #[schema(value_type = Option<f64>)]
        torso_deg: f64,
        #[serde(default = "inf", deserialize_with = "de_delta")]
        #[schema(value_type = Option<f64>)]
        arms_deg: f64,
    },
    /// σ of the Gaussian noise on the reference, degrees.
    SetNoise { noise_deg: f64 },
    Pause,
    Resume,
    /// Start the episode again at this frame.
    Seek { frame: usize },
    Restart,
    /// Playback speed relative to real time (0: as fast as possible).
    Speed { speed: f64 },
}

fn inf() -> f64 {
    f64::INFINITY
}

fn de_delta<'de, D: serde::Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::INFINITY))
}

/// How often a paused or ended session looks at its control channel, and the longest single wait for a frame.
const IDLE_POLL: Duration = Duration::from_millis(50);

/// A session that falls this far behind its clock (a slow machine) restarts the clock rather than sprint.
const MAX_LAG: Duration = Duration::from_millis(250);

/// Pacing at real time × speed: frame `k` after the clock started is due `k · dt / speed` later. Any speed in
/// the accepted range works, however small (a due time beyond what an `Instant` can hold is never reached).
struct Pace {
    dt_s: f64,
    clock: Instant,
    frames: u64,
}

impl Pace {
    fn new(dt_s: f64) -> Self {
        Self { dt_s, clock: Instant::now(), frames: 0 }
    }

    /// Counts from now (after a restart, a seek or a change of speed).
    fn restart(&mut self) {
        self.clock = Instant::now();
        self.frames = 0;
    }

    /// When the next frame is due; `None` when it has no due time (speed 0: as fast as it can), or one too far
    /// away to represent.
    fn due(&self, speed: f64) -> Option<Instant> {
        if speed <= 0.0 {
            return None;
        }
        Duration::try_from_secs_f64(self.frames as f64 * self.dt_s / speed).ok().and_then(|d| self.clock.checked_add(d))
    }

    /// How long to wait before the next frame: `None` when it is due now.
    fn until_due(&self, speed: f64) -> Option<Duration> {
        if speed <= 0.0 {
            return None;
        }
        match self.due(speed) {
            Some(due) => due.checked_duration_since(Instant::now()).filter(|d| !d.is_zero()),
            None => Some(Duration::MAX),
        }
    }

    /// After a frame was sent.
    fn stepped(&mut self, speed: f64) {
        self.frames += 1;
        if let Some(due) = self.due(speed)
            && Instant::now().checked_duration_since(due).is_some_and(|late| late > MAX_LAG)
        {
            self.restart();
        }
    }
}

/// A message of a rollout's stream to its viewers (`GET /api/rollouts/{id}/ws`), with a `type` tag.
#[derive(Debug, Serialize, utoipa::ToSchema)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum StreamMessage<'a> {
    /// One policy step: the reference and the executed robot, the residual, the reward and the errors.
    Frame {
        /// Time of the frame in the clip, seconds.
        t: f64,
        frame: usize,
        frames: usize,
        #[serde(rename = "ref")]
        reference: PoseView<'a>,
        exe: PoseView<'a>,
        /// q_des − q_ref per joint (radians), within ±δ.
        q_des_minus_q_ref: &'a [f64],
        /// `{legs_deg, torso_deg, arms_deg}`, null for unbounded.
        #[schema(value_type = Object)]
        delta: Delta,
        noise_deg: f64,
        reward: f64,
        /// `ictrl_sim::env::RewardTerms`: each term's value.
        #[schema(value_type = Object)]
        reward_terms: &'a RewardTerms,
        /// `ictrl_sim::env::StepErrors`: `style_dist_m`, `root_pos_dist_m`, `root_rot_dist_deg`, and the root's
        /// offset from the reference root along its heading, `root_ahead_m` and `root_left_m`.
        #[schema(value_type = Object)]
        errors: &'a StepErrors,
        /// The server's clock when it sent the frame, ms since 1970.
        wall_ms: f64,
    },
    /// The episode ended (`ictrl_sim::env::RolloutReport`); the socket stays open for `restart` and `seek`.
    End {
        #[schema(value_type = Object)]
        metrics: &'a RolloutReport,
    },
    /// A control message could not be applied, or the session failed; the stream goes on.
    Error { detail: String },
}

/// A robot's pose in a frame: root position (m), root orientation `[w, x, y, z]`, joint angles (rad) in the
/// order of the robot's `joints`.
#[derive(Debug, Serialize, utoipa::ToSchema)]
pub struct PoseView<'a> {
    pub root_pos: [f64; 3],
    pub root_quat_wxyz: [f64; 4],
    pub q: &'a [f64],
}

impl StreamMessage<'_> {
    /// The message's JSON text.
    pub fn to_text(&self) -> String {
        serde_json::to_string(self).unwrap_or_else(|e| format!("{{\"type\":\"error\",\"detail\":\"{e}\"}}"))
    }

    fn send(&self, tx: &broadcast::Sender<Arc<str>>) {
        let _ = tx.send(self.to_text().into());
    }
}

/// Internal messages to the session thread.
pub enum Command {
    Start,
    Control(Control),
    Stop,
}

/// What the API reports about a session.
#[derive(Debug, Clone, Default, Serialize, utoipa::ToSchema)]
pub struct RolloutStatus {
    /// `waiting` (for a viewer), `running`, `paused`, `done` or `failed`.
    pub state: String,
    pub frame: usize,
    pub frames: usize,
    /// `ictrl_sim::env::RolloutReport` of the finished episode: living, success and tracking errors.
    #[schema(value_type = Option<Object>)]
    pub metrics: Option<RolloutReport>,
    pub error: Option<String>,
    pub recording: bool,
}

/// A live rollout.
pub struct Session {
    pub id: String,
    pub spec: Mutex<RolloutSpec>,
    pub frames_tx: broadcast::Sender<Arc<str>>,
    commands: Mutex<Sender<Command>>,
    pub status: Mutex<RolloutStatus>,
    started: AtomicBool,
    /// The `.rrd` file (complete once `status.recording` is false again and the state is `done`).
    pub recording_path: Mutex<Option<PathBuf>>,
    recording_dir: PathBuf,
}

/// Everything the session thread needs.
pub struct SessionInputs {
    pub robot: Arc<Robot>,
    pub template: Arc<RobotTemplate>,
    pub track: Arc<Track>,
    pub human: Option<HumanMotion>,
    pub policy: Box<dyn Policy>,
    pub recording_dir: PathBuf,
}

impl Session {
    /// Validates `spec`, builds the environment and starts the (waiting) session thread.
    pub fn spawn(id: String, mut spec: RolloutSpec, inputs: SessionInputs) -> Result<Arc<Self>> {
        // The session's spec says the δ in use (the policy's own when none was asked for).
        let delta = delta_for(spec.delta, inputs.policy.as_ref());
        spec.delta = Some(delta);
        let config = EnvConfig {
            delta,
            eval_noise_deg: spec.noise_deg,
            terrain: spec.terrain,
            ..EnvConfig::evaluation()
        }
        .for_policy(inputs.policy.as_ref());
        let env = ImitationEnv::new(inputs.template.clone(), config)?;
        let (frames_tx, _) = broadcast::channel(64);
        let (tx, rx) = channel();
        // A recorded rollout is "recording" from the start (its file is ready once it has ended), so its
        // download answers 409 "not finished", never 404, before the first viewer connects.
        let recording_path = spec.record.then(|| inputs.recording_dir.join(format!("{id}.rrd")));
        let session = Arc::new(Self {
            id,
            frames_tx,
            commands: Mutex::new(tx),
            status: Mutex::new(RolloutStatus {
                state: "waiting".into(),
                frames: inputs.track.len(),
                recording: recording_path.is_some(),
                ..Default::default()
            }),
            started: AtomicBool::new(false),
            recording_path: Mutex::new(recording_path),
            recording_dir: inputs.recording_dir.clone(),
            spec: Mutex::new(spec),
        });
        let s = session.clone();
        std::thread::Builder::new().name(format!("rollout-{}", session.id)).spawn(move || {
            // A panic is a bug, but it must not leave the session "running" with nobody behind it.
            let outcome = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| s.run(env, inputs, rx)));
            let error = match outcome {
                Ok(Ok(())) => return,
                Ok(Err(e)) => format!("{e:#}"),
                Err(panic) => format!("internal error: the session panicked ({})", crate::panic_text(&panic)),
            };
            tracing::warn!("rollout {} failed: {error}", s.id);
            if let Ok(mut st) = s.status.lock() {
                st.state = "failed".into();
                st.error = Some(error.clone());
            }
            StreamMessage::Error { detail: error }.send(&s.frames_tx);
        })?;
        Ok(session)
    }

    /// Sends a command to the session thread (ignored once it has ended).
    pub fn send(&self, cmd: Command) {
        if let Ok(tx) = self.commands.lock() {
            let _ = tx.send(cmd);
        }
    }

    /// Starts the simulation (first viewer, or an explicit request).
    pub fn start(&self) {
        if !self.started.swap(true, Ordering::SeqCst) {
            self.send(Command::Start);
        }
    }

    fn set_status(&self, f: impl FnOnce(&mut RolloutStatus)) {
        if let Ok(mut st) = self.status.lock() {
            f(&mut st);
        }
    }

    fn run(&self, mut env: ImitationEnv, mut inputs: SessionInputs, rx: Receiver<Command>) -> Result<()> {
        // Wait for the first viewer.
        loop {
            match rx.recv() {
                Ok(Command::Start) => break,
                Ok(Command::Stop) | Err(_) => return Ok(()),
                Ok(Command::Control(_)) => {}
            }
        }
        let spec = self.spec.lock().map_err(|_| anyhow::anyhow!("poisoned"))?.clone();
        let track = inputs.track.clone();
        let robot = inputs.robot.clone();
        let title = format!("{} {} {}", spec.robot, spec.motion, spec.policy);
        // The `.rrd` file holds the first episode; a live viewer (`--rerun-grpc`) gets every episode.
        let mut recorder = if spec.record {
            let path = self.recording_dir.join(format!("{}.rrd", self.id));
            let r = Recorder::new(&robot, Sink::File(&path), &title)?;
            *self.recording_path.lock().map_err(|_| anyhow::anyhow!("poisoned"))? = Some(path);
            self.set_status(|s| s.recording = true);
            Some(r)
        } else {
            None
        };
        let open_live = || {
            crate::recording::live_grpc_url().and_then(|url| match Recorder::new(&robot, Sink::Grpc(url), &title) {
                Ok(r) => Some(r),
                Err(e) => {
                    tracing::warn!("rollout {}: no live rerun stream: {e:#}", self.id);
                    None
                }
            })
        };
        let mut live = open_live();
        let mut obs = env.reset(track.clone(), 0, spec.seed)?.actor_obs;
        let mut speed = spec.speed;
        let mut paused = false;
        let mut pace = Pace::new(track.dt_s);
        self.set_status(|s| s.state = "running".into());
        loop {
            // Control messages between steps.
            // While paused or at the end of an episode, and until the next frame is due, the session waits on
            // its control channel, so that a message (a faster speed, a restart, a stop) takes effect at once.
            let mut restart_at: Option<usize> = None;
            loop {
                let idle = env.is_done() || paused;
                let wait = if idle { Some(IDLE_POLL) } else { pace.until_due(speed) };
                let cmd = match wait {
                    None => match rx.try_recv() {
                        Ok(c) => c,
                        Err(std::sync::mpsc::TryRecvError::Empty) => break,
                        Err(_) => return Ok(()),
                    },
                    Some(wait) => match rx.recv_timeout(wait.min(IDLE_POLL)) {
                        Ok(c) => c,
                        Err(std::sync::mpsc::RecvTimeoutError::Timeout) if idle => break,
                        Err(std::sync::mpsc::RecvTimeoutError::Timeout) => continue,
                        Err(_) => return Ok(()),
                    },
                };
                match cmd {
                    Command::Stop => return Ok(()),
                    Command::Start => {}
                    Command::Control(c) => {
                        let retime = matches!(c, Control::Speed { .. });
                        match self.apply(&mut env, &mut paused, &mut speed, &mut restart_at, c) {
                            Ok(()) if retime => pace.restart(),
                            Ok(()) => {}
                            Err(e) => {
                                StreamMessage::Error { detail: e }.send(&self.frames_tx);
                            }
                        }
                    }
                }
            }
            if let Some(frame) = restart_at {
                let frame = frame.min(track.len().saturating_sub(2));
                obs = env.reset(track.clone(), frame, spec.seed)?.actor_obs;
                if let Some(l) = live.take() {
                    l.finish()?;
                }
                live = open_live();
                pace.restart();
                self.set_status(|s| {
                    s.state = if paused { "paused".into() } else { "running".into() };
                    s.frame = frame;
                    s.metrics = None;
                });
            }
            if env.is_done() || paused {
                continue;
            }

            let u = inputs.policy.act(&obs);
            let out = env.step(&u)?;
            obs = out.actor_obs;
            let frame = out.info.frame;
            let world = env.world().ok_or_else(|| anyhow::anyhow!("no world"))?;
            let f = &track.frames[frame];
            let exe_root = world.root_pose();
            let q = world.q();
            let quat = |r: &nalgebra::UnitQuaternion<f64>| [r.w, r.i, r.j, r.k];
            let pos = |v: &nalgebra::Vector3<f64>| [v.x, v.y, v.z];
            let delta = env.config().delta;
            StreamMessage::Frame {
                t: frame as f64 * track.dt_s,
                frame,
                frames: track.len(),
                reference: PoseView {
                    root_pos: pos(&f.root_pose_world.translation.vector),
                    root_quat_wxyz: quat(&f.root_pose_world.rotation),
                    q: &f.q_rad,
                },
                exe: PoseView {
                    root_pos: pos(&exe_root.translation.vector),
                    root_quat_wxyz: quat(&exe_root.rotation),
                    q: &q,
                },
                q_des_minus_q_ref: &out.info.residual_rad,
                delta,
                noise_deg: env.config().eval_noise_deg,
                reward: out.reward,
                reward_terms: &out.terms,
                errors: &out.info.errors,
                wall_ms: unix_ms(),
            }
            .send(&self.frames_tx);
            for rec in recorder.iter().chain(live.iter()) {
                let executed = world.link_poses();
                rec.rollout_step(&robot, &track, frame, &executed, inputs.human.as_ref(), &out.terms, &out.info.errors)?;
            }
            self.set_status(|s| s.frame = frame);
            if out.done.is_some() {
                let report = env.report();
                if let Some(rec) = recorder.take() {
                    rec.finish()?;
                }
                if let Some(l) = live.take() {
                    l.finish()?;
                }
                self.set_status(|s| {
                    s.state = "done".into();
                    s.metrics = Some(report.clone());
                    s.recording = false;
                });
                StreamMessage::End { metrics: &report }.send(&self.frames_tx);
                continue;
            }
            pace.stepped(speed);
        }
    }

    fn apply(
        &self,
        env: &mut ImitationEnv,
        paused: &mut bool,
        speed: &mut f64,
        restart_at: &mut Option<usize>,
        c: Control,
    ) -> Result<(), String> {
        match c {
            Control::SetDelta { legs_deg, torso_deg, arms_deg } => {
                let d = Delta { legs_deg, torso_deg, arms_deg };
                env.set_delta(&d).map_err(|e| e.to_string())?;
                if let Ok(mut s) = self.spec.lock() {
                    s.delta = Some(d);
                }
            }
            Control::SetNoise { noise_deg } => {
                env.set_eval_noise_deg(noise_deg).map_err(|e| e.to_string())?;
            }
            Control::Pause => {
                *paused = true;
                self.set_status(|s| s.state = "paused".into());
            }
            Control::Resume => {
                *paused = false;
                self.set_status(|s| if s.state == "paused" { s.state = "running".into() });
            }
            Control::Seek { frame } => *restart_at = Some(frame),
            Control::Restart => *restart_at = Some(0),
            Control::Speed { speed: s } => {
                if !(s.is_finite() && (0.0..=100.0).contains(&s)) {
                    return Err(format!("speed must be between 0 and 100, got {s}"));
                }
                *speed = s;
            }
        }
        Ok(())
    }
}
