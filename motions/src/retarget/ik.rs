//! The per-frame inverse kinematics of the kinematic retargeter: box-constrained Levenberg–Marquardt on the
//! actuated joint angles, with analytic Jacobians of the forward kinematics.
//!
//! For a revolute joint `j` with world axis `ωⱼ` through `oⱼ`, a point `p` below it moves as
//! `∂p/∂qⱼ = ωⱼ × (p − oⱼ)` and a link axis `a` turns as `∂a/∂qⱼ = ωⱼ × a`. The residual blocks are
//!
//! * segment: `w_seg · (û − û_h)`, `û = (p_b − p_a)/|p_b − p_a|`, so `∂û = (I − ûûᵀ)(∂p_b − ∂p_a)/|p_b − p_a|`;
//! * frame: `w_frame · (R eₖ − R_t eₖ)` for the link's x and z axes, `R_t = R_h · R_zero_pose`;
//! * effector: `w_pos · ((p − p_anchor) − t)`;
//! * double support: `w_level · (z_low_left − z_low_right)`, the lowest collision points of the two feet (the
//!   derivative of a minimum is that of its lowest point, held fixed in its link);
//! * smoothness `w_smooth · (q − q_prev)` and a weak pull to the default pose `w_default · (q − q_default)`.
//!
//! Each step solves `(JᵀJ + μI) Δ = −Jᵀr` over the joints not held at a bound (a joint at its lower bound whose
//! gradient points down, or at its upper bound pointing up, is held), then clamps `q + Δ` into the limits: every
//! iterate is strictly within the joint limits. A step that raises the cost is undone and `μ` grows tenfold;
//! an accepted step divides it by three.

use ictrl_robots::{LinkMotion, Robot};
use nalgebra::{Isometry3, Matrix3, UnitQuaternion, Vector3};

use crate::retarget::kinematic::KinematicConfig;
use crate::retarget::mapping::RetargetMap;

/// What one frame's solve must match, in world coordinates.
#[derive(Debug, Clone, Default)]
pub(crate) struct FrameTargets {
    pub root: Isometry3<f64>,
    /// Unit direction per segment of the map.
    pub segment_dirs: Vec<Vector3<f64>>,
    /// Target x and z axes per link frame of the map.
    pub frame_axes: Vec<[Vector3<f64>; 2]>,
    /// Target `p − p_anchor` per effector of the map, m.
    pub effector_rel: Vec<Vector3<f64>>,
    /// Residual weight per effector (feet weigh more while in contact), per m.
    pub effector_weights: Vec<f64>,
    /// Both feet are in contact: their lowest points should be at one height.
    pub level_feet: bool,
}

/// Reusable buffers and the static problem data of one robot.
pub(crate) struct IkSolver<'a> {
    robot: &'a Robot,
    map: &'a RetargetMap,
    cfg: &'a KinematicConfig,
    n: usize,
    lower: Vec<f64>,
    upper: Vec<f64>,
    default_q: Vec<f64>,
    /// Per dof: the link it moves and its axis in that link's frame.
    dof_axes: Vec<(usize, Vector3<f64>)>,
    /// Links whose pose the solver reads (points, frames, feet, dofs, and their ancestors).
    needed: Vec<bool>,
    poses: Vec<Isometry3<f64>>,
    axis_w: Vec<Vector3<f64>>,
    origin_w: Vec<Vector3<f64>>,
    points_w: Vec<Vector3<f64>>,
    cols: Vec<Vector3<f64>>,
    h: Vec<f64>,
    g: Vec<f64>,
    a: Vec<f64>,
    rhs: Vec<f64>,
    free: Vec<usize>,
    step: Vec<f64>,
    q_try: Vec<f64>,
}

