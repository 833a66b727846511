//! A tiny explicit, seedable random number generator (SplitMix64); its mixer and increment are
//! `pcdp_map::hash`'s ([`splitmix64`], [`GOLDEN_GAMMA`]), the project's one home of hashes.

use pcdp_map::hash::{GOLDEN_GAMMA, splitmix64};

/// SplitMix64: 64-bit state, full period, good enough for restarts.
///
/// ```
/// use pcdp_map::hash::splitmix64;
/// use pcdp_rerank::SplitMix64;
/// assert_eq!(splitmix64(7), SplitMix64::new(7).next_u64());
/// let mut a = SplitMix64::new(7);
/// let mut b = SplitMix64::new(7);
/// assert_eq!(a.next_u64(), b.next_u64());
/// assert!(a.below(10) < 10);
/// ```
#[derive(Debug, Clone)]
pub struct SplitMix64 {
    state: u64,
}

impl SplitMix64 {
    /// A generator started from `seed`.
    pub fn new(seed: u64) -> Self {
        Self { state: seed }
    }

    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        let out = splitmix64(self.state);
        self.state = self.state.wrapping_add(GOLDEN_GAMMA);
        out
    }

    /// A value in `0..n` (`n > 0`) by multiply-high.
    pub fn below(&mut self, n: usize) -> usize {
        ((u128::from(self.next_u64()) * n as u128) >> 64) as usize
    }
}
