//! The learner before and after the fused networks, side by side in one process on the same minibatch:
//! `cargo run --release -p ictrl-learn --example learner_cost [ROWS] [fused]` (`fused`: time only the fused
//! step, for a profiler).
//!
//! Prints the median time of one PPO minibatch step (forward, backward, global-norm clipping, Adam) of the
//! default 8 × 256 actor and critic at BRUCE's sizes (112 actor inputs, 140 critic inputs, 16 actions)
//! through burn autodiff (the learner before) and through `ictrl_learn::fused` (now), and of one rollout
//! inference batch of 32 through each.
use std::time::Instant;

use burn::module::Module;
use burn::prelude::*;
use burn::tensor::TensorData;
use ictrl_learn::fused::FusedAgent;
use ictrl_learn::fused::reference::{burn_adam, burn_step, synthetic_minibatch};
use ictrl_learn::ppo::learner_step;
use ictrl_learn::{ActorConfig, CriticConfig, PpoConfig};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// Median wall time of `f` over `n` calls after one warm-up call, in ms.
fn median_ms<F: FnMut()>(n: usize, mut f: F) -> f64 {
    f();
    let mut t: Vec<f64> = (0..n)
        .map(|_| {
            let s = Instant::now();
            f();
            s.elapsed().as_secs_f64() * 1e3
        })
        .collect();
    t.sort_by(f64::total_cmp);
    t[t.len() / 2]
}

fn main() {
    let rows: usize = std::env::args().nth(1).and_then(|a| a.parse().ok()).unwrap_or(512);
    let actor = ActorConfig::new(112, 16).with_init_log_std(-2.0);
    let critic = CriticConfig::new(140);
    let cfg = PpoConfig::default();
    let mut fused = FusedAgent::new(&actor, &critic).expect("agent");
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let mb = synthetic_minibatch(&mut fused, rows, &mut rng);
    println!("{} threads; minibatch of {rows}, actor 112 → 8 × 256 → 16, critic 140 → 8 × 256 → 1", rayon::current_num_threads());

    if std::env::args().nth(2).as_deref() == Some("fused") {
        let ms = median_ms(200, || {
            learner_step(&mut fused, &mb, &cfg, 1e-5);
        });
        println!("learner step: fused {ms:.1} ms");
        return;
    }
    let device = Device::flex().autodiff();
    let mut agent = fused.to_burn_on(&device);
    let mut optim = burn_adam();
    let burn_ms = median_ms(5, || {
        let (next, _) = burn_step(agent.clone(), &mut optim, &mb, &cfg, 1e-5, &device);
        agent = next;
    });
    let fused_ms = median_ms(20, || {
        learner_step(&mut fused, &mb, &cfg, 1e-5);
    });
    println!("learner step: burn autodiff {burn_ms:.1} ms, fused {fused_ms:.1} ms ({:.1}× faster)", burn_ms / fused_ms);

    let plain = Device::flex();
    let burn_actor = fused.to_burn().actor;
    let obs: Vec<f32> = mb.actor_obs[..32 * 112].to_vec();
    let burn_inf = median_ms(50, || {
        let x = Tensor::<2>::from_data(TensorData::new(obs.clone(), [32, 112]), &plain);
        std::hint::black_box(burn_actor.forward(x).into_data());
    });
    let fused_inf = median_ms(200, || {
        std::hint::black_box(fused.actor.mean(&obs, 32));
    });
    println!("actor inference, batch 32: burn {burn_inf:.2} ms, fused {fused_inf:.2} ms ({:.1}× faster)", burn_inf / fused_inf);
    let _ = burn_actor.num_params();
}