impl<'a> IkSolver<'a> {
    pub fn new(robot: &'a Robot, map: &'a RetargetMap, cfg: &'a KinematicConfig) -> Self {
        let n = robot.dof();
        let joints = &robot.model.joints;
        let dof_axes = joints
            .iter()
            .map(|j| match &robot.model.links[j.link].motion {
                LinkMotion::Revolute { axis, .. } => (j.link, axis.into_inner()),
                _ => (j.link, Vector3::zeros()),
            })
            .collect();
        let lower: Vec<f64> = joints.iter().map(|j| j.lower_rad).collect();
        let upper: Vec<f64> = joints.iter().map(|j| j.upper_rad).collect();
        let links = &robot.model.links;
        let mut needed = vec![false; links.len()];
        let used = map
            .points
            .iter()
            .map(|p| p.link)
            .chain(map.frames.iter().map(|f| f.link))
            .chain(map.foot_shapes.iter().flatten().map(|(l, _)| *l))
            .chain(joints.iter().map(|j| j.link));
        for link in used {
            let mut at = Some(link);
            while let Some(l) = at {
                needed[l] = true;
                at = links[l].parent;
            }
        }
        let default_q = robot
            .default_q_rad
            .iter()
            .zip(lower.iter().zip(&upper))
            .map(|(q, (l, u))| q.clamp(*l, *u))
            .collect();
        Self {
            robot,
            map,
            cfg,
            n,
            lower,
            upper,
            default_q,
            dof_axes,
            needed,
            poses: vec![Isometry3::identity(); links.len()],
            axis_w: vec![Vector3::zeros(); n],
            origin_w: vec![Vector3::zeros(); n],
            points_w: vec![Vector3::zeros(); map.points.len()],
            cols: Vec::with_capacity(n),
            h: vec![0.0; n * n],
            g: vec![0.0; n],
            a: vec![0.0; n * n],
            rhs: vec![0.0; n],
            free: Vec::with_capacity(n),
            step: vec![0.0; n],
            q_try: vec![0.0; n],
        }
    }

    /// The default pose, clamped into the limits.
    pub fn default_q(&self) -> &[f64] {
        &self.default_q
    }

    /// Solves one frame in place: `q` is the warm start on entry (clamped into the limits) and the solution on
    /// return; `q_prev` is what the smoothness term pulls towards. Returns the final cost; the solver is left
    /// linearised at the returned `q` ([`Self::poses`] are its link poses).
    pub fn solve(
        &mut self,
        q: &mut [f64],
        q_prev: &[f64],
        targets: &FrameTargets,
        max_iterations: usize,
    ) -> f64 {
        for (i, v) in q.iter_mut().enumerate() {
            *v = v.clamp(self.lower[i], self.upper[i]);
        }
        let mut mu = self.cfg.lm_initial_damping;
        let mut cost = self.linearize(q, q_prev, targets);
        let mut iterations = 0;
        while iterations < max_iterations {
            iterations += 1;
            if !self.solve_step(q, mu) {
                mu *= 10.0;
                continue;
            }
            let mut max_step: f64 = 0.0;
            for (i, (q_try, q)) in self.q_try.iter_mut().zip(q.iter()).enumerate() {
                *q_try = (q + self.step[i]).clamp(self.lower[i], self.upper[i]);
                max_step = max_step.max((*q_try - q).abs());
            }
            if max_step < self.cfg.tolerance_rad {
                break;
            }
            let q_try = std::mem::take(&mut self.q_try);
            let new_cost = self.linearize(&q_try, q_prev, targets);
            if new_cost <= cost {
                q.copy_from_slice(&q_try);
                cost = new_cost;
                mu = (mu / 3.0).max(1e-9);
                self.q_try = q_try;
            } else {
                self.q_try = q_try;
                mu *= 10.0;
                cost = self.linearize(q, q_prev, targets);
            }
        }
        cost
    }

    /// Re-linearises at `q` (so [`Self::poses`] are `q`'s) and returns its cost.
    pub fn evaluate(&mut self, q: &[f64], q_prev: &[f64], targets: &FrameTargets) -> f64 {
        self.linearize(q, q_prev, targets)
    }

