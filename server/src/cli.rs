//! Command-line interface definition.

use std::path::PathBuf;

use clap::{Args, Parser, Subcommand};
use ictrl_robots::{Dynamics, SolverSettings};

/// I-CTRL: humanoid robots imitating human motion with bounded residual reinforcement learning.
#[derive(Debug, Parser)]
#[command(name = "ictrl", version, about)]
pub struct Cli {
    /// Data directory with robots/ and motions/ (default: $ICTRL_DATA, else ../shared).
    #[arg(long, global = true, value_name = "DIR")]
    pub data: Option<PathBuf>,
    /// Folder of your own motions, added with `ictrl motions add` or in the browser (default:
    /// $ICTRL_USER_MOTIONS, else $XDG_DATA_HOME/ictrl/motions, else ~/.local/share/ictrl/motions).
    #[arg(long, global = true, value_name = "DIR")]
    pub user_motions: Option<PathBuf>,
    #[command(subcommand)]
    pub command: Option<Command>,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Serve the web app and the API (the default when no command is given).
    Serve(ServeArgs),
    /// List the robots.
    Robots {
        /// Print JSON.
        #[arg(long)]
        json: bool,
    },
    /// List the motion library (searched by text, filtered by category), or add and remove your own clips.
    Motions(MotionsArgs),
    /// Retarget a clip onto a robot and report its quality.
    Retarget {
        #[arg(long)]
        robot: String,
        #[arg(long)]
        motion: String,
        /// Write the reference motion as JSON (format: motions/src/retarget/reference.rs).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Write a rerun recording of the robot reference beside the human skeleton.
        #[arg(long)]
        rrd: Option<PathBuf>,
        #[arg(long)]
        json: bool,
    },
    /// Play one evaluation episode of a policy on a motion and report the DESIGN.md §9 metrics.
    Rollout(RolloutArgs),
    /// Record one episode of a policy on a motion as a rerun `.rrd` file.
    Record {
        #[command(flatten)]
        rollout: RolloutArgs,
        /// The `.rrd` file to write.
        #[arg(long)]
        out: PathBuf,
    },
    /// Train a policy with PPO and the automatic priority scheduler (checkpoints, resumable).
    Train(TrainArgs),
    /// Copy a run's latest policy, training config and metrics into a new folder (a checkpoint to ship).
    Export {
        /// The run directory (of `ictrl train` or a job).
        #[arg(long)]
        run: PathBuf,
        /// The new checkpoint folder, e.g. checkpoints/bruce-walk.
        #[arg(long)]
        out: PathBuf,
    },
    /// Evaluate a checkpoint or the zero-residual baseline (DESIGN.md §9 metrics).
    Eval(EvalArgs),
    /// Hold a robot's default pose under PD on flat ground and report whether it stays up.
    Stand(StandArgs),
    /// Benchmarks (figures printed, never asserted).
    #[command(subcommand)]
    Bench(BenchCommand),
}

#[derive(Debug, Args)]
#[command(args_conflicts_with_subcommands = true)]
pub struct MotionsArgs {
    #[command(subcommand)]
    pub action: Option<MotionsAction>,
    /// Words to look for in the descriptions (ranked by matched words).
    #[arg(long)]
    pub search: Option<String>,
    #[arg(long)]
    pub category: Option<String>,
    /// Only your own clips.
    #[arg(long)]
    pub user: bool,
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Subcommand)]
pub enum MotionsAction {
    /// Add a BVH file to your motions (naming, up axis, unit and T-pose frame detected), then retarget it onto
    /// every robot and report the quality.
    Add {
        /// The BVH file.
        file: PathBuf,
        /// A description, searched like the shipped clips' texts.
        #[arg(long)]
        text: Option<String>,
        /// Category, e.g. walk, run, dance (default: user).
        #[arg(long)]
        category: Option<String>,
        /// Metres per file length unit, instead of the detected one (e.g. 0.01 for centimetres).
        #[arg(long)]
        unit_m: Option<f64>,
        /// The file's up axis, instead of the detected one: x, y, z, -x, -y or -z.
        #[arg(long)]
        up: Option<String>,
        /// Whether frame 0 is a T-pose to drop, instead of detecting it.
        #[arg(long)]
        skip_first_frame: Option<bool>,
        /// Add it without retargeting now (it is retargeted on first use).
        #[arg(long)]
        no_retarget: bool,
        #[arg(long)]
        json: bool,
    },
    /// Remove one of your own clips (shipped clips cannot be removed).
    Remove {
        id: String,
    },
}

