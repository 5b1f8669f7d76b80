//! Times actor/critic inference and one training step: `cargo run -p ictrl-learn --example nn_cost`.
use std::time::Instant;

use burn::module::Module;
use burn::prelude::*;
use burn::tensor::TensorData;
use ictrl_learn::{ActorConfig, Agent, CriticConfig};

fn time<F: FnMut()>(label: &str, n: usize, mut f: F) {
    f();
    let t = Instant::now();
    for _ in 0..n {
        f();
    }
    println!("{label}: {:.1} µs", t.elapsed().as_secs_f64() * 1e6 / n as f64);
}

fn main() {
    let a = ActorConfig::new(112, 16);
    let c = CriticConfig::new(140);
    let plain = Device::flex();
    let ad = Device::flex().autodiff();
    let agent_plain = Agent::new(&a, &c, &plain);
    let agent_ad = Agent::new(&a, &c, &ad);
    let valid = agent_ad.valid();
    for b in [1usize, 32, 512] {
        let x = || Tensor::<2>::from_data(TensorData::new(vec![0.1f32; b * 112], [b, 112]), &plain);
        time(&format!("plain actor fwd b={b}"), 50, || {
            let _ = agent_plain.actor.forward(x()).into_data();
        });
        time(&format!("valid actor fwd b={b}"), 50, || {
            let _ = valid.actor.forward(x()).into_data();
        });
    }
    for b in [32usize, 512] {
        let x = || Tensor::<2>::from_data(TensorData::new(vec![0.1f32; b * 112], [b, 112]), &plain);
        time(&format!("linears only b={b}"), 50, || {
            let mut h = x();
            for l in &agent_plain.actor.mlp.hidden {
                h = l.forward(h);
            }
            let _ = agent_plain.actor.mlp.output.forward(h).into_data();
        });
        time(&format!("linears+relu b={b}"), 50, || {
            let mut h = x();
            for l in &agent_plain.actor.mlp.hidden {
                h = burn::tensor::activation::relu(l.forward(h));
            }
            let _ = agent_plain.actor.mlp.output.forward(h).into_data();
        });
        time(&format!("linears+tanh b={b}"), 50, || {
            let mut h = x();
            for l in &agent_plain.actor.mlp.hidden {
                h = l.forward(h).tanh();
            }
            let _ = agent_plain.actor.mlp.output.forward(h).into_data();
        });
        let w = Tensor::<2>::from_data(TensorData::new(vec![0.01f32; 256 * 256], [256, 256]), &plain);
        let h0 = Tensor::<2>::from_data(TensorData::new(vec![0.1f32; b * 256], [b, 256]), &plain);
        time(&format!("one matmul {b}x256x256"), 50, || {
            let _ = h0.clone().matmul(w.clone()).into_data();
        });
    }
    let mut opt = ictrl_learn::ppo::adam();
    let mut agent = agent_ad;
    for b in [512usize, 2048] {
        time(&format!("train step b={b}"), 5, || {
            let x = Tensor::<2>::from_data(TensorData::new(vec![0.1f32; b * 112], [b, 112]), &ad);
            let y = Tensor::<2>::from_data(TensorData::new(vec![0.1f32; b * 140], [b, 140]), &ad);
            let loss = agent.actor.forward(x).mean() + agent.critic.forward(y).mean();
            let g = burn::optim::GradientsParams::from_grads(loss.backward(), &agent);
            agent = opt.step(1e-4, agent.clone(), g);
        });
    }
}
