//! Domain randomization (DESIGN.md §6), for training only; each part switchable.
//!
//! Sensor noise is additive and uniform, drawn every step for the actor's observation (the privileged critic
//! sees clean values). Dynamics factors are drawn once per episode: PD gains (kp and kd together, one factor
//! per joint), link masses (one factor per rigid body) and friction (one factor per world).

use rand::Rng;
use serde::{Deserialize, Serialize};

/// A closed interval `[lo, hi]`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Range {
    pub lo: f64,
    pub hi: f64,
}

impl Range {
    pub const fn new(lo: f64, hi: f64) -> Self {
        Self { lo, hi }
    }

    pub fn sample(&self, rng: &mut impl Rng) -> f64 {
        if self.hi > self.lo { rng.random_range(self.lo..=self.hi) } else { self.lo }
    }

    pub fn contains(&self, v: f64) -> bool {
        (self.lo..=self.hi).contains(&v)
    }
}

/// Domain randomization settings; defaults are the paper's ranges, all on.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Randomization {
    pub sensor_noise: bool,
    /// Additive noise on the root angular velocity (rad/s).
    pub angvel_noise: Range,
    /// Additive noise on joint positions (rad).
    pub joint_pos_noise: Range,
    /// Additive noise on joint velocities (rad/s).
    pub joint_vel_noise: Range,
    pub pd_gains: bool,
    pub pd_gain_scale: Range,
    pub link_masses: bool,
    pub link_mass_scale: Range,
    pub friction: bool,
    pub friction_scale: Range,
}

impl Default for Randomization {
    fn default() -> Self {
        Self {
            sensor_noise: true,
            angvel_noise: Range::new(-0.1, 0.1),
            joint_pos_noise: Range::new(-0.1, 0.1),
            joint_vel_noise: Range::new(-1.0, 1.0),
            pd_gains: true,
            pd_gain_scale: Range::new(0.75, 1.25),
            link_masses: true,
            link_mass_scale: Range::new(0.7, 1.3),
            friction: true,
            friction_scale: Range::new(0.5, 2.0),
        }
    }
}

/// One episode's dynamics draws.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct DynamicsDraw {
    pub gain_scales: Vec<f64>,
    pub mass_scales: Vec<f64>,
    pub friction_scale: f64,
}

impl Randomization {
    /// Everything off (evaluation).
    pub const OFF: Randomization = Randomization {
        sensor_noise: false,
        angvel_noise: Range::new(0.0, 0.0),
        joint_pos_noise: Range::new(0.0, 0.0),
        joint_vel_noise: Range::new(0.0, 0.0),
        pd_gains: false,
        pd_gain_scale: Range::new(1.0, 1.0),
        link_masses: false,
        link_mass_scale: Range::new(1.0, 1.0),
        friction: false,
        friction_scale: Range::new(1.0, 1.0),
    };

    /// Draws the per-episode dynamics factors for `dof` joints and `bodies` rigid bodies.
    pub fn draw_dynamics(&self, dof: usize, bodies: usize, rng: &mut impl Rng) -> DynamicsDraw {
        DynamicsDraw {
            gain_scales: if self.pd_gains { (0..dof).map(|_| self.pd_gain_scale.sample(rng)).collect() } else { Vec::new() },
            mass_scales: if self.link_masses {
                (0..bodies).map(|_| self.link_mass_scale.sample(rng)).collect()
            } else {
                Vec::new()
            },
            friction_scale: if self.friction { self.friction_scale.sample(rng) } else { 1.0 },
        }
    }

    /// Adds sensor noise in place to joint positions, joint velocities and the root angular velocity.
    pub fn add_sensor_noise(&self, q: &mut [f64], qd: &mut [f64], angvel: &mut [f64; 3], rng: &mut impl Rng) {
        if !self.sensor_noise {
            return;
        }
        for x in q.iter_mut() {
            *x += self.joint_pos_noise.sample(rng);
        }
        for x in qd.iter_mut() {
            *x += self.joint_vel_noise.sample(rng);
        }
        for x in angvel.iter_mut() {
            *x += self.angvel_noise.sample(rng);
        }
    }
}
