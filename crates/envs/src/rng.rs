//! The reset-noise RNG: ChaCha8, seedable and serialisable.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use crate::env::RngState;

/// Seeds the RNG the way every env does: from a u64 seed.
pub fn seeded(seed: u64) -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(seed)
}

/// The state of `rng`, to store in a checkpoint.
pub fn save(rng: &ChaCha8Rng) -> RngState {
    RngState { seed: rng.get_seed(), stream: rng.get_stream(), word_pos: rng.get_word_pos() }
}

/// Rebuilds an RNG from [`save`]'s output; it continues exactly where the saved one was.
pub fn restore(state: &RngState) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::from_seed(state.seed);
    rng.set_stream(state.stream);
    rng.set_word_pos(state.word_pos);
    rng
}
