//! BVH files derived from a shipped clip the way other mocap sources differ from it: joint names, no T-pose
//! frame, length unit, frame rate, Z up. Written independently of the crate's import code (own rename tables,
//! own writer), so that the tests compare two implementations.

#![allow(dead_code)]

use ictrl_motions::{Bvh, Channel};
use nalgebra::Vector3;
use std::collections::BTreeMap;
use std::fmt::Write;

/// An editable BVH: the hierarchy and every frame's channel values.
#[derive(Debug, Clone)]
pub struct Clip {
    pub names: Vec<String>,
    pub parents: Vec<Option<usize>>,
    pub offsets: Vec<Vector3<f64>>,
    pub end_sites: Vec<Option<Vector3<f64>>>,
    pub channels: Vec<Vec<Channel>>,
    pub frame_time_s: f64,
    /// `[frame][joint][channel]`.
    pub frames: Vec<Vec<Vec<f64>>>,
}

impl Clip {
    pub fn from_bvh(bvh: &Bvh) -> Self {
        let joints = bvh.joints();
        let frames = bvh
            .frames()
            .map(|values| {
                joints
                    .iter()
                    .map(|j| values[j.first_channel..j.first_channel + j.channels.len()].to_vec())
                    .collect()
            })
            .collect();
        Self {
            names: joints.iter().map(|j| j.name.clone()).collect(),
            parents: joints.iter().map(|j| j.parent).collect(),
            offsets: joints.iter().map(|j| j.offset).collect(),
            end_sites: joints.iter().map(|j| j.end_site).collect(),
            channels: joints.iter().map(|j| j.channels.clone()).collect(),
            frame_time_s: bvh.frame_time_s(),
            frames,
        }
    }

    /// The first `n` frames.
    pub fn truncated(mut self, n: usize) -> Self {
        self.frames.truncate(n);
        self
    }

    /// Renames joints by `map` (old → new); `prefix` goes before every name.
    pub fn renamed(mut self, map: &[(&str, &str)], prefix: &str) -> Self {
        let map: BTreeMap<&str, &str> = map.iter().copied().collect();
        for name in &mut self.names {
            let new = map.get(name.as_str()).copied().unwrap_or(name.as_str()).to_string();
            *name = format!("{prefix}{new}");
        }
        self
    }

    pub fn without_first_frame(mut self) -> Self {
        self.frames.remove(0);
        self
    }

    /// Lengths times `factor` (offsets, end sites, position channels).
    pub fn scaled(mut self, factor: f64) -> Self {
        for o in &mut self.offsets {
            *o *= factor;
        }
        for e in self.end_sites.iter_mut().flatten() {
            *e *= factor;
        }
        for frame in &mut self.frames {
            for (joint, values) in frame.iter_mut().enumerate() {
                for (c, v) in self.channels[joint].iter().zip(values.iter_mut()) {
                    if !c.is_rotation() {
                        *v *= factor;
                    }
                }
            }
        }
        self
    }

    /// The same motion with Z up: file coordinates (x, y, z) become (x, -z, y).
    pub fn z_up(mut self) -> Self {
        let map = |v: &Vector3<f64>| Vector3::new(v.x, -v.z, v.y);
        for o in &mut self.offsets {
            *o = map(o);
        }
        for e in self.end_sites.iter_mut().flatten() {
            *e = map(e);
        }
        // A channel along / about old Y is along / about new +Z; old Z is new -Y.
        let (new_channels, signs): (Vec<Vec<Channel>>, Vec<Vec<f64>>) = self
            .channels
            .iter()
            .map(|cs| {
                cs.iter()
                    .map(|c| match c {
                        Channel::Xposition => (Channel::Xposition, 1.0),
                        Channel::Yposition => (Channel::Zposition, 1.0),
                        Channel::Zposition => (Channel::Yposition, -1.0),
                        Channel::Xrotation => (Channel::Xrotation, 1.0),
                        Channel::Yrotation => (Channel::Zrotation, 1.0),
                        Channel::Zrotation => (Channel::Yrotation, -1.0),
                    })
                    .unzip()
            })
            .unzip();
        for frame in &mut self.frames {
            for (joint, values) in frame.iter_mut().enumerate() {
                for (v, s) in values.iter_mut().zip(&signs[joint]) {
                    *v *= s;
                }
            }
        }
        self.channels = new_channels;
        self
    }

