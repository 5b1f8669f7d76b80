//! The long fuzz run of the BVH parser and the human-motion conversion (the test runs 10,000 inputs):
//! `cargo run --release -p ictrl-motions --example fuzz_bvh -- [INPUTS] [SEED]`. Prints the figures; exits
//! with status 1 and the input on the first panic or malformed error.

#[path = "../tests/common/mod.rs"]
mod common;
#[path = "../tests/common/mutate.rs"]
mod mutate;

use rand::SeedableRng;

fn main() {
    let mut args = std::env::args().skip(1);
    let inputs: usize = args.next().and_then(|a| a.parse().ok()).unwrap_or(1_000_000);
    let seed: u64 = args.next().and_then(|a| a.parse().ok()).unwrap_or(1);
    let library = common::library();
    let ids: Vec<String> = library.list().iter().map(|e| e.id.clone()).collect();
    let texts: Vec<String> = ids.iter().map(|id| common::clip_text(&library, id)).collect();
    let corpus = mutate::corpus(&texts, 30);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let t0 = std::time::Instant::now();
    let mut counts = [0usize; 3];
    for k in 0..inputs {
        let input = mutate::mutate(&corpus[k % corpus.len()], &mut rng);
        match mutate::check(&input) {
            Ok(mutate::Outcome::Accepted) => counts[0] += 1,
            Ok(mutate::Outcome::RefusedByConversion) => counts[1] += 1,
            Ok(mutate::Outcome::Refused) => counts[2] += 1,
            Err(e) => {
                eprintln!("input {k} (seed {seed}): {e}\n--- input ---\n{input}");
                std::process::exit(1);
            }
        }
    }
    println!(
        "{inputs} mutated inputs from {} clips in {:.1} s: {} accepted, {} refused by the conversion, {} refused \
         by the parser with a line; 0 panics",
        corpus.len(),
        t0.elapsed().as_secs_f64(),
        counts[0],
        counts[1],
        counts[2]
    );
}