#[derive(Debug, Args, Clone)]
pub struct ServeArgs {
    /// Address to listen on; loopback unless you say otherwise.
    #[arg(long, default_value = "127.0.0.1:8080")]
    pub addr: std::net::SocketAddr,
    /// Folder of checkpoints (default: checkpoints/ of the checkout).
    #[arg(long)]
    pub checkpoints: Option<PathBuf>,
    /// Folder of the browser client (default: web/ of the checkout).
    #[arg(long)]
    pub web: Option<PathBuf>,
    /// Folder for rollout recordings (default: a temporary folder).
    #[arg(long)]
    pub recordings: Option<PathBuf>,
    /// Also stream every rollout live to a rerun viewer over gRPC (default URL: a local `rerun`).
    #[arg(long, value_name = "URL", num_args = 0..=1, default_missing_value = crate::recording::DEFAULT_GRPC_URL)]
    pub rerun_grpc: Option<String>,
}

impl Default for ServeArgs {
    fn default() -> Self {
        Self {
            addr: std::net::SocketAddr::from(([127, 0, 0, 1], 8080)),
            checkpoints: None,
            web: None,
            recordings: None,
            rerun_grpc: None,
        }
    }
}

/// δ per joint group, in degrees (`inf` for unbounded); paper defaults 30/30/10.
#[derive(Debug, Args, Clone, Default)]
pub struct DeltaArgs {
    #[arg(long)]
    pub delta_legs: Option<f64>,
    #[arg(long)]
    pub delta_torso: Option<f64>,
    #[arg(long)]
    pub delta_arms: Option<f64>,
}

#[derive(Debug, Args)]
pub struct RolloutArgs {
    #[arg(long)]
    pub robot: String,
    #[arg(long)]
    pub motion: String,
    /// `zero` (the reference tracked by PD alone) or a checkpoint directory.
    #[arg(long, default_value = "zero")]
    pub policy: String,
    #[command(flatten)]
    pub delta: DeltaArgs,
    /// σ of the Gaussian noise on q_ref, degrees.
    #[arg(long, default_value_t = 0.0)]
    pub noise_deg: f64,
    #[arg(long, default_value = "flat", value_parser = crate::commands::rollout::parse_terrain)]
    pub terrain: ictrl_sim::env::TerrainKind,
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    #[arg(long)]
    pub json: bool,
}

/// Which motions: a list, a category or all.
#[derive(Debug, Args, Clone)]
pub struct MotionSelection {
    /// Comma-separated motion ids.
    #[arg(long, conflicts_with_all = ["category", "all"])]
    pub motions: Option<String>,
    #[arg(long, conflicts_with = "all")]
    pub category: Option<String>,
    #[arg(long)]
    pub all: bool,
    /// Comma-separated motion ids left out of the selection (e.g. a held-out split).
    #[arg(long)]
    pub exclude: Option<String>,
}

