//! Robot configs (TOML) and URDFs: each input is a shipped robot's config and URDF with one or both mutated.
//! Accepted means: the config parses and checks, the URDF loads with it, the physics model builds, the
//! default standing pose is finite, and the robot simulates a few steps.

use std::path::PathBuf;
use std::sync::Arc;

use ictrl_robots::{DataDir, Robot, RobotConfig, robot_names};
use ictrl_sim::env::Track;
use ictrl_sim::physics::RobotTemplate;
use rand::Rng;
use serde_json::Value;

use super::simulate;
use crate::{FuzzRng, Target, Verdict, mutate};

struct Seed {
    name: &'static str,
    toml: &'static str,
    urdf: String,
    urdf_path: PathBuf,
}

pub struct RobotTarget {
    seeds: Vec<Seed>,
    last: (String, String, String),
}

impl RobotTarget {
    /// The seeds: the five shipped robots' configs and URDFs from `data`.
    pub fn new(data: &DataDir) -> Result<Self, String> {
        let mut seeds = Vec::new();
        for name in robot_names() {
            let toml = RobotConfig::builtin_text(name).map_err(|e| e.to_string())?;
            let config = RobotConfig::from_toml(name, toml).map_err(|e| e.to_string())?;
            let urdf_path = data.robots_dir().join(&config.urdf);
            let urdf = std::fs::read_to_string(&urdf_path).map_err(|e| format!("{}: {e}", urdf_path.display()))?;
            seeds.push(Seed { name, toml, urdf, urdf_path });
        }
        Ok(Self { seeds, last: Default::default() })
    }
}

/// The config mutated as a tree (values of the wrong type or out of range, keys dropped or added) when the
/// result is still TOML, else line by line.
fn mutate_toml(text: &str, rng: &mut FuzzRng) -> String {
    if rng.random_bool(0.6)
        && let Ok(table) = toml::from_str::<toml::Table>(text)
        && let Ok(mut tree) = serde_json::to_value(&table)
    {
        for _ in 0..rng.random_range(1..=3) {
            mutate::json_value(&mut tree, rng, &[]);
        }
        if let Value::Object(_) = tree
            && let Ok(out) = toml::to_string(&tree)
        {
            return out;
        }
    }
    mutate::lines(text, rng)
}

impl Target for RobotTarget {
    fn name(&self) -> &'static str {
        "robot"
    }

    fn one(&mut self, rng: &mut FuzzRng) -> Result<Verdict, String> {
        let seed = &self.seeds[rng.random_range(0..self.seeds.len())];
        let which = rng.random_range(0..10);
        let toml = if which < 4 || which == 9 { mutate_toml(seed.toml, rng) } else { seed.toml.to_string() };
        let urdf = if which >= 4 { mutate::lines(&seed.urdf, rng) } else { seed.urdf.clone() };
        self.last = (seed.name.to_string(), toml, urdf);
        let (_, toml, urdf) = &self.last;

        let config = match RobotConfig::from_toml(seed.name, toml) {
            Ok(c) => c,
            Err(e) => return Ok(Verdict::refused("config", e)),
        };
        let robot = match Robot::from_urdf_text(config, &seed.urdf_path, urdf) {
            Ok(r) => Arc::new(r),
            Err(e) => return Ok(Verdict::refused("urdf", e)),
        };
        let template = match RobotTemplate::new(robot.clone()) {
            Ok(t) => Arc::new(t),
            Err(e) => return Ok(Verdict::refused("physics model", e)),
        };
        let track = Track::standing(&robot, 30, 1.0 / 60.0)
            .map_err(|e| format!("accepted, but its standing pose is unusable: {e}"))?;
        simulate(template, Arc::new(track), 5)?;
        Ok(Verdict::Accepted)
    }

    fn last_input(&self) -> Vec<(String, Vec<u8>)> {
        let (name, toml, urdf) = &self.last;
        vec![(format!("{name}.toml"), toml.clone().into_bytes()), (format!("{name}.urdf"), urdf.clone().into_bytes())]
    }
}
