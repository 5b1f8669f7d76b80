//! rerun recordings of rollouts: both robots (reference and executed, in separate entity trees) as meshes
//! where the URDF has STL meshes plus the kinematic tree as link-to-link lines, the human skeleton, and
//! scalar time series of every reward term and error.
//!
//! Entities: `reference/…` and `executed/…` (`links/<link>` transforms with `visual_<k>` meshes below,
//! `skeleton` lines), `human/skeleton`, `scalars/reward/<term>`, `scalars/errors/<name>`. Timelines: `frame`
//! (policy step) and `time` (seconds).

use std::path::Path;
use std::sync::OnceLock;

use anyhow::{Context, Result};
use ictrl_robots::Robot;
use ictrl_motions::HumanMotion;
use ictrl_sim::env::{RewardTerms, StepErrors, Track};
use nalgebra::{Isometry3, Vector3};
use rerun::RecordingStream;

/// Logs one rollout.
pub struct Recorder {
    rec: RecordingStream,
    /// (parent, child) link index pairs of the kinematic tree.
    bones: Vec<(usize, usize)>,
    link_names: Vec<String>,
}

/// Where a recording goes.
pub enum Sink<'a> {
    File(&'a Path),
    /// A rerun viewer's gRPC proxy, e.g. [`DEFAULT_GRPC_URL`] (what `rerun` listens on by default).
    Grpc(&'a str),
}

/// The gRPC address of a local rerun viewer started with `rerun`.
pub const DEFAULT_GRPC_URL: &str = "rerun+http://127.0.0.1:9876/proxy";

static LIVE_GRPC: OnceLock<String> = OnceLock::new();

/// Makes every rollout also stream live to the rerun viewer at `url` (`ictrl serve --rerun-grpc`).
pub fn enable_live_grpc(url: &str) -> Result<()> {
    if !url.starts_with("rerun+http://") && !url.starts_with("rerun+https://") {
        anyhow::bail!("--rerun-grpc expects a URL like {DEFAULT_GRPC_URL}, got '{url}'");
    }
    let _ = LIVE_GRPC.set(url.to_string());
    tracing::info!("rollouts stream live to the rerun viewer at {url}");
    Ok(())
}

/// The live viewer rollouts stream to, if `--rerun-grpc` was given.
pub fn live_grpc_url() -> Option<&'static str> {
    LIVE_GRPC.get().map(String::as_str)
}

impl Recorder {
    /// Starts a recording of `robot` and logs the static parts (meshes).
    pub fn new(robot: &Robot, sink: Sink<'_>, title: &str) -> Result<Self> {
        let rec = match sink {
            Sink::File(path) => rerun::RecordingStreamBuilder::new("ictrl")
                .recording_name(title)
                .save(path)
                .with_context(|| format!("creating {}", path.display()))?,
            Sink::Grpc(url) => rerun::RecordingStreamBuilder::new("ictrl")
                .recording_name(title)
                .connect_grpc_opts(url)
                .with_context(|| format!("connecting to the rerun viewer at {url}"))?,
        };
        let model = &robot.model;
        let urdf_dir = robot.urdf_dir();
        for tree in ["reference", "executed"] {
            for link in &model.links {
                for (k, v) in link.visuals.iter().enumerate() {
                    let is_stl = v.filename.to_ascii_lowercase().ends_with(".stl");
                    if !is_stl {
                        continue;
                    }
                    let path = urdf_dir.join(&v.filename);
                    let Ok(asset) = rerun::Asset3D::from_file_path(&path) else { continue };
                    let entity = format!("{tree}/links/{}/visual_{k}", link.name);
                    let asset = if tree == "reference" {
                        asset.with_albedo_factor(rerun::Rgba32::from_unmultiplied_rgba(120, 170, 255, 110))
                    } else {
                        asset
                    };
                    rec.log_static(entity.as_str(), &transform(&v.origin).with_scale(v.scale.map(|s| s as f32)))?;
                    rec.log_static(entity.as_str(), &asset)?;
                }
            }
        }
        let bones = model.links.iter().enumerate().filter_map(|(i, l)| l.parent.map(|p| (p, i))).collect();
        let link_names = model.links.iter().map(|l| l.name.clone()).collect();
        Ok(Self { rec, bones, link_names })
    }