#[derive(Debug, Args)]
pub struct TrainArgs {
    #[arg(long)]
    pub robot: String,
    #[command(flatten)]
    pub motions: MotionSelection,
    /// What to train: `ictrl` (the bounded residual), the `deepmimic` baseline (the policy outputs PD
    /// targets, DeepMimic's reward, random start frames) or the `amp` baseline (PD targets, a discriminator's
    /// style reward with a task reward that follows the root, random start frames); kept on --resume.
    #[arg(long, default_value = "ictrl", value_parser = parse_method)]
    pub method: ictrl_learn::Method,
    /// Wall-clock budget of this call (with --steps too: whichever comes first).
    #[arg(long)]
    pub minutes: Option<f64>,
    /// Budget in environment steps (total over the run, including resumed calls).
    #[arg(long)]
    pub steps: Option<u64>,
    /// Run directory (checkpoints, metrics.jsonl, config.json).
    #[arg(long)]
    pub out: PathBuf,
    /// Continue the run in --out.
    #[arg(long)]
    pub resume: bool,
    /// Train without domain randomization.
    #[arg(long)]
    pub no_dr: bool,
    /// The critic sees what the actor sees instead of privileged state (a new run's setting, kept on
    /// --resume).
    #[arg(long)]
    pub no_privileged_critic: bool,
    #[arg(long, default_value = "flat", value_parser = crate::commands::rollout::parse_terrain)]
    pub terrain: ictrl_sim::env::TerrainKind,
    #[command(flatten)]
    pub delta: DeltaArgs,
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Fraction of episodes started at a random frame instead of the APS clip start (0..1, default 0; on
    /// --resume the run's own value unless given).
    #[arg(long)]
    pub rsi: Option<f64>,
    /// Adapt the learning rate to keep each update's KL near this (rsl_rl's rule; default 0.01, the
    /// project's recipe; 0: a constant learning rate; on --resume the run's own setting unless given).
    #[arg(long)]
    pub desired_kl: Option<f64>,
    /// Reference noise during training: every episode draws σ uniformly from [0, X] degrees for the Gaussian
    /// noise on q_ref (the noise of `eval --noise-deg`). Default 0; on --resume the run's own value unless
    /// given.
    #[arg(long, value_name = "X")]
    pub ref_noise_deg: Option<f64>,
    /// End training episodes when the root strays more than the success radius (0.5 m × robot scale) from
    /// the reference, so that reaching a clip's end means tracking it. Alone or `true`: on; `false`: off
    /// (default for a new run). On --resume the run's own unless given; given, it changes the rule from the
    /// resumed iteration on (a fine-tuning stage for a policy that lives but drifts).
    #[arg(long, value_name = "BOOL", num_args = 0..=1, default_missing_value = "true")]
    pub end_on_root_deviation: Option<bool>,
    /// With --end-on-root-deviation: the distance that ends an episode, in success radii (default 1; e.g. 2
    /// ends only episodes that stray twice as far, a looser rule for a policy that drifts far). On --resume
    /// the run's own unless given.
    #[arg(long, value_name = "F")]
    pub root_deviation_factor: Option<f64>,
    /// true: after a failed episode the environment draws its next motion by the scheduler's priorities
    /// (each recomputed as 1 − N/max N at every completion) instead of retrying the same clip, the paper's
    /// rule, under which the environments gather on the motions not yet completed. Default true for a
    /// new run (the recipe's); on --resume the run's own unless given.
    #[arg(long, value_name = "BOOL")]
    pub aps_redraw: Option<bool>,
    /// Complete checkpoints kept in the run directory (default 2).
    #[arg(long)]
    pub keep_checkpoints: Option<usize>,
    /// Write a checkpoint every this many iterations (default 10; also at the end and on Ctrl-C).
    #[arg(long)]
    pub checkpoint_every: Option<u64>,
    /// Parallel environments (default 32; a new run's setting, kept on --resume).
    #[arg(long)]
    pub envs: Option<usize>,
    /// Steps per environment per iteration (default 64; a new run's setting, kept on --resume).
    #[arg(long)]
    pub num_steps: Option<usize>,
    /// PPO epochs over each batch (default 2, the recipe's; a new run's setting, kept on --resume).
    #[arg(long)]
    pub update_epochs: Option<usize>,
    /// Minibatches per epoch (default 4; a new run's setting, kept on --resume).
    #[arg(long)]
    pub num_minibatches: Option<usize>,
    /// Environments stepped together through a rollout, group after group (default 8, the recipe's, which
    /// keeps a group's worlds in the core's cache; 0: all at once, every step). On --resume the run's own
    /// unless given; given, from the resumed iteration on.
    #[arg(long, value_name = "N")]
    pub env_group: Option<usize>,
    /// Adam's learning rate, or the starting one with --desired-kl (default 3e-4; a new run's setting, kept
    /// on --resume).
    #[arg(long)]
    pub learning_rate: Option<f64>,
    /// Hidden layers of the actor and of the critic (default 8; a new run's setting, kept on --resume).
    #[arg(long)]
    pub hidden_layers: Option<usize>,
    /// Units per hidden layer (default 256; a new run's setting, kept on --resume).
    #[arg(long)]
    pub hidden_size: Option<usize>,
    /// The policy's initial log σ (default -1, the project's recipe; a new run's setting, kept on --resume).
    #[arg(long, allow_negative_numbers = true)]
    pub init_log_std: Option<f64>,
    /// A reward weight replacing the method's default, by the term's key, e.g. `--reward contact_penalty=1`
    /// for the paper's contact penalty (the recipe's is 0; an exponential term's ω, a penalty's λ;
    /// repeatable). On --resume the run keeps its own weights but those given, which change from the resumed
    /// iteration on (a fine-tuning stage, e.g. `--reward root_follow=0.5` to reward keeping up with the
    /// reference's root).
    #[arg(long = "reward", value_name = "KEY=WEIGHT", value_parser = parse_reward_weight)]
    pub reward_weights: Vec<(String, f64)>,
}

fn parse_reward_weight(text: &str) -> Result<(String, f64), String> {
    let (key, w) = text.split_once('=').ok_or_else(|| format!("'{text}' is not KEY=WEIGHT"))?;
    let w: f64 = w.trim().parse().map_err(|_| format!("reward weight '{w}' of {key} is not a number"))?;
    Ok((key.trim().to_string(), w))
}

fn parse_method(text: &str) -> Result<ictrl_learn::Method, String> {
    serde_json::from_value(serde_json::Value::String(text.to_string()))
        .map_err(|_| format!("unknown method '{text}': ictrl, deepmimic or amp"))
}

/// The flags of `ictrl train` as the options every front end shares (the motion selection aside).
impl TryFrom<&TrainArgs> for ictrl_learn::TrainOptions {
    type Error = anyhow::Error;

