//! Weights of the joint score.

use crate::error::{RerankError, Result};

/// Weights of the joint score of a combination `C` of one candidate per agent:
///
/// `S(C) = overlap·Ω(C) + travel·D(C) − gain·G(C) + conflict·K(C)`
///
/// where `Ω` sums `|cells(c_i) ∩ cells(c_j)|` over agent pairs, `D` sums travel
/// costs (metres), `G` sums predicted gains and `K` counts, over agent pairs,
/// the step indices at which the two candidates' waypoints are within
/// `conflict_distance` metres. The paper's defaults are `overlap = 1.0`,
/// `travel = 0.02`, with gain and conflict off.
///
/// ```
/// use pcdp_rerank::Weights;
/// let w = Weights::default();
/// assert_eq!((w.overlap, w.travel, w.gain, w.conflict), (1.0, 0.02, 0.0, 0.0));
/// assert!(Weights { travel: f64::NAN, ..w }.validate().is_err());
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Weights {
    /// `λ_overlap`, per shared cell.
    pub overlap: f64,
    /// `λ_travel`, per metre of travel.
    pub travel: f64,
    /// Weight of the predicted gain, subtracted (0 = off).
    pub gain: f64,
    /// Weight per inter-robot conflict (0 = off).
    pub conflict: f64,
    /// Safety distance in metres for the conflict term.
    pub conflict_distance: f64,
}

impl Default for Weights {
    fn default() -> Self {
        Self {
            overlap: 1.0,
            travel: 0.02,
            gain: 0.0,
            conflict: 0.0,
            conflict_distance: 1.0,
        }
    }
}

impl Weights {
    /// Checks that every weight is finite and non-negative.
    pub fn validate(&self) -> Result<()> {
        for (name, value) in [
            ("overlap", self.overlap),
            ("travel", self.travel),
            ("gain", self.gain),
            ("conflict", self.conflict),
            ("conflict_distance", self.conflict_distance),
        ] {
            if !value.is_finite() || value < 0.0 {
                return Err(RerankError::InvalidWeight { name, value });
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rejects_negative_and_nan() {
        let w = Weights::default();
        assert!(w.validate().is_ok());
        assert_eq!(
            Weights { overlap: -1.0, ..w }.validate(),
            Err(RerankError::InvalidWeight {
                name: "overlap",
                value: -1.0
            })
        );
        assert!(
            Weights {
                gain: f64::NAN,
                ..w
            }
            .validate()
            .is_err()
        );
        assert!(
            Weights {
                conflict: f64::INFINITY,
                ..w
            }
            .validate()
            .is_err()
        );
    }
}
