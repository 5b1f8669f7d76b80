//! Checkpoints round-trip bit-exactly (weights, optimizer, normalisers, APS, random streams): a learner
//! restored from disk takes the same next iteration as the original, to the last bit. Broken or foreign
//! checkpoints give clear errors.

mod common;

use std::sync::Arc;
use std::sync::atomic::AtomicBool;

use common::{quick_config, robot, standing, template, tmpdir};
use ictrl_learn::checkpoint::{self, CHECKPOINT_FORMAT, TrainState};
use ictrl_learn::{Aps, CheckpointPolicy, EvalOptions, LearnError, Ppo, TrainEnvs, evaluate_checkpoint, train};
use ictrl_sim::env::{ObsLayout, Track};

fn motions(tracks: &[Arc<Track>]) -> Vec<(String, usize)> {
    tracks.iter().map(|t| (t.motion.clone(), t.len())).collect()
}

#[test]
fn a_restored_learner_continues_bit_exactly() {
    let bruce = robot("bruce");
    let tpl = template("bruce");
    let tracks = vec![standing(&bruce, 50, "a"), standing(&bruce, 80, "b")];
    let mut config = quick_config("bruce", 2);
    config.motions = vec!["a".into(), "b".into()];
    let dof = bruce.dof();
    let actor = config.actor_config(ObsLayout::actor(config.env.observation, dof).size(), dof);
    let critic = config.critic_config(ObsLayout::critic(config.env.observation, dof).size());
    let cancel = AtomicBool::new(false);

    let mut ppo = Ppo::new(config.ppo.clone(), &actor, &critic, config.seed).expect("ppo");
    let aps = Aps::new(&motions(&tracks), config.aps.clone(), 11).expect("aps");
    let mut envs =
        TrainEnvs::new(tpl.clone(), &config.env, tracks.clone(), aps, 8, config.seed, 0, None).expect("envs");
    for _ in 0..2 {
        ppo.iterate(&mut envs, 3e-4, &cancel).expect("iterate").expect("not cancelled");
    }
    let state = TrainState {
        format: CHECKPOINT_FORMAT,
        iteration: 2,
        global_step: 256,
        elapsed_s: 1.5,
        episodes_started: envs.episodes_started(),
        env_motions: envs.env_motions(),
        learner: ppo.state(),
        aps: envs.aps().state(),
        adaptive_lr: Some(2e-4),
        amp: None,
    };
    let out = tmpdir("roundtrip");
    let joints: Vec<String> = bruce.model.joints.iter().map(|j| j.name.clone()).collect();
    let dir = checkpoint::save(&out, &config, &ppo, &state, joints).expect("save");
    assert!(dir.join("policy").join("actor.bpk").is_file());

    let loaded = checkpoint::load(&out).expect("load");
    assert_eq!(loaded.dir, dir);
    assert_eq!(loaded.config, config);
    assert_eq!(loaded.state, state, "normalisers, APS and random streams read back bit-exactly");
    let mut restored = checkpoint::restore_ppo(&loaded, &actor, &critic).expect("restore");
    assert_eq!(restored.agent.weights(), ppo.agent.weights(), "weights read back bit-exactly");
    assert_eq!(restored.agent.adam_time, ppo.agent.adam_time, "Adam's step count read back");
    assert_eq!(restored.agent.critic.mlp.v, ppo.agent.critic.mlp.v, "Adam's moments read back bit-exactly");
    assert_eq!(restored.actor_norm, ppo.actor_norm);
    assert_eq!(restored.critic_norm, ppo.critic_norm);
    assert_eq!(restored.reward_scaler, ppo.reward_scaler);

    // The same next iteration from both, on identical fresh environments: identical to the bit, which
    // also covers the Adam moments and the positions of the random streams.
    let fresh_envs = |aps_state| {
        let aps = Aps::from_state(aps_state, &motions(&tracks)).expect("aps");
        TrainEnvs::new(
            tpl.clone(),
            &config.env,
            tracks.clone(),
            aps,
            8,
            config.seed,
            state.episodes_started,
            Some(&state.env_motions),
        )
        .expect("envs")
    };
    let mut envs_a = fresh_envs(state.aps.clone());
    let mut envs_b = fresh_envs(loaded.state.aps.clone());
    let a = ppo.iterate(&mut envs_a, 3e-4, &cancel).expect("iterate").expect("a");
    let b = restored.iterate(&mut envs_b, 3e-4, &cancel).expect("iterate").expect("b");
    assert_eq!(a.update, b.update);
    assert_eq!(a.reward_mean.to_bits(), b.reward_mean.to_bits());
    assert_eq!(restored.agent.weights(), ppo.agent.weights());
    assert_eq!(envs_a.aps().state(), envs_b.aps().state());

    // The inference export holds the same actor and normaliser.
    let policy = CheckpointPolicy::load(&dir).expect("policy");
    assert_eq!(policy.config().actor, actor);
    assert_eq!(policy.config().iteration, 2);
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn broken_missing_and_foreign_checkpoints_give_clear_errors() {
    let bruce = robot("bruce");
    let out = tmpdir("broken");
    train(
        quick_config("bruce", 1),
        vec![standing(&bruce, 40, "stand")],
        &out,
        false,
        Arc::new(AtomicBool::new(false)),
        |_| {},
    )
    .expect("train");
    let ckpt = checkpoint::latest_dir(&out).expect("latest").expect("some");
    let policy_dir = ckpt.join("policy");

    let err = CheckpointPolicy::load(out.join("nope")).expect_err("missing");
    assert!(matches!(err, LearnError::MissingCheckpoint { .. }), "{err}");
    assert!(err.to_string().contains("no such directory"), "{err}");
    let err = CheckpointPolicy::load(bruce.urdf_dir()).expect_err("not a checkpoint");
    assert!(err.to_string().contains("not a run, checkpoint or policy directory"), "{err}");

    // Wrong robot.
    let policy = CheckpointPolicy::load(&out).expect("policy");
    let err = policy.check_robot("g1", robot("g1").dof()).expect_err("g1");
    assert!(err.to_string().contains("trained for bruce, not g1"), "{err}");
    let g1 = robot("g1");
    let err = evaluate_checkpoint(&out, &[standing(&g1, 30, "g1-stand")], &EvalOptions::default(), None)
        .expect_err("g1 track");
    assert!(err.to_string().contains("g1"), "{err}");

    // Corrupt files, each in a copy of the policy directory.
    let copy = |name: &str| {
        let dst = out.join(name);
        std::fs::create_dir_all(&dst).expect("mkdir");
        for f in ["config.json", "actor.bpk", "normalizer.json"] {
            std::fs::copy(policy_dir.join(f), dst.join(f)).expect("copy");
        }
        dst
    };
    let d = copy("garbage-actor");
    std::fs::write(d.join("actor.bpk"), b"definitely not burnpack").expect("write");
    let err = CheckpointPolicy::load(&d).expect_err("garbage actor");
    assert!(matches!(err, LearnError::CorruptCheckpoint { .. }), "{err}");
    assert!(err.to_string().contains("actor.bpk"), "{err}");

    let d = copy("truncated-actor");
    let bytes = std::fs::read(d.join("actor.bpk")).expect("read");
    std::fs::write(d.join("actor.bpk"), &bytes[..bytes.len() / 2]).expect("write");
    let err = CheckpointPolicy::load(&d).expect_err("truncated actor");
    assert!(matches!(err, LearnError::CorruptCheckpoint { .. }), "{err}");

    let d = copy("bad-config");
    std::fs::write(d.join("config.json"), "{\"format\": 1, \"robot\": ").expect("write");
    let err = CheckpointPolicy::load(&d).expect_err("bad config");
    assert!(err.to_string().contains("config.json") && err.to_string().contains("corrupt"), "{err}");

    let d = copy("no-normalizer");
    std::fs::remove_file(d.join("normalizer.json")).expect("rm");
    let err = CheckpointPolicy::load(&d).expect_err("missing normaliser");
    assert!(err.to_string().contains("normalizer.json") && err.to_string().contains("missing"), "{err}");

    // latest.json naming a checkpoint that is gone.
    std::fs::remove_dir_all(&ckpt).expect("rm");
    let err = CheckpointPolicy::load(&out).expect_err("dangling latest");
    assert!(err.to_string().contains("does not exist"), "{err}");
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn an_exported_checkpoint_plays_like_its_run_and_never_overwrites() {
    use ictrl_sim::env::Policy;
    let bruce = robot("bruce");
    let out = tmpdir("export-run");
    train(quick_config("bruce", 1), vec![standing(&bruce, 40, "stand")], &out, false, Arc::new(AtomicBool::new(false)), |_| {})
        .expect("train");
    let shipped = tmpdir("export-out").join("bruce-stand");
    let from = checkpoint::export(&out, &shipped).expect("export");
    assert_eq!(Some(from), checkpoint::latest_dir(&out).expect("latest"));
    for f in ["policy/config.json", "policy/actor.bpk", "policy/normalizer.json", "config.json", "metrics.jsonl"] {
        assert!(shipped.join(f).is_file(), "export has {f}");
    }
    assert!(!shipped.join("optimizer.bpk").exists(), "no optimizer state in a shipped checkpoint");
    let mut a = CheckpointPolicy::load(&out).expect("run policy");
    let mut b = CheckpointPolicy::load(&shipped).expect("exported policy");
    let obs: Vec<f32> = (0..a.obs_dim()).map(|i| (i as f32 * 0.37).sin()).collect();
    assert_eq!(a.act(&obs), b.act(&obs), "the same actions, bit for bit");
    let before = std::fs::read(shipped.join("policy/actor.bpk")).expect("read");
    let err = checkpoint::export(&out, &shipped).expect_err("existing folder");
    assert!(err.to_string().contains("already exists"), "{err}");
    assert_eq!(std::fs::read(shipped.join("policy/actor.bpk")).expect("read"), before, "nothing overwritten");
    let err = checkpoint::export(&tmpdir("export-empty"), &shipped.with_file_name("x")).expect_err("no run");
    assert!(matches!(err, LearnError::MissingCheckpoint { .. }), "{err}");
}

/// Batch-1 calls (matrix-vector products) and batched calls (matrix products) of the shipped policy agree.
#[test]
fn the_shipped_policy_acts_the_same_one_at_a_time_and_in_batches() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../checkpoints/bruce-walk");
    let policy = CheckpointPolicy::load(&dir).expect("shipped policy");
    let d = policy.obs_dim();
    let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(4);
    for _ in 0..10 {
        let obs: Vec<f32> = (0..d).map(|_| rand::Rng::random_range(&mut rng, -1.0..1.0)).collect();
        let one = policy.act_batch(&obs).expect("one");
        let two = policy.act_batch(&[obs.clone(), obs.clone()].concat()).expect("batch");
        let scale = one.iter().fold(0f32, |m, v| m.max(v.abs()));
        for (a, b) in one.iter().zip(&two[..policy.dof()]).chain(one.iter().zip(&two[policy.dof()..])) {
            assert!((a - b).abs() <= 1e-4 * scale.max(1.0), "{a} vs {b}");
        }
    }
}

/// Policies written before the observation layout was recorded read the layout they were trained on (`v1`),
/// and the environment they play in follows them.
#[test]
fn a_policy_from_before_observation_versions_plays_with_the_first_layout() {
    use ictrl_sim::env::{EnvConfig, ObsVersion, Policy};
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../checkpoints/bruce-walk");
    let config = std::fs::read_to_string(dir.join("policy/config.json")).expect("policy config");
    assert!(!config.contains("\"observation\""), "the shipped policy predates the field");
    let policy = CheckpointPolicy::load(&dir).expect("shipped policy");
    assert_eq!(policy.observation(), Some(ObsVersion::V1));
    assert_eq!(policy.obs_dim(), ObsLayout::actor(ObsVersion::V1, policy.dof()).size());
    policy.check_robot("bruce", policy.dof()).expect("fits bruce");
    assert_ne!(ObsLayout::actor(ObsVersion::V2, policy.dof()).size(), policy.obs_dim());
    assert_eq!(EnvConfig::evaluation().observation, ObsVersion::V2, "new environments are v2");
    assert_eq!(EnvConfig::evaluation().for_policy(&policy).observation, ObsVersion::V1);
}