    fn try_from(a: &TrainArgs) -> anyhow::Result<Self> {
        Ok(Self {
            robot: a.robot.clone(),
            method: a.method,
            minutes: a.minutes,
            steps: a.steps,
            delta: a.delta.delta()?,
            dr: !a.no_dr,
            privileged_critic: !a.no_privileged_critic,
            terrain: a.terrain,
            seed: a.seed,
            envs: a.envs,
            num_steps: a.num_steps,
            update_epochs: a.update_epochs,
            num_minibatches: a.num_minibatches,
            learning_rate: a.learning_rate,
            hidden_layers: a.hidden_layers,
            hidden_size: a.hidden_size,
            init_log_std: a.init_log_std,
            checkpoint_every: a.checkpoint_every,
            keep_checkpoints: a.keep_checkpoints,
            rsi: a.rsi,
            desired_kl: a.desired_kl,
            ref_noise_deg: a.ref_noise_deg,
            end_on_root_deviation: a.end_on_root_deviation,
            root_deviation_factor: a.root_deviation_factor,
            aps_redraw: a.aps_redraw,
            reward_weights: a.reward_weights.iter().cloned().collect(),
            env_group: a.env_group,
        })
    }
}

#[derive(Debug, Args)]
pub struct EvalArgs {
    /// Checkpoint directory to evaluate.
    #[arg(long, conflicts_with = "baseline")]
    pub checkpoint: Option<PathBuf>,
    /// `zero`: the reference tracked by PD alone.
    #[arg(long)]
    pub baseline: Option<String>,
    #[arg(long)]
    pub robot: String,
    #[command(flatten)]
    pub motions: MotionSelection,
    /// Comma-separated σ values in degrees.
    #[arg(long, default_value = "0")]
    pub noise_deg: String,
    /// Episodes per motion and noise level.
    #[arg(long, default_value_t = 1)]
    pub episodes: usize,
    #[command(flatten)]
    pub delta: DeltaArgs,
    #[arg(long, default_value = "flat", value_parser = crate::commands::rollout::parse_terrain)]
    pub terrain: ictrl_sim::env::TerrainKind,
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Physics solver settings for every episode instead of the checkpoint's (or, for a baseline, the
    /// robot's), e.g. a baseline in the physics a checkpoint was trained in; one not given is the robot's.
    #[command(flatten)]
    pub solver: SolverArgs,
    /// Also write the report to this JSON file.
    #[arg(long)]
    pub out: Option<PathBuf>,
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Args)]
pub struct StandArgs {
    #[arg(long)]
    pub robot: String,
    /// Simulated seconds.
    #[arg(long, default_value_t = 10.0)]
    pub seconds: f64,
    #[command(flatten)]
    pub solver: SolverArgs,
    #[arg(long)]
    pub json: bool,
}