    /// Resampled to `fps` by linear interpolation of the channel values (angles unwrapped first).
    pub fn resampled(mut self, fps: f64) -> Self {
        let source_fps = (1.0 / self.frame_time_s).round();
        let step = source_fps / fps;
        let n = ((self.frames.len() - 1) as f64 / step).floor() as usize + 1;
        let mut out = Vec::with_capacity(n);
        for k in 0..n {
            let x = k as f64 * step;
            let i = (x.floor() as usize).min(self.frames.len() - 1);
            let t = x - i as f64;
            let a = &self.frames[i];
            let b = &self.frames[(i + 1).min(self.frames.len() - 1)];
            let frame = a
                .iter()
                .zip(b)
                .zip(&self.channels)
                .map(|((va, vb), cs)| {
                    va.iter()
                        .zip(vb)
                        .zip(cs)
                        .map(|((&p, &q), c)| {
                            let mut q = q;
                            if c.is_rotation() {
                                while q - p > 180.0 {
                                    q -= 360.0;
                                }
                                while p - q > 180.0 {
                                    q += 360.0;
                                }
                            }
                            p + (q - p) * t
                        })
                        .collect()
                })
                .collect();
            out.push(frame);
        }
        self.frames = out;
        self.frame_time_s = 1.0 / fps;
        self
    }

    /// BVH text.
    pub fn write(&self) -> String {
        let mut s = String::from("HIERARCHY\n");
        let roots: Vec<usize> = (0..self.names.len()).filter(|&j| self.parents[j].is_none()).collect();
        for root in roots {
            self.write_joint(&mut s, root, 0);
        }
        writeln!(s, "MOTION\nFrames: {}\nFrame Time: {}", self.frames.len(), self.frame_time_s).unwrap();
        for frame in &self.frames {
            let line: Vec<String> = frame.iter().flatten().map(|v| format!("{v}")).collect();
            s.push_str(&line.join(" "));
            s.push('\n');
        }
        s
    }

    fn write_joint(&self, s: &mut String, j: usize, depth: usize) {
        let pad = "  ".repeat(depth);
        let kind = if self.parents[j].is_none() { "ROOT" } else { "JOINT" };
        let o = self.offsets[j];
        writeln!(s, "{pad}{kind} {}\n{pad}{{\n{pad}  OFFSET {} {} {}", self.names[j], o.x, o.y, o.z).unwrap();
        let names: Vec<&str> = self.channels[j].iter().map(|c| c.name()).collect();
        writeln!(s, "{pad}  CHANNELS {} {}", names.len(), names.join(" ")).unwrap();
        for child in (0..self.names.len()).filter(|&c| self.parents[c] == Some(j)) {
            self.write_joint(s, child, depth + 1);
        }
        if let Some(e) = self.end_sites[j] {
            writeln!(s, "{pad}  End Site\n{pad}  {{\n{pad}    OFFSET {} {} {}\n{pad}  }}", e.x, e.y, e.z).unwrap();
        }
        writeln!(s, "{pad}}}").unwrap();
    }
}

/// CMU names → Mixamo's (used with and without the `mixamorig:` prefix).
pub const MIXAMO: &[(&str, &str)] = &[
    ("LowerBack", "Spine"),
    ("Spine", "Spine1"),
    ("Spine1", "Spine2"),
    ("LHipJoint", "LeftHipRoot"),
    ("RHipJoint", "RightHipRoot"),
];

/// CMU names → LAFAN1's (Mixamo's with `LeftToe`).
pub const LAFAN1: &[(&str, &str)] = &[
    ("LowerBack", "Spine"),
    ("Spine", "Spine1"),
    ("Spine1", "Spine2"),
    ("LeftToeBase", "LeftToe"),
    ("RightToeBase", "RightToe"),
];

/// CMU names → SMPL's.
pub const SMPL: &[(&str, &str)] = &[
    ("Hips", "Pelvis"),
    ("LHipJoint", "L_HipRoot"),
    ("LeftUpLeg", "L_Hip"),
    ("LeftLeg", "L_Knee"),
    ("LeftFoot", "L_Ankle"),
    ("LeftToeBase", "L_Foot"),
    ("RHipJoint", "R_HipRoot"),
    ("RightUpLeg", "R_Hip"),
    ("RightLeg", "R_Knee"),
    ("RightFoot", "R_Ankle"),
    ("RightToeBase", "R_Foot"),
    ("LowerBack", "Spine1"),
    ("Spine", "Spine2"),
    ("Spine1", "Spine3"),
    ("LeftShoulder", "L_Collar"),
    ("LeftArm", "L_Shoulder"),
    ("LeftForeArm", "L_Elbow"),
    ("LeftHand", "L_Wrist"),
    ("LeftFingerBase", "L_Hand"),
    ("RightShoulder", "R_Collar"),
    ("RightArm", "R_Shoulder"),
    ("RightForeArm", "R_Elbow"),
    ("RightHand", "R_Wrist"),
    ("RightFingerBase", "R_Hand"),
];
