//! FNV-1a (64 bit): the content hash of map files (manifests, file metadata, resume checks) and
//! the fingerprints of other byte streams (demonstration steps, target sets of the planners).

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