/// Replacements for the robot's physics solver settings (to measure what a setting costs and whether the
/// robot still stands with it).
#[derive(Debug, Clone, Default, Args)]
pub struct SolverArgs {
    /// rapier substeps per 120 Hz physics step, instead of the robot's.
    #[arg(long)]
    pub solver_iterations: Option<usize>,
    /// Gauss-Seidel iterations per substep, instead of the robot's.
    #[arg(long)]
    pub pgs_iterations: Option<usize>,
    /// How the multibody's dynamics are computed, instead of the robot's: rapier (released rapier's), crb
    /// (composite-rigid-body mass matrix), crb_explicit (and explicit Coriolis terms), fast (and one solve per
    /// contact link), implicit_pd (and the PD actuators as implicit joint springs where clear of their effort
    /// limit, links far above the ground out of collision detection, the mass matrix factorised along the
    /// kinematic tree); see README, "Physics speed".
    #[arg(long)]
    pub dynamics: Option<Dynamics>,
    /// How far apart two colliders may be for their contact to stay in the solver, in metres (default the
    /// robot's, 0.015; policies trained before the setting existed play at rapier's 0.02)
    #[arg(long)]
    pub prediction_distance_m: Option<f64>,
}

impl SolverArgs {
    /// `base` with the settings given here replaced, checked; `None` when none are given.
    pub fn over(&self, base: SolverSettings) -> anyhow::Result<Option<SolverSettings>> {
        if self.solver_iterations.is_none()
            && self.pgs_iterations.is_none()
            && self.dynamics.is_none()
            && self.prediction_distance_m.is_none()
        {
            return Ok(None);
        }
        let s = SolverSettings {
            solver_iterations: self.solver_iterations.unwrap_or(base.solver_iterations),
            pgs_iterations: self.pgs_iterations.unwrap_or(base.pgs_iterations),
            dynamics: self.dynamics.unwrap_or(base.dynamics),
            prediction_distance_m: self.prediction_distance_m.unwrap_or(base.prediction_distance_m),
        };
        s.validate().map_err(|e| anyhow::anyhow!("--{}", e.replace('_', "-")))?;
        Ok(Some(s))
    }
}

#[derive(Debug, Subcommand)]
pub enum BenchCommand {
    /// Retarget the whole library onto a robot on one core: frames per second.
    Retarget {
        #[arg(long)]
        robot: String,
        #[arg(long)]
        json: bool,
    },
    /// Environment steps per second (physics, observations, rewards, resets) on all cores.
    Env {
        #[arg(long)]
        robot: String,
        /// Motion to track (default: the first straight walk).
        #[arg(long, default_value = "cmu_07_01")]
        motion: String,
        #[arg(long, default_value_t = 2)]
        envs: usize,
        #[arg(long, default_value_t = 5.0)]
        seconds: f64,
        #[command(flatten)]
        solver: SolverArgs,
        #[arg(long, value_enum, default_value_t = Multibody::Patched)]
        multibody: Multibody,
        #[arg(long)]
        json: bool,
    },
    /// Inference speed of a checkpoint's policy: batch-1 latency and batched throughput.
    Policy {
        /// A run, checkpoint or policy directory.
        #[arg(long)]
        checkpoint: PathBuf,
        /// Observations per call of the throughput measurement (a rollout's worth of environments)
        #[arg(long, default_value_t = ictrl_learn::BENCH_BATCH)]
        batch: usize,
        #[arg(long)]
        json: bool,
    },
    /// Load check of the server: N WebSocket rollout viewers at 60 Hz while a training job runs.
    Viewers(ViewersArgs),
    /// Training throughput of the default PPO recipe: K iterations from scratch with every epoch run (no KL
    /// early stop), against the same environments stepped by the same policy without learning.
    Train {
        #[arg(long)]
        robot: String,
        /// Motions to train on, comma-separated (default: the first straight walk).
        #[arg(long, default_value = "cmu_07_01")]
        motions: String,
        /// Parallel environments (default: the recipe's 32).
        #[arg(long)]
        envs: Option<usize>,
        /// PPO iterations (the first two are not counted).
        #[arg(long, default_value_t = 12)]
        iterations: usize,
        /// Epochs over each batch (default: the recipe's 2).
        #[arg(long)]
        update_epochs: Option<usize>,
        /// Minibatches per epoch (default: the recipe's 4).
        #[arg(long)]
        num_minibatches: Option<usize>,
        /// Environments stepped together through a rollout (default: the recipe's 8; 0: all at once).
        #[arg(long)]
        env_group: Option<usize>,
        #[arg(long)]
        json: bool,
    },
    /// Physics steps per second of standing robots, stepped in parallel on all cores.
    Sim {
        #[arg(long)]
        robot: String,
        /// Number of worlds.
        #[arg(long, default_value_t = 1)]
        envs: usize,
        /// Wall-clock seconds to run (each variant, with `--multibody compare`).
        #[arg(long, default_value_t = 5.0)]
        seconds: f64,
        /// Exactly this many physics steps per world (each variant) instead of `--seconds`: the same work
        /// for every build and whatever else runs (scripts/instructions-per-step counts instructions so).
        #[arg(long)]
        steps: Option<u64>,
        #[command(flatten)]
        solver: SolverArgs,
        #[arg(long, value_enum, default_value_t = Multibody::Patched)]
        multibody: Multibody,
        #[arg(long)]
        json: bool,
    },
}

