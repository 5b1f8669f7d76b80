//! The JSON shapes the API answers with (and the CLI prints with `--json`), one type each. They derive
//! OpenAPI schemas: `/api/openapi.json` is generated from these types, and the router tests check every answer
//! against its schema.
//!
//! Documents owned by the other crates (an evaluation report, a training config, a reference motion, ...)
//! appear as objects whose description names their Rust type; their fields are those types' serde shapes.

use std::collections::BTreeMap;
use std::path::Path;

use ictrl_learn::{EvalReport, Method, MetricsLine, PolicyConfig, TrainConfig};
use ictrl_motions::{ImportReport, MotionEntry, ReferenceMotion, RetargetReport};
use ictrl_robots::{JointGroup, Robot};
use ictrl_sim::env::{Delta, MetricsSummary, ObsVersion};
use serde::Serialize;
use utoipa::ToSchema;

/// Every error: `{error, detail}`. `error` is the kind (`bad_request`, `not_found`, `conflict`, `forbidden`,
/// `unprocessable`, `payload_too_large`, `too_many`, `corrupt`, `internal`), `detail` what was wrong.
#[derive(Debug, Serialize, ToSchema)]
pub struct ErrorBody {
    pub error: String,
    pub detail: String,
}

/// A robot as listed.
#[derive(Debug, Serialize, ToSchema)]
pub struct RobotSummary {
    pub name: String,
    pub display_name: String,
    pub dof: usize,
    pub mass_kg: f64,
    pub height_m: f64,
    /// Retargeting scale of the human motion to this robot.
    pub scale: f64,
    /// Actuated joint names per group (`legs`, `torso`, `arms`), in the policy's order.
    pub groups: BTreeMap<String, Vec<String>>,
    /// The paper's figures for the robot: `{dof, mass_kg, height_m}`.
    #[schema(value_type = Object)]
    pub paper: ictrl_robots::PaperFigures,
}

impl From<&Robot> for RobotSummary {
    fn from(robot: &Robot) -> Self {
        let groups = JointGroup::ALL
            .iter()
            .map(|g| (g.as_str().to_string(), robot.group_joints(*g).into_iter().map(str::to_string).collect()))
            .collect();
        Self {
            name: robot.name().to_string(),
            display_name: robot.config.display_name.clone(),
            dof: robot.dof(),
            mass_kg: robot.model.total_mass_kg(),
            height_m: robot.height_m(),
            scale: robot.config.scale,
            groups,
            paper: robot.config.paper.clone(),
        }
    }
}

/// One actuated joint with its limits and PD gains.
#[derive(Debug, Serialize, ToSchema)]
pub struct JointView {
    pub name: String,
    /// `legs`, `torso` or `arms`.
    pub group: String,
    pub lower_rad: f64,
    pub upper_rad: f64,
    pub effort_nm: f64,
    pub kp: f64,
    pub kd: f64,
}

/// A robot with its joints (in the order of every `q` the API streams), links and URDF.
#[derive(Debug, Serialize, ToSchema)]
pub struct RobotDetail {
    #[serde(flatten)]
    pub summary: RobotSummary,
    pub joints: Vec<JointView>,
    pub links: Vec<String>,
    pub default_q_rad: Vec<f64>,
    /// `/api/robots/{name}/files/{urdf file}`.
    pub urdf_url: String,
    pub torso_link: String,
    /// Left and right foot links.
    pub feet: [String; 2],
}

impl From<&Robot> for RobotDetail {
    fn from(robot: &Robot) -> Self {
        let joints = robot
            .model
            .joints
            .iter()
            .zip(&robot.gains)
            .map(|(j, g)| JointView {
                name: j.name.clone(),
                group: j.group.as_str().to_string(),
                lower_rad: j.lower_rad,
                upper_rad: j.upper_rad,
                effort_nm: j.effort_nm,
                kp: g.kp,
                kd: g.kd,
            })
            .collect();
        let urdf_file =
            Path::new(&robot.config.urdf).file_name().map(|f| f.to_string_lossy().into_owned()).unwrap_or_default();
        Self {
            summary: RobotSummary::from(robot),
            joints,
            links: robot.model.links.iter().map(|l| l.name.clone()).collect(),
            default_q_rad: robot.default_q_rad.clone(),
            urdf_url: format!("/api/robots/{}/files/{urdf_file}", robot.name()),
            torso_link: robot.config.torso_link.clone(),
            feet: [robot.config.left_foot.clone(), robot.config.right_foot.clone()],
        }
    }
}

