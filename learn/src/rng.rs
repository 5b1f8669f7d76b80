//! Seeds and resumable random streams. Every random draw of training comes from a ChaCha8 stream whose
//! position is saved in the checkpoint ([`RngState`]), and every seed is derived from the run seed with
//! [`derive_seed`], so a run is reproducible from its config and resumes where it stopped.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// Purposes of derived seeds (any distinct constants would do; these are fixed forever for
/// reproducibility).
pub mod stream {
    pub const ACTOR_INIT: u64 = 1;
    pub const CRITIC_INIT: u64 = 2;
    pub const APS: u64 = 3;
    pub const ACTIONS: u64 = 4;
    pub const MINIBATCHES: u64 = 5;
    pub const EPISODES: u64 = 6;
    pub const EVAL: u64 = 7;
    pub const AMP_INIT: u64 = 8;
    pub const AMP: u64 = 9;
}

/// SplitMix64 finaliser: a well-mixed 64-bit hash.
pub fn splitmix64(mut x: u64) -> u64 {
    x = x.wrapping_add(0x9E37_79B9_7F4A_7C15);
    x = (x ^ (x >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    x = (x ^ (x >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    x ^ (x >> 31)
}

/// A seed for `purpose` and `index` derived from `seed` (distinct inputs give unrelated seeds).
pub fn derive_seed(seed: u64, purpose: u64, index: u64) -> u64 {
    splitmix64(splitmix64(splitmix64(seed) ^ purpose) ^ index)
}

/// A ChaCha8 stream's full state: seed, stream id and word position.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct RngState {
    pub seed: [u8; 32],
    pub stream: u64,
    /// Word position as a decimal string (it is a `u128`).
    pub word_pos: String,
}

impl RngState {
    pub fn capture(rng: &ChaCha8Rng) -> Self {
        Self { seed: rng.get_seed(), stream: rng.get_stream(), word_pos: rng.get_word_pos().to_string() }
    }

    /// Rebuilds the stream at the saved position.
    pub fn restore(&self) -> Result<ChaCha8Rng, String> {
        let pos: u128 =
            self.word_pos.parse().map_err(|e| format!("random stream position '{}': {e}", self.word_pos))?;
        let mut rng = ChaCha8Rng::from_seed(self.seed);
        rng.set_stream(self.stream);
        rng.set_word_pos(pos);
        Ok(rng)
    }
}

#[cfg(test)]
mod tests {
    use rand::Rng;

    use super::*;

    #[test]
    fn restored_stream_continues_exactly() {
        let mut rng = ChaCha8Rng::seed_from_u64(42);
        let _: Vec<u32> = (0..13).map(|_| rng.random()).collect();
        let state = RngState::capture(&rng);
        let json = serde_json::to_string(&state).expect("json");
        let mut back = serde_json::from_str::<RngState>(&json).expect("json").restore().expect("restore");
        let a: Vec<u64> = (0..20).map(|_| rng.random()).collect();
        let b: Vec<u64> = (0..20).map(|_| back.random()).collect();
        assert_eq!(a, b);
    }

    #[test]
    fn derived_seeds_differ() {
        assert_ne!(derive_seed(1, stream::APS, 0), derive_seed(1, stream::ACTIONS, 0));
        assert_ne!(derive_seed(1, stream::APS, 0), derive_seed(1, stream::APS, 1));
        assert_ne!(derive_seed(1, stream::APS, 0), derive_seed(2, stream::APS, 0));
    }
}
