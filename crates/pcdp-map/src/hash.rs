//! The project's hashes. FNV-1a (64 bit): the content hash of map files (manifests, file
//! metadata, resume checks) and the fingerprints of other byte streams (demonstration steps,
//! target sets of the planners). SplitMix64's mixer: the stateless seed mixer (episode seeds,
//! hold-out hashes, map permutations) and the output of `pcdp_rerank`'s SplitMix64 generator.

/// FNV-1a's offset basis.
const OFFSET: u64 = 0xcbf2_9ce4_8422_2325;
/// FNV-1a's prime.
const PRIME: u64 = 0x0100_0000_01b3;

/// FNV-1a (64 bit) of `bytes`.
///
/// ```
/// use pcdp_map::hash::fnv1a64;
/// assert_eq!(fnv1a64(b""), 0xcbf2_9ce4_8422_2325);
/// assert_eq!(fnv1a64(b"a"), 0xaf63_dc4c_8601_ec8c);
/// ```
pub fn fnv1a64(bytes: &[u8]) -> u64 {
    let mut h = Fnv1a::new();
    h.write(bytes.iter().copied());
    h.finish()
}

/// FNV-1a (64 bit) over bytes fed in pieces.
///
/// ```
/// use pcdp_map::hash::{Fnv1a, fnv1a64};
/// let mut h = Fnv1a::new();
/// h.write(*b"ab");
/// h.write(*b"c");
/// assert_eq!(h.finish(), fnv1a64(b"abc"));
/// ```
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Fnv1a(u64);

impl Default for Fnv1a {
    fn default() -> Self {
        Self::new()
    }
}

impl Fnv1a {
    /// The hash of no bytes.
    pub fn new() -> Self {
        Self(OFFSET)
    }

    /// Feeds `bytes`.
    pub fn write(&mut self, bytes: impl IntoIterator<Item = u8>) {
        for b in bytes {
            self.0 = (self.0 ^ u64::from(b)).wrapping_mul(PRIME);
        }
    }

    /// The hash of everything fed so far.
    pub fn finish(self) -> u64 {
        self.0
    }
}

/// SplitMix64's increment of the state per output (2^64 / the golden ratio).
pub const GOLDEN_GAMMA: u64 = 0x9E37_79B9_7F4A_7C15;

/// The next output of a SplitMix64 generator in state `x` (so the first output of
/// `pcdp_rerank::SplitMix64::new(x)`): the state advanced by [`GOLDEN_GAMMA`], then mixed. Also
/// the project's stateless seed mixer (episode seeds, hold-out hashes, map permutations).
///
/// ```
/// use pcdp_map::hash::splitmix64;
/// assert_eq!(splitmix64(0), 0xE220_A839_7B1D_CDAF);
/// ```
pub fn splitmix64(x: u64) -> u64 {
    let mut z = x.wrapping_add(GOLDEN_GAMMA);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}