/// Which multibody code of rapier a physics benchmark runs: our patch's bit-identical fast paths or released
/// rapier's code for the same arithmetic (both give bit-identical physics under any `--dynamics`; released
/// rapier itself is `--dynamics rapier --multibody released`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Multibody {
    /// Our rapier patch's fast paths (the default everywhere): the mass matrix over each link's ancestors'
    /// columns only, no solve for joint-limit rows that cannot act.
    Patched,
    /// Released rapier 0.36.1's code for the same arithmetic.
    Released,
    /// Both, alternating in one run, and their ratio.
    Compare,
}

#[derive(Debug, Args)]
pub struct ViewersArgs {
    #[arg(long, default_value = "bruce")]
    pub robot: String,
    #[arg(long, default_value = "cmu_07_01")]
    pub motion: String,
    /// `zero` or a checkpoint directory.
    #[arg(long, default_value = "zero")]
    pub policy: String,
    /// Concurrent WebSocket viewers, one rollout each.
    #[arg(long, default_value_t = 32)]
    pub viewers: usize,
    /// Wall-clock seconds of watching.
    #[arg(long, default_value_t = 20.0)]
    pub seconds: f64,
    /// Do not run a training job meanwhile.
    #[arg(long)]
    pub no_train: bool,
    /// Soak mode: meanwhile create and delete rollouts, send malformed HTTP requests and WebSocket messages,
    /// and follow the process's memory (e.g. `--seconds 600 --churn` for a 10-minute soak).
    #[arg(long)]
    pub churn: bool,
    #[arg(long)]
    pub json: bool,
}

#[cfg(test)]
mod tests {
    use super::*;

    fn end_on_root_deviation(extra: &[&str]) -> Result<Option<bool>, clap::Error> {
        let args = ["ictrl", "train", "--robot", "bruce", "--out", "run", "--steps", "64"].iter().chain(extra);
        match Cli::try_parse_from(args)?.command {
            Some(Command::Train(t)) => Ok(t.end_on_root_deviation),
            other => panic!("not a train command: {other:?}"),
        }
    }

    /// The flag alone turns the rule on, `true`/`false` say it outright, and leaving it out lets a resumed
    /// run keep its own (a new one: off).
    #[test]
    fn end_on_root_deviation_reads_alone_with_a_value_or_not_at_all() {
        assert_eq!(end_on_root_deviation(&[]).unwrap(), None);
        assert_eq!(end_on_root_deviation(&["--end-on-root-deviation"]).unwrap(), Some(true));
        assert_eq!(end_on_root_deviation(&["--end-on-root-deviation", "--envs", "8"]).unwrap(), Some(true));
        assert_eq!(end_on_root_deviation(&["--end-on-root-deviation", "false"]).unwrap(), Some(false));
        assert_eq!(end_on_root_deviation(&["--end-on-root-deviation=true"]).unwrap(), Some(true));
        let err = end_on_root_deviation(&["--end-on-root-deviation", "maybe"]).unwrap_err();
        assert!(err.to_string().contains("maybe"), "{err}");
    }
}