    /// Dofs to re-seed because a segment is off by more than `max_angle_rad` at `q` (the last linearisation
    /// point) while a joint of its chain is at a limit: the dofs of those segments that do not also move the
    /// torso point (`Spine1`). Sorted, de-duplicated.
    pub fn stuck_dofs(
        &self,
        q: &[f64],
        targets: &FrameTargets,
        max_angle_rad: f64,
        out: &mut Vec<usize>,
    ) {
        out.clear();
        let min_cos = max_angle_rad.cos();
        for (s, seg) in self.map.segments.iter().enumerate() {
            let d = self.points_w[seg.robot[1]] - self.points_w[seg.robot[0]];
            let cos = d.dot(&targets.segment_dirs[s]) / d.norm().max(1e-12);
            let at_limit = seg
                .dofs
                .iter()
                .any(|&(j, _, _)| q[j] <= self.lower[j] || q[j] >= self.upper[j]);
            if cos < min_cos && at_limit {
                out.extend(
                    seg.dofs
                        .iter()
                        .map(|d| d.0)
                        .filter(|d| !self.map.torso_dofs.contains(d)),
                );
            }
        }
        out.sort_unstable();
        out.dedup();
    }

    /// Link poses of the last linearisation point (only the links the solver reads, which include the feet).
    pub fn poses(&self) -> &[Isometry3<f64>] {
        &self.poses
    }

    /// [`ictrl_robots::KinematicModel::forward_kinematics_into`] restricted to the links the solver reads (the
    /// others keep stale poses): JVRC-1's 24 finger links, for one, are skipped.
    fn forward_kinematics(&mut self, root: &Isometry3<f64>, q: &[f64]) {
        for (i, link) in self.robot.model.links.iter().enumerate() {
            if !self.needed[i] {
                continue;
            }
            self.poses[i] = match (link.parent, &link.motion) {
                (None, _) | (_, LinkMotion::Root) => *root,
                (Some(p), LinkMotion::Fixed { .. }) => self.poses[p] * link.origin,
                (Some(p), LinkMotion::Revolute { axis, dof }) => {
                    self.poses[p] * link.origin * UnitQuaternion::from_axis_angle(axis, q[*dof])
                }
            };
        }
    }

