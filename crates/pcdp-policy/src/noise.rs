//! Where a decision's Gaussian noise comes from: a seeded stream ([`SeededNoise`], ChaCha8 and
//! the standard normal of `rand_distr`), or noise recorded elsewhere ([`RecordedNoise`], which
//! the parity tests give both the torch and the Rust sampler).

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

use crate::error::PolicyError;

/// A source of standard normal noise, drawn in the order a decision needs it.
pub trait Noise {
    /// Fills `out` with the next `out.len()` standard normal values.
    fn fill(&mut self, out: &mut [f32]) -> Result<(), PolicyError>;
}

/// Seeded noise: the same seed gives the same values on any machine and thread count.
#[derive(Clone, Debug)]
pub struct SeededNoise(ChaCha8Rng);

impl SeededNoise {
    /// The stream of `seed`.
    pub fn new(seed: u64) -> Self {
        Self(ChaCha8Rng::seed_from_u64(seed))
    }
}

impl Noise for SeededNoise {
    fn fill(&mut self, out: &mut [f32]) -> Result<(), PolicyError> {
        for v in out {
            *v = StandardNormal.sample(&mut self.0);
        }
        Ok(())
    }
}

/// Noise given in advance, consumed front to back; running out is an error.
#[derive(Clone, Debug)]
pub struct RecordedNoise {
    values: Vec<f32>,
    at: usize,
}

impl RecordedNoise {
    /// Noise `values`, used in order.
    pub fn new(values: Vec<f32>) -> Self {
        Self { values, at: 0 }
    }

    /// Values not used yet.
    pub fn remaining(&self) -> usize {
        self.values.len() - self.at
    }
}

impl Noise for RecordedNoise {
    fn fill(&mut self, out: &mut [f32]) -> Result<(), PolicyError> {
        let end = self.at + out.len();
        if end > self.values.len() {
            return Err(PolicyError::Input(format!(
                "the recorded noise holds {} values, the decision needs at least {end}",
                self.values.len()
            )));
        }
        out.copy_from_slice(&self.values[self.at..end]);
        self.at = end;
        Ok(())
    }
}