/// A clip as listed.
#[derive(Debug, Serialize, ToSchema)]
pub struct MotionSummary {
    pub id: String,
    pub category: String,
    pub tags: Vec<String>,
    pub duration_s: f64,
    pub frames: usize,
    pub fps: f64,
    /// Descriptions of the motion in words.
    pub texts: Vec<String>,
    /// One of the user's own clips (deletable), not a shipped one.
    pub user: bool,
}

impl From<&MotionEntry> for MotionSummary {
    fn from(e: &MotionEntry) -> Self {
        Self {
            id: e.id.clone(),
            category: e.category.clone(),
            tags: e.tags.clone(),
            duration_s: e.duration_s,
            frames: e.frames,
            fps: e.fps,
            texts: e.texts.clone(),
            user: e.user,
        }
    }
}

/// A clip's whole manifest entry.
#[derive(Debug, Serialize, ToSchema)]
pub struct MotionDetail {
    #[serde(flatten)]
    pub summary: MotionSummary,
    pub cmu_description: String,
    /// `ictrl_motions::MotionStats`: what the clip does (speeds, height, contacts); null before it is computed.
    #[schema(value_type = Option<Object>)]
    pub stats: Option<ictrl_motions::MotionStats>,
    /// `ictrl_motions::ImportSettings`: how a user's file was read; null for shipped clips.
    #[schema(value_type = Option<Object>)]
    pub import: Option<ictrl_motions::ImportSettings>,
}

impl From<&MotionEntry> for MotionDetail {
    fn from(e: &MotionEntry) -> Self {
        Self {
            summary: MotionSummary::from(e),
            cmu_description: e.cmu_description.clone(),
            stats: e.stats.clone(),
            import: e.import.clone(),
        }
    }
}

/// A clip's human skeleton for previews, in the robot world frame (metres).
#[derive(Debug, Serialize, ToSchema)]
pub struct HumanPreview {
    pub fps: f64,
    pub joints: Vec<String>,
    /// Each joint's parent index; null for the root.
    pub parents: Vec<Option<usize>>,
    /// Per frame, per joint: `[x, y, z]`.
    pub frames: Vec<Vec<[f64; 3]>>,
}

/// A clip's reference on a robot with its retargeting quality report.
#[derive(Debug, Serialize, ToSchema)]
pub struct ReferenceView<'a> {
    /// `ictrl_motions::ReferenceMotion`: per frame root pose, joint angles and link positions.
    #[schema(value_type = Object)]
    pub reference: &'a ReferenceMotion,
    /// `ictrl_motions::RetargetReport`: limb errors, joint limit violations, foot penetration,
    /// contacts.
    #[schema(value_type = Object)]
    pub report: &'a RetargetReport,
}

/// The retargeting quality report of a clip on a robot, without the reference.
#[derive(Debug, Serialize, ToSchema)]
pub struct ReferenceReport<'a> {
    pub robot: String,
    pub motion: String,
    /// `ictrl_motions::RetargetReport`.
    #[schema(value_type = Object)]
    pub report: &'a RetargetReport,
}

/// A user's clip as listed, with what it does.
#[derive(Debug, Serialize, ToSchema)]
pub struct AddedMotion {
    #[serde(flatten)]
    pub summary: MotionSummary,
    /// `ictrl_motions::MotionStats`.
    #[schema(value_type = Option<Object>)]
    pub stats: Option<ictrl_motions::MotionStats>,
}

/// A BVH file added to the user's motions.
#[derive(Debug, Serialize, ToSchema)]
pub struct MotionAdded {
    pub motion: AddedMotion,
    /// `ictrl_motions::ImportReport`: the settings used and what was detected.
    #[schema(value_type = Object)]
    pub import: ImportReport,
}

/// A user's clip removed.
#[derive(Debug, Serialize, ToSchema)]
pub struct MotionRemoved {
    pub removed: String,
}

