//! A loaded robot: its config, kinematic model, PD gains and standing pose.

use std::path::PathBuf;

use nalgebra::Isometry3;

use crate::config::{JointGroup, RobotConfig};
use crate::data_dir::DataDir;
use crate::error::{Result, RobotError};
use crate::gains::{PdGains, PdRule};
use crate::model::KinematicModel;

/// Everything known about one robot, ready for retargeting, simulation and rendering.
#[derive(Debug, Clone)]
pub struct Robot {
    pub config: RobotConfig,
    pub model: KinematicModel,
    /// PD gains per actuated joint (policy order), from [`PdRule::default`].
    pub gains: Vec<PdGains>,
    /// Default standing joint angles (policy order, rad).
    pub default_q_rad: Vec<f64>,
    /// Indices of the torso and feet links in `model.links`.
    pub torso_link: usize,
    pub left_foot_link: usize,
    pub right_foot_link: usize,
}

impl Robot {
    /// Loads robot `name` (one of [`crate::robot_names`]) from the data directory.
    pub fn load(data: &DataDir, name: &str) -> Result<Self> {
        let config = RobotConfig::builtin(name)?;
        Self::from_config(data, config)
    }

    /// Loads a robot from an explicit config (tests use this for broken configs and URDFs).
    pub fn from_config(data: &DataDir, config: RobotConfig) -> Result<Self> {
        let urdf_path: PathBuf = data.robots_dir().join(&config.urdf);
        let model = KinematicModel::from_urdf(&urdf_path, &config)?;
        Self::from_model(config, model)
    }

    /// A robot from its config and URDF text (read from elsewhere; `urdf_path` is where its meshes are found).
    pub fn from_urdf_text(config: RobotConfig, urdf_path: &std::path::Path, urdf_text: &str) -> Result<Self> {
        let model = KinematicModel::from_urdf_text(urdf_text, urdf_path, &config)?;
        Self::from_model(config, model)
    }

    fn from_model(config: RobotConfig, model: KinematicModel) -> Result<Self> {
        let mut default_q_rad = vec![0.0; model.dof()];
        for (joint, q) in &config.default_pose {
            let Some(i) = model.joint_index(joint) else {
                return Err(RobotError::BadConfig {
                    name: config.name.clone(),
                    detail: format!("default_pose names '{joint}', which is not an actuated joint"),
                });
            };
            let j = &model.joints[i];
            if !(j.lower_rad..=j.upper_rad).contains(q) {
                return Err(RobotError::BadConfig {
                    name: config.name.clone(),
                    detail: format!("default_pose.{joint} = {q} is outside [{}, {}]", j.lower_rad, j.upper_rad),
                });
            }
            default_q_rad[i] = *q;
        }
        let gains = PdRule::default().gains(&model, &default_q_rad);
        let index = |link: &str| model.link_index(link).ok_or_else(|| RobotError::Invalid(format!("no link {link}")));
        Ok(Self {
            torso_link: index(&config.torso_link)?,
            left_foot_link: index(&config.left_foot)?,
            right_foot_link: index(&config.right_foot)?,
            config,
            model,
            gains,
            default_q_rad,
        })
    }

    pub fn name(&self) -> &str {
        &self.config.name
    }

    /// Number of actuated joints.
    pub fn dof(&self) -> usize {
        self.model.dof()
    }

    /// Actuated joint names of `group`, in policy order.
    pub fn group_joints(&self, group: JointGroup) -> Vec<&str> {
        self.model.joints.iter().filter(|j| j.group == group).map(|j| j.name.as_str()).collect()
    }

    /// Height of the robot in its default pose: highest minus lowest collision point (m).
    pub fn height_m(&self) -> f64 {
        let (lo, hi) = self.model.collision_z_range(&self.default_q_rad);
        hi - lo
    }

    /// Root pose standing on the ground at the origin in the default pose.
    pub fn standing_root(&self) -> Isometry3<f64> {
        self.model.standing_root(&self.default_q_rad)
    }

    /// Folder holding the URDF (meshes are relative to it).
    pub fn urdf_dir(&self) -> PathBuf {
        self.model.urdf_path.parent().map(PathBuf::from).unwrap_or_default()
    }
}
