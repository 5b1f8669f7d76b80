//! Fuzzing the BVH parser and the human-motion conversion with structure-aware mutations of shipped clips:
//! every input is accepted or refused with a message naming a line of the file, never a panic.
//! `cargo run --release -p ictrl-motions --example fuzz_bvh -- 1000000` runs the long version.

mod common;

#[path = "common/mutate.rs"]
mod mutate;

use rand::SeedableRng;

#[test]
fn ten_thousand_mutated_clips_are_accepted_or_refused_with_a_line_never_a_panic() {
    let library = common::library();
    let texts: Vec<String> =
        ["cmu_02_01", "cmu_05_02", "cmu_09_01"].iter().map(|id| common::clip_text(&library, id)).collect();
    let corpus = mutate::corpus(&texts, 30);
    for base in &corpus {
        assert_eq!(mutate::check(base), Ok(mutate::Outcome::Accepted), "the seed inputs are valid");
    }
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(2026);
    let (mut refused, mut accepted) = (0, 0);
    for k in 0..10_000 {
        let input = mutate::mutate(&corpus[k % corpus.len()], &mut rng);
        match mutate::check(&input) {
            Ok(mutate::Outcome::Accepted) => accepted += 1,
            Ok(_) => refused += 1,
            Err(e) => panic!("input {k}: {e}\n--- input ---\n{input}"),
        }
    }
    // The mutations must reach both sides of the parser, or the test measures nothing.
    assert!(refused > 1_000 && accepted > 100, "{refused} refused, {accepted} accepted");
}