    /// Logs one frame of both robots (link poses from forward kinematics), the human and the scalars.
    #[allow(clippy::too_many_arguments)]
    pub fn frame(
        &self,
        frame: usize,
        time_s: f64,
        reference: &[Isometry3<f64>],
        executed: &[Isometry3<f64>],
        human: Option<(&[Vector3<f64>], &[Option<usize>])>,
        terms: &RewardTerms,
        errors: &StepErrors,
    ) -> Result<()> {
        let rec = &self.rec;
        rec.set_time_sequence("frame", frame as i64);
        rec.set_duration_secs("time", time_s);
        for (tree, poses, color) in
            [("reference", reference, [120u8, 170, 255, 200]), ("executed", executed, [255u8, 140, 60, 255])]
        {
            if poses.is_empty() {
                continue;
            }
            for (name, pose) in self.link_names.iter().zip(poses) {
                rec.log(format!("{tree}/links/{name}"), &transform(pose))?;
            }
            let strips: Vec<[[f32; 3]; 2]> =
                self.bones.iter().map(|&(p, c)| [point(&poses[p].translation.vector), point(&poses[c].translation.vector)]).collect();
            rec.log(
                format!("{tree}/skeleton"),
                &rerun::LineStrips3D::new(strips)
                    .with_colors([rerun::Color::from_unmultiplied_rgba(color[0], color[1], color[2], color[3])])
                    .with_radii([0.006f32]),
            )?;
        }
        if let Some((positions, parents)) = human {
            let strips: Vec<[[f32; 3]; 2]> = parents
                .iter()
                .enumerate()
                .filter_map(|(i, p)| p.map(|p| [point(&positions[p]), point(&positions[i])]))
                .collect();
            rec.log(
                "human/skeleton",
                &rerun::LineStrips3D::new(strips)
                    .with_colors([rerun::Color::from_rgb(90, 200, 120)])
                    .with_radii([0.008f32]),
            )?;
        }
        for (name, v) in terms.written() {
            rec.log(format!("scalars/reward/{name}"), &rerun::Scalars::single(v))?;
        }
        for (name, v) in [
            ("style_dist_m", errors.style_dist_m),
            ("root_pos_dist_m", errors.root_pos_dist_m),
            ("root_rot_dist_deg", errors.root_rot_dist_deg),
            ("root_ahead_m", errors.root_ahead_m),
            ("root_left_m", errors.root_left_m),
        ] {
            rec.log(format!("scalars/errors/{name}"), &rerun::Scalars::single(v))?;
        }
        Ok(())
    }

    /// Logs one step of a rollout: the reference robot at `frame` of `track` (by forward kinematics), the
    /// executed robot's link poses, the scaled human skeleton when given, and the step's scalars.
    #[allow(clippy::too_many_arguments)]
    pub fn rollout_step(
        &self,
        robot: &Robot,
        track: &Track,
        frame: usize,
        executed: &[Isometry3<f64>],
        human: Option<&HumanMotion>,
        terms: &RewardTerms,
        errors: &StepErrors,
    ) -> Result<()> {
        let f = &track.frames[frame];
        let mut reference = Vec::new();
        robot.model.forward_kinematics_into(&f.root_pose_world, &f.q_rad, &mut reference);
        let human = human.and_then(|h| h.frame(frame).map(|hf| (hf, h.parents())));
        let scaled: Option<Vec<Vector3<f64>>> =
            human.map(|(hf, _)| hf.positions.iter().map(|p| p * robot.config.scale).collect());
        let human_arg = scaled.as_deref().zip(human.map(|(_, p)| p));
        self.frame(frame, frame as f64 * track.dt_s, &reference, executed, human_arg, terms, errors)
    }

    /// Logs one frame of a retargeted reference next to its human (no physics): the `reference` tree only.
    pub fn reference_frame(
        &self,
        frame: usize,
        time_s: f64,
        reference: &[Isometry3<f64>],
        human: (&[Vector3<f64>], &[Option<usize>]),
    ) -> Result<()> {
        self.frame(frame, time_s, reference, &[], Some(human), &RewardTerms::default(), &StepErrors::default())
    }

    /// Flushes everything to the sink.
    pub fn finish(self) -> Result<()> {
        self.rec.flush_blocking().map_err(|e| anyhow::anyhow!("flushing the recording: {e}"))?;
        Ok(())
    }
}

fn point(v: &Vector3<f64>) -> [f32; 3] {
    [v.x as f32, v.y as f32, v.z as f32]
}

fn transform(pose: &Isometry3<f64>) -> rerun::Transform3D {
    let q = pose.rotation.quaternion();
    rerun::Transform3D::from_translation_rotation(
        point(&pose.translation.vector),
        rerun::Quaternion::from_xyzw([q.i as f32, q.j as f32, q.k as f32, q.w as f32]),
    )
}

/// Decodes the `.rrd` file at `path` and returns the entity paths it logs data for.
pub fn entity_paths(path: &Path) -> Result<std::collections::BTreeSet<String>> {
    use re_log_encoding::DecoderApp;
    let file = std::fs::File::open(path).with_context(|| format!("opening {}", path.display()))?;
    let mut paths = std::collections::BTreeSet::new();
    for (i, msg) in DecoderApp::decode_lazy(std::io::BufReader::new(file)).enumerate() {
        let msg = msg.with_context(|| format!("{}: message {i} is not a rerun message", path.display()))?;
        if let re_log_types::LogMsg::ArrowMsg(_, arrow) = &msg {
            let chunk = re_chunk::Chunk::from_arrow_msg(arrow).with_context(|| format!("{}: chunk {i}", path.display()))?;
            paths.insert(chunk.entity_path().to_string());
        }
    }
    Ok(paths)
}
