//! A vehicle's seeded random stream, made on first use.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// Stream `stream` of the ChaCha8 generator seeded with `seed`, built the
/// first time it is drawn from: the same numbers as one built up front
/// (its state depends on the seed and stream alone), but a vehicle whose
/// stream is never drawn from (calm air, exact sensors) holds 24 bytes
/// instead of the generator's 300-odd. Two streams are equal when they
/// name the same stream and are both unbuilt or both built and at the same
/// place.
#[derive(Debug, Clone, PartialEq)]
pub struct LazyStream {
    seed: u64,
    stream: u64,
    rng: Option<Box<ChaCha8Rng>>,
}

impl LazyStream {
    /// Stream `stream` of the generator seeded with `seed`.
    pub fn new(seed: u64, stream: u64) -> Self {
        Self {
            seed,
            stream,
            rng: None,
        }
    }

    /// The generator, built now if this is its first use.
    #[inline]
    pub fn rng(&mut self) -> &mut ChaCha8Rng {
        self.rng.get_or_insert_with(|| {
            let mut rng = ChaCha8Rng::seed_from_u64(self.seed);
            rng.set_stream(self.stream);
            Box::new(rng)
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::Rng;

    #[test]
    fn a_lazy_stream_draws_what_a_stream_built_up_front_draws() {
        let mut eager = ChaCha8Rng::seed_from_u64(42);
        eager.set_stream(7 | 1 << 62);
        let mut lazy = LazyStream::new(42, 7 | 1 << 62);
        let mut copy = lazy.clone();
        for _ in 0..100 {
            let x: u64 = eager.random();
            assert_eq!(lazy.rng().random::<u64>(), x);
        }
        // A clone taken before the first draw starts from the top.
        let mut again = ChaCha8Rng::seed_from_u64(42);
        again.set_stream(7 | 1 << 62);
        assert_eq!(copy.rng().random::<u64>(), again.random::<u64>());
    }
}
