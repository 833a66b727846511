//! A tiny explicit, seedable random number generator (SplitMix64).

/// SplitMix64's increment of the state per output (2^64 / the golden ratio).
pub const GOLDEN_GAMMA: u64 = 0x9E37_79B9_7F4A_7C15;

/// The next output of a SplitMix64 generator in state `x` (so the first output of
/// `SplitMix64::new(x)`): the state advanced by [`GOLDEN_GAMMA`], then mixed. Also the project's
/// stateless seed mixer (episode seeds, hold-out hashes, map permutations).
///
/// ```
/// use pcdp_rerank::{SplitMix64, splitmix64};
/// assert_eq!(splitmix64(0), 0xE220_A839_7B1D_CDAF);
/// assert_eq!(splitmix64(7), SplitMix64::new(7).next_u64());
/// ```
pub fn splitmix64(x: u64) -> u64 {
    let mut z = x.wrapping_add(GOLDEN_GAMMA);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// SplitMix64: 64-bit state, full period, good enough for restarts.
///
/// ```
/// use pcdp_rerank::SplitMix64;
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