    /// Runs forward kinematics at `q` and fills the Gauss–Newton system `h = JᵀJ` (lower triangle),
    /// `g = Jᵀr`; returns the cost `|r|²`.
    fn linearize(&mut self, q: &[f64], q_prev: &[f64], t: &FrameTargets) -> f64 {
        let n = self.n;
        let cfg = self.cfg;
        self.forward_kinematics(&t.root, q);
        for (d, (link, axis)) in self.dof_axes.iter().enumerate() {
            let pose = &self.poses[*link];
            self.axis_w[d] = pose.rotation * axis;
            self.origin_w[d] = pose.translation.vector;
        }
        for i in 0..self.map.points.len() {
            self.points_w[i] = self.map.point_world(i, &self.poses);
        }
        self.h.iter_mut().for_each(|v| *v = 0.0);
        self.g.iter_mut().for_each(|v| *v = 0.0);
        let mut cost = 0.0;

        let map = self.map;
        for (s, seg) in map.segments.iter().enumerate() {
            let (pa, pb) = (self.points_w[seg.robot[0]], self.points_w[seg.robot[1]]);
            let d = pb - pa;
            let len = d.norm().max(1e-9);
            let u = d / len;
            let w = cfg.segment_weight;
            let r = (u - t.segment_dirs[s]) * w;
            let proj = (Matrix3::identity() - u * u.transpose()) * (w / len);
            self.cols.clear();
            for &(j, in_a, in_b) in &seg.dofs {
                let (om, o) = (self.axis_w[j], self.origin_w[j]);
                let mut dp = Vector3::zeros();
                if in_b {
                    dp += om.cross(&(pb - o));
                }
                if in_a {
                    dp -= om.cross(&(pa - o));
                }
                self.cols.push(proj * dp);
            }
            cost += accumulate(
                &mut self.h,
                &mut self.g,
                n,
                seg.dofs.iter().map(|d| d.0),
                &self.cols,
                &r,
            );
        }
        for (f, frame) in map.frames.iter().enumerate() {
            let rot = self.poses[frame.link].rotation * frame.rest.inverse();
            let weights = if frame.human_name.ends_with("Foot") {
                [cfg.foot_heading_weight, cfg.foot_sole_weight]
            } else {
                [cfg.torso_frame_weight; 2]
            };
            for (k, (axis, w)) in [Vector3::x(), Vector3::z()].iter().zip(weights).enumerate() {
                let a = rot * axis;
                let r = (a - t.frame_axes[f][k]) * w;
                self.cols.clear();
                for &j in &frame.dofs {
                    self.cols.push(self.axis_w[j].cross(&a) * w);
                }
                cost += accumulate(
                    &mut self.h,
                    &mut self.g,
                    n,
                    frame.dofs.iter().copied(),
                    &self.cols,
                    &r,
                );
            }
        }
        for (e, eff) in map.effectors.iter().enumerate() {
            let p = self.points_w[eff.point];
            let anchor = match eff.anchor {
                Some(a) => self.points_w[a],
                None => t.root.translation.vector,
            };
            let w = t.effector_weights[e];
            let r = ((p - anchor) - t.effector_rel[e]) * w;
            self.cols.clear();
            for &(j, in_p, in_anchor) in &eff.dofs {
                let (om, o) = (self.axis_w[j], self.origin_w[j]);
                let mut dp = Vector3::zeros();
                if in_p {
                    dp += om.cross(&(p - o));
                }
                if in_anchor && let Some(a) = eff.anchor {
                    dp -= om.cross(&(self.points_w[a] - o));
                }
                self.cols.push(dp * w);
            }
            cost += accumulate(
                &mut self.h,
                &mut self.g,
                n,
                eff.dofs.iter().map(|d| d.0),
                &self.cols,
                &r,
            );
        }
        if t.level_feet {
            let low = map.feet_lowest_points(&self.poses);
            let w = cfg.double_support_level_weight;
            let r = Vector3::new(0.0, 0.0, (low[0].z - low[1].z) * w);
            self.cols.clear();
            for &(j, in_left, in_right) in &map.feet_dofs {
                let (om, o) = (self.axis_w[j], self.origin_w[j]);
                let mut dz = 0.0;
                if in_left {
                    dz += om.cross(&(low[0] - o)).z;
                }
                if in_right {
                    dz -= om.cross(&(low[1] - o)).z;
                }
                self.cols.push(Vector3::new(0.0, 0.0, dz * w));
            }
            cost += accumulate(
                &mut self.h,
                &mut self.g,
                n,
                map.feet_dofs.iter().map(|d| d.0),
                &self.cols,
                &r,
            );
        }
        let (ws, wd) = (
            cfg.smoothness_weight * cfg.smoothness_weight,
            cfg.default_pose_weight * cfg.default_pose_weight,
        );
        for i in 0..n {
            let (ds, dd) = (q[i] - q_prev[i], q[i] - self.default_q[i]);
            self.h[i * n + i] += ws + wd;
            self.g[i] += ws * ds + wd * dd;
            cost += ws * ds * ds + wd * dd * dd;
        }
        cost
    }

    /// Computes `self.step` from the current system with damping `mu`; `false` if the system is singular.
    fn solve_step(&mut self, q: &[f64], mu: f64) -> bool {
        let n = self.n;
        self.free.clear();
        for (i, &qi) in q.iter().enumerate() {
            let held = (qi <= self.lower[i] && self.g[i] > 0.0)
                || (qi >= self.upper[i] && self.g[i] < 0.0);
            if !held {
                self.free.push(i);
            }
        }
        let m = self.free.len();
        for (r, &i) in self.free.iter().enumerate() {
            for (c, &j) in self.free[..=r].iter().enumerate() {
                self.a[r * m + c] = self.h[i * n + j];
            }
            self.a[r * m + r] += mu;
            self.rhs[r] = -self.g[i];
        }
        if !cholesky_solve(&mut self.a[..m * m], &mut self.rhs[..m], m) {
            return false;
        }
        self.step.iter_mut().for_each(|v| *v = 0.0);
        for (r, &i) in self.free.iter().enumerate() {
            self.step[i] = self.rhs[r];
        }
        true
    }
}

/// Adds one residual block (`r`, its Jacobian columns `cols` for ascending dofs `dofs`) to `h` (lower triangle)
/// and `g`; returns `|r|²`.
fn accumulate(
    h: &mut [f64],
    g: &mut [f64],
    n: usize,
    dofs: impl Iterator<Item = usize> + Clone,
    cols: &[Vector3<f64>],
    r: &Vector3<f64>,
) -> f64 {
    for (a, (i, ci)) in dofs.clone().zip(cols).enumerate() {
        g[i] += ci.dot(r);
        for (j, cj) in dofs.clone().zip(&cols[..=a]) {
            h[i * n + j] += ci.dot(cj);
        }
    }
    r.norm_squared()
}