/// A rollout or job just created.
#[derive(Debug, Serialize, ToSchema)]
pub struct Created {
    pub id: String,
}

/// A rollout session: what it plays and where it is.
#[derive(Debug, Serialize, ToSchema)]
pub struct RolloutView {
    pub id: String,
    pub spec: crate::rollouts::RolloutSpec,
    pub status: crate::rollouts::RolloutStatus,
}

/// The means of one noise level of an evaluation report, flat, for listings.
#[derive(Debug, Serialize, ToSchema)]
pub struct EvalSummary {
    /// `ictrl_sim::env::MetricsSummary`: `living_rate`, `success_rate`, `style_dist_m`, `root_pos_dist_m`,
    /// `root_rot_dist_deg`, `root_ahead_m`, `root_left_m`, `reward_mean`, `rollouts`.
    #[serde(flatten)]
    #[schema(value_type = Object)]
    pub mean: MetricsSummary,
    pub noise_deg: f64,
    /// How many motions the level evaluated.
    pub motions: usize,
    /// The report's file in the checkpoint folder.
    pub file: String,
}

/// A checkpoint folder holding a policy, as listed.
#[derive(Debug, Serialize, ToSchema)]
pub struct CheckpointSummary {
    pub id: String,
    pub robot: String,
    pub motions: Vec<String>,
    pub iteration: u64,
    pub env_steps: u64,
    /// The δ the policy was trained with (`{legs_deg, torso_deg, arms_deg}`, null = unbounded).
    #[schema(value_type = Object)]
    pub delta: Delta,
    /// When its policy was written (RFC 3339).
    pub created: Option<String>,
    /// A training run (it has `latest.json`), so it can be resumed.
    pub run: bool,
    /// A shipped checkpoint (it has a README.md); the API does not delete those.
    pub shipped: bool,
    /// The robot's library policy, `<robot>-library`.
    pub library: bool,
    /// How it was trained: `ictrl` (a bounded residual), `deepmimic` or `amp` (baselines that output the PD targets).
    #[schema(value_type = String)]
    pub method: Method,
    /// The observation layout the policy reads (`v1`, `v2`).
    #[schema(value_type = String)]
    pub observation: ObsVersion,
    /// The job training into it now.
    pub training_job: Option<String>,
    /// The newest evaluation report at σ = 0 (or its first level).
    pub eval: Option<EvalSummary>,
}

/// One evaluation report of a checkpoint.
#[derive(Debug, Serialize, ToSchema)]
pub struct EvalEntry {
    pub file: String,
    pub summary: Option<EvalSummary>,
    /// `ictrl_learn::EvalReport`: per noise level, per motion and overall means.
    #[schema(value_type = Object)]
    pub report: EvalReport,
}

/// How far a checkpoint's training has come.
#[derive(Debug, Serialize, ToSchema)]
pub struct TrainingProgress {
    pub metrics_lines: usize,
    /// The last line of `metrics.jsonl` (`ictrl_learn::MetricsLine`).
    #[schema(value_type = Option<Object>)]
    pub last: Option<MetricsLine>,
}

/// One checkpoint with everything saved beside its policy.
#[derive(Debug, Serialize, ToSchema)]
pub struct CheckpointDetail {
    #[serde(flatten)]
    pub summary: CheckpointSummary,
    /// `ictrl_learn::PolicyConfig`: joints, network, δ, observation and the physics it was trained in.
    #[schema(value_type = Object)]
    pub policy: PolicyConfig,
    /// `ictrl_learn::TrainConfig`: the whole training config; null when the folder has none.
    #[schema(value_type = Option<Object>)]
    pub config: Option<TrainConfig>,
    /// Newest first.
    pub evals: Vec<EvalEntry>,
    pub training: TrainingProgress,
    pub readme: Option<String>,
}

/// A job just started: its id and the checkpoint it writes or evaluates.
#[derive(Debug, Serialize, ToSchema)]
pub struct JobCreated {
    pub id: String,
    pub checkpoint: Option<String>,
}

/// A job asked to stop, and its state then.
#[derive(Debug, Serialize, ToSchema)]
pub struct JobCancelled {
    pub id: String,
    pub state: crate::jobs::JobState,
}
