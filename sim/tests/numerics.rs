//! Numerics under abuse: random actions on every robot with domain randomization and rough terrain, with
//! extreme and non-finite actions mixed in. Nothing panics; every observation and reward stays finite; an
//! episode ends by a named reason, and whenever the physics itself stops being finite, that reason is
//! `diverged`.
//!
//! `ICTRL_NUMERICS_STEPS=1000000 cargo test --release -p ictrl-sim --test numerics -- --nocapture` runs the long
//! version (default 1,500 steps per robot) and prints the figures.

use std::collections::BTreeMap;
use std::sync::Arc;
use std::time::Instant;

use ictrl_robots::{DataDir, Robot, robot_names};
use ictrl_sim::env::{DoneReason, EnvConfig, ImitationEnv, TerrainKind, Track};
use ictrl_sim::physics::RobotTemplate;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// An action: mostly uniform in [-1, 1] (the policy's range), sometimes far outside it or not finite.
fn action(rng: &mut ChaCha8Rng, dof: usize) -> Vec<f32> {
    let kind = rng.random_range(0..100);
    (0..dof)
        .map(|_| match kind {
            0 => f32::NAN,
            1 => f32::INFINITY,
            2 => -f32::INFINITY,
            3 => rng.random_range(-1e30..1e30),
            4..=9 => rng.random_range(-50.0..50.0),
            _ => rng.random_range(-1.0..1.0),
        })
        .collect()
}

#[test]
fn random_and_extreme_actions_on_every_robot_never_panic_and_end_by_a_named_reason() {
    let steps: usize = std::env::var("ICTRL_NUMERICS_STEPS").ok().and_then(|v| v.parse().ok()).unwrap_or(1_500);
    let data = DataDir::resolve(None).expect("data directory");
    let config = EnvConfig { terrain: TerrainKind::Rough, ..EnvConfig::default() };
    assert!(config.randomization.sensor_noise && config.randomization.pd_gains, "training randomization is on");
    // ICTRL_NUMERICS_ROBOTS=jvrc1,atlas runs those robots only (a long run one robot at a time).
    let only: Option<Vec<String>> =
        std::env::var("ICTRL_NUMERICS_ROBOTS").ok().map(|v| v.split(',').map(|s| s.trim().to_string()).collect());
    if let Some(only) = &only {
        assert!(only.iter().all(|n| robot_names().contains(&n.as_str())), "unknown robot in {only:?}");
    }
    for name in robot_names().into_iter().filter(|n| only.as_ref().is_none_or(|o| o.iter().any(|x| x == n))) {
        let started = Instant::now();
        let template = Arc::new(RobotTemplate::new(Arc::new(Robot::load(&data, name).expect(name))).expect(name));
        let dof = template.robot.dof();
        let track = Arc::new(Track::standing(&template.robot, 600, 1.0 / 60.0).expect("track"));
        let mut env = ImitationEnv::new(template.clone(), config.clone()).expect("env");
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let mut seed = 0u64;
        env.reset(track.clone(), 0, seed).expect("reset");
        let mut reasons: BTreeMap<&str, usize> = BTreeMap::new();
        for k in 0..steps {
            let u = action(&mut rng, dof);
            let s = env.step(&u).unwrap_or_else(|e| panic!("{name} step {k}: {e}"));
            assert!(s.actor_obs.iter().chain(&s.critic_obs).all(|x| x.is_finite()), "{name} step {k}: observation");
            assert!(s.reward.is_finite(), "{name} step {k}: reward {}", s.reward);
            if !env.world().expect("a world after reset").is_finite() {
                assert_eq!(s.done, Some(DoneReason::Diverged), "{name} step {k}: non-finite physics must end as diverged");
            }
            if let Some(reason) = s.done {
                *reasons.entry(reason.as_str()).or_default() += 1;
                seed += 1;
                let start = rng.random_range(0..track.frames.len() - 1);
                env.reset(track.clone(), start, seed).expect("reset");
            }
        }
        eprintln!(
            "{name}: {steps} steps in {:.1} s, episodes ended: {reasons:?}",
            started.elapsed().as_secs_f64()
        );
        assert!(reasons.values().sum::<usize>() > 0, "{name}: random actions end episodes");
    }
}