/// Solves `A x = b` in place for symmetric positive definite `A` (`m × m`, row-major, lower triangle read);
/// `b` becomes `x`. `false` if `A` is not positive definite.
fn cholesky_solve(a: &mut [f64], b: &mut [f64], m: usize) -> bool {
    for j in 0..m {
        let mut d = a[j * m + j];
        for k in 0..j {
            d -= a[j * m + k] * a[j * m + k];
        }
        if d.is_nan() || d <= 0.0 {
            return false;
        }
        let d = d.sqrt();
        a[j * m + j] = d;
        for i in j + 1..m {
            let mut s = a[i * m + j];
            for k in 0..j {
                s -= a[i * m + k] * a[j * m + k];
            }
            a[i * m + j] = s / d;
        }
    }
    for i in 0..m {
        let mut s = b[i];
        for k in 0..i {
            s -= a[i * m + k] * b[k];
        }
        b[i] = s / a[i * m + i];
    }
    for i in (0..m).rev() {
        let mut s = b[i];
        for k in i + 1..m {
            s -= a[k * m + i] * b[k];
        }
        b[i] = s / a[i * m + i];
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::library::MotionLibrary;
    use crate::retarget::kinematic::{TargetState, frame_targets};
    use ictrl_robots::{DataDir, robot_names};

    /// The analytic gradient `Jᵀr` must match central differences of the cost `|r|²` (= 2·Jᵀr) on every robot.
    #[test]
    fn analytic_gradient_matches_finite_differences() {
        let data = DataDir::resolve(None).expect("data directory");
        let library = MotionLibrary::load(&data.motions_dir()).expect("library");
        let human = library.load_clip("cmu_02_05").expect("clip");
        for name in robot_names() {
            let robot = Robot::load(&data, name).expect("robot");
            let map = RetargetMap::new(&robot, &human).expect("map");
            let cfg = KinematicConfig::default();
            let mut solver = IkSolver::new(&robot, &map, &cfg);
            let mut targets = FrameTargets::default();
            frame_targets(
                &map,
                &human,
                200,
                &cfg,
                [true, false],
                &mut TargetState::default(),
                &mut targets,
            );
            // A pose inside the limits, away from the default.
            let q: Vec<f64> = robot
                .model
                .joints
                .iter()
                .enumerate()
                .map(|(i, j)| {
                    j.lower_rad
                        + (j.upper_rad - j.lower_rad) * (0.3 + 0.4 * ((i * 7 % 5) as f64 / 5.0))
                })
                .collect();
            let q_prev: Vec<f64> = q.iter().map(|v| v + 0.01).collect();
            solver.linearize(&q, &q_prev, &targets);
            let g = solver.g.clone();
            for i in 0..q.len() {
                let h = 1e-6;
                let (mut qp, mut qm) = (q.clone(), q.clone());
                qp[i] += h;
                qm[i] -= h;
                let fd = (solver.linearize(&qp, &q_prev, &targets)
                    - solver.linearize(&qm, &q_prev, &targets))
                    / (2.0 * h);
                assert!(
                    (fd - 2.0 * g[i]).abs() < 1e-5 * (1.0 + fd.abs()),
                    "{name} joint {i}: fd {fd}, analytic {}",
                    2.0 * g[i]
                );
            }
        }
    }

    #[test]
    fn cholesky_solves_a_small_system() {
        // A = [[4, 2], [2, 3]], b = [2, 1] → x = [0.5, 0].
        let mut a = vec![4.0, 0.0, 2.0, 3.0];
        let mut b = vec![2.0, 1.0];
        assert!(cholesky_solve(&mut a, &mut b, 2));
        assert!((b[0] - 0.5).abs() < 1e-12 && b[1].abs() < 1e-12);
        let mut singular = vec![0.0, 0.0, 0.0, 1.0];
        assert!(!cholesky_solve(&mut singular, &mut [1.0, 1.0], 2));
    }
}
