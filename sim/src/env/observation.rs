//! Observation layouts (history 1). The actor sees proprioception and the goal; the asymmetric critic sees
//! the same (without sensor noise) plus privileged state. [`ObsLayout`] names every index range, so the table
//! in the docs and the API are generated from the code that fills the vectors.
//!
//! Two versions exist, recorded in every run and policy ([`ObsVersion`]): a policy is played with the
//! observations it was trained on.

use serde::{Deserialize, Serialize};

/// Which observation a policy was trained on.
///
/// - `v1`: the paper's observation, literally: the goal is given as joint angles and velocities, the
///   reference root velocities in the reference's own frame and the torso height. The actor cannot see how
///   far its root has drifted from the reference, nor its heading error. Both actor and critic see `q_ref`
///   with the reference noise. Policies written before versions were recorded are `v1`.
/// - `v2` (new runs): `v1`'s blocks, then the reference minus the robot in the robot's heading frame (root
///   position, root orientation, root-relative feet), as trackers such as PHC observe it; the critic sees
///   the clean `q_ref`, so reference noise perturbs only what the actor is asked to do.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum ObsVersion {
    V1,
    #[default]
    V2,
}

impl ObsVersion {
    /// The version of configurations and policies that predate the field.
    pub fn legacy() -> Self {
        ObsVersion::V1
    }

    pub fn as_str(self) -> &'static str {
        match self {
            ObsVersion::V1 => "v1",
            ObsVersion::V2 => "v2",
        }
    }
}

/// One named block of an observation vector.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct ObsBlock {
    pub name: &'static str,
    pub start: usize,
    pub len: usize,
    pub description: &'static str,
}

/// The layout of an observation vector.
#[derive(Debug, Clone, Serialize, PartialEq, Default)]
pub struct ObsLayout {
    pub blocks: Vec<ObsBlock>,
}

impl ObsLayout {
    fn push(&mut self, name: &'static str, len: usize, description: &'static str) {
        let start = self.size();
        self.blocks.push(ObsBlock { name, start, len, description });
    }

    /// Total length.
    pub fn size(&self) -> usize {
        self.blocks.last().map_or(0, |b| b.start + b.len)
    }

    /// The actor's layout of `version` for a robot with `dof` actuated joints: `O_t` then `G_t`.
    pub fn actor(version: ObsVersion, dof: usize) -> Self {
        let mut l = Self::default();
        l.push("q", dof, "joint angles (rad), with sensor noise when randomized");
        l.push("qd", dof, "joint velocities (rad/s), with sensor noise when randomized");
        l.push("root_linvel_local", 3, "root linear velocity in the root frame (m/s)");
        l.push("root_angvel_local", 3, "root angular velocity in the root frame (rad/s), with sensor noise");
        l.push("last_action", dof, "previous raw action u");
        l.push("projected_gravity", 3, "unit gravity direction in the root frame");
        l.push("q_ref", dof, "goal joint angles of the next frame (rad), with evaluation noise σ");
        l.push("qd_ref", dof, "goal joint velocities of the next frame (rad/s)");
        l.push("v_ref_local", 3, "goal root linear velocity in the goal root frame (m/s)");
        l.push("w_ref_local", 3, "goal root angular velocity in the goal root frame (rad/s)");
        l.push("torso_height_ref", 1, "goal torso height (m)");
        if version == ObsVersion::V2 {
            l.push("root_pos_err_heading", 3, "goal root position minus root position, in the root's heading frame (m)");
            l.push(
                "root_rot_err_6d",
                6,
                "goal root orientation relative to the root: first two columns of R_rootᵀ·R_goal",
            );
            l.push(
                "feet_err_heading",
                6,
                "goal minus actual root-relative foot positions, each in its root's heading frame, left then right (m)",
            );
        }
        l
    }

    /// The critic's layout: the actor's blocks without noise (in `v2` also without reference noise), then
    /// privileged state.
    pub fn critic(version: ObsVersion, dof: usize) -> Self {
        let mut l = Self::actor(version, dof);
        l.push("root_pos", 3, "root position relative to the goal root's ground point (m)");
        l.push("root_quat", 4, "root orientation (w, x, y, z), world");
        l.push("root_pos_ref", 3, "goal root position relative to its own ground point (0, 0, height) (m)");
        l.push("root_quat_ref", 4, "goal root orientation (w, x, y, z), world");
        l.push("feet_pos_local", 6, "left and right foot positions in the root frame (m)");
        l.push("feet_vel_local", 6, "left and right foot velocities in the root frame (m/s)");
        l.push("foot_contacts", 2, "left and right foot touching the ground (0/1)");
        l
    }

    /// The layout as a Markdown table.
    pub fn markdown(&self) -> String {
        let mut s = String::from("| indices | name | quantity |\n|---|---|---|\n");
        for b in &self.blocks {
            s.push_str(&format!("| {}..{} | `{}` | {} |\n", b.start, b.start + b.len, b.name, b.description));
        }
        s
    }
}
