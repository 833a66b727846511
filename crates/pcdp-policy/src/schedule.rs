//! The reverse diffusion process exactly as training defines it (`pcdp.diffusion`): diffusers'
//! `DDPMScheduler` / `DDIMScheduler` with 100 training steps, squared-cosine betas
//! (`betas_for_alpha_bar`, float64 then float32), `leading` timestep spacing, samples clipped to
//! [-1, 1], DDPM's `fixed_small` variance and DDIM with `eta = 0`, `set_alpha_to_one`. Each
//! step's coefficients are computed once, in float32 as the schedulers compute them.

use std::fmt;
use std::str::FromStr;

use crate::config::Prediction;
use crate::error::PolicyError;

/// Diffusion steps of training.
pub const NUM_TRAIN_TIMESTEPS: usize = 100;

/// Which reverse process and how many steps (`ddim:10`, `ddpm:100`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(try_from = "String", into = "String")]
pub struct Sampler {
    /// DDIM (deterministic, few steps) or DDPM (the paper's, stochastic).
    pub kind: SamplerKind,
    /// Inference steps, 1..=100.
    pub steps: usize,
}

/// The two reverse processes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum SamplerKind {
    /// Denoising diffusion implicit models, `eta = 0`.
    Ddim,
    /// Denoising diffusion probabilistic models, `fixed_small` variance.
    Ddpm,
}

impl Sampler {
    /// DDIM with 10 steps: the fast default of every command.
    pub const DEFAULT: Sampler = Sampler {
        kind: SamplerKind::Ddim,
        steps: 10,
    };
}

impl Default for Sampler {
    fn default() -> Self {
        Self::DEFAULT
    }
}

impl fmt::Display for Sampler {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let kind = match self.kind {
            SamplerKind::Ddim => "ddim",
            SamplerKind::Ddpm => "ddpm",
        };
        write!(f, "{kind}:{}", self.steps)
    }
}

impl FromStr for Sampler {
    type Err = PolicyError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let bad = || {
            PolicyError::Invalid(format!(
                "sampler must be ddim:N or ddpm:N with N in 1..={NUM_TRAIN_TIMESTEPS}, got {s:?}"
            ))
        };
        let (kind, steps) = s.split_once(':').ok_or_else(bad)?;
        let kind = match kind {
            "ddim" => SamplerKind::Ddim,
            "ddpm" => SamplerKind::Ddpm,
            _ => return Err(bad()),
        };
        let steps: usize = steps.parse().map_err(|_| bad())?;
        if !(1..=NUM_TRAIN_TIMESTEPS).contains(&steps) {
            return Err(bad());
        }
        Ok(Self { kind, steps })
    }
}

impl TryFrom<String> for Sampler {
    type Error = PolicyError;
    fn try_from(s: String) -> Result<Self, Self::Error> {
        s.parse()
    }
}

impl From<Sampler> for String {
    fn from(s: Sampler) -> String {
        s.to_string()
    }
}

/// One reverse step's timestep and coefficients.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Step {
    /// The timestep (the denoiser's input).
    pub t: usize,
    /// `sqrt(alpha_bar_t)`.
    pub sqrt_alpha: f32,
    /// `sqrt(1 - alpha_bar_t)`.
    pub sqrt_beta: f32,
    /// Coefficient of the (clipped) clean prediction.
    pub c_orig: f32,
    /// DDIM: of the implied noise; DDPM: of the current sample.
    pub c_other: f32,
    /// DDPM's noise scale (None at `t = 0` and for DDIM).
    pub sigma: Option<f32>,
}

/// `alphas_cumprod` of the squared-cosine schedule, float32.
pub fn alphas_cumprod() -> Vec<f32> {
    let alpha_bar = |t: f64| {
        ((t + 0.008) / 1.008 * std::f64::consts::PI / 2.0)
            .cos()
            .powi(2)
    };
    let n = NUM_TRAIN_TIMESTEPS as f64;
    // `torch.cumprod` of the float32 alphas: the running product in float64, each rounded.
    let mut acc = 1.0f64;
    (0..NUM_TRAIN_TIMESTEPS)
        .map(|i| {
            let (t1, t2) = (i as f64 / n, (i + 1) as f64 / n);
            let beta = (1.0 - alpha_bar(t2) / alpha_bar(t1)).min(0.999) as f32;
            acc *= (1.0 - beta) as f64;
            acc as f32
        })
        .collect()
}

/// The timesteps of `steps` inference steps, `leading` spacing, largest first.
pub fn timesteps(steps: usize) -> Vec<usize> {
    let ratio = NUM_TRAIN_TIMESTEPS / steps;
    (0..steps).rev().map(|i| i * ratio).collect()
}

impl Sampler {
    /// Every reverse step in order.
    pub fn steps(&self) -> Vec<Step> {
        let ac = alphas_cumprod();
        let ts = timesteps(self.steps);
        let ratio = NUM_TRAIN_TIMESTEPS / self.steps;
        ts.iter()
            .enumerate()
            .map(|(i, &t)| {
                let alpha_t = ac[t];
                let beta_t = 1.0 - alpha_t;
                match self.kind {
                    SamplerKind::Ddim => {
                        let alpha_prev = t.checked_sub(ratio).map_or(1.0, |p| ac[p]);
                        Step {
                            t,
                            sqrt_alpha: alpha_t.sqrt(),
                            sqrt_beta: beta_t.sqrt(),
                            c_orig: alpha_prev.sqrt(),
                            c_other: (1.0 - alpha_prev).sqrt(),
                            sigma: None,
                        }
                    }
                    SamplerKind::Ddpm => {
                        let alpha_prev = ts.get(i + 1).map_or(1.0, |&p| ac[p]);
                        let beta_prev = 1.0 - alpha_prev;
                        let current_alpha = alpha_t / alpha_prev;
                        let current_beta = 1.0 - current_alpha;
                        let sigma =
                            (t > 0).then(|| (beta_prev / beta_t * current_beta).max(1e-20).sqrt());
                        Step {
                            t,
                            sqrt_alpha: alpha_t.sqrt(),
                            sqrt_beta: beta_t.sqrt(),
                            c_orig: alpha_prev.sqrt() * current_beta / beta_t,
                            c_other: current_alpha.sqrt() * beta_prev / beta_t,
                            sigma,
                        }
                    }
                }
            })
            .collect()
    }

    /// Noise tensors a decision draws: the initial sample, then one per DDPM step with `t > 0`.
    pub fn noise_draws(&self) -> usize {
        1 + self.steps().iter().filter(|s| s.sigma.is_some()).count()
    }
}

/// One reverse step applied to `x` in place, given the network's output `out` (the noise or
/// the clean actions, as `prediction` says) and, for DDPM, the step's `noise`.
pub fn apply(
    step: &Step,
    prediction: Prediction,
    kind: SamplerKind,
    x: &mut [f32],
    out: &[f32],
    noise: Option<&[f32]>,
) {
    for (i, (xv, &o)) in x.iter_mut().zip(out).enumerate() {
        let orig = match prediction {
            Prediction::Epsilon => (*xv - step.sqrt_beta * o) / step.sqrt_alpha,
            Prediction::Sample => o,
        };
        let clipped = orig.clamp(-1.0, 1.0);
        *xv = match kind {
            SamplerKind::Ddim => {
                let eps = match prediction {
                    Prediction::Epsilon => o,
                    Prediction::Sample => (*xv - step.sqrt_alpha * orig) / step.sqrt_beta,
                };
                step.c_orig * clipped + step.c_other * eps
            }
            SamplerKind::Ddpm => {
                let mut v = step.c_orig * clipped + step.c_other * *xv;
                if let (Some(sigma), Some(n)) = (step.sigma, noise) {
                    v += sigma * n[i];
                }
                v
            }
        };
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn samplers_parse_and_print_and_refuse_out_of_range_steps() {
        let s: Sampler = "ddpm:100".parse().unwrap();
        assert_eq!(
            (s.kind, s.steps, s.to_string()),
            (SamplerKind::Ddpm, 100, "ddpm:100".into())
        );
        for bad in [
            "ddim:0",
            "ddim:101",
            "ddim:1000000",
            "ddim",
            "euler:10",
            "ddim:-1",
            "ddim:x",
        ] {
            assert!(bad.parse::<Sampler>().is_err(), "{bad}");
        }
    }

    #[test]
    fn leading_timesteps_and_the_cosine_schedule() {
        assert_eq!(timesteps(10), [90, 80, 70, 60, 50, 40, 30, 20, 10, 0]);
        assert_eq!(timesteps(30).first(), Some(&87));
        let ac = alphas_cumprod();
        assert!(ac.windows(2).all(|w| w[1] < w[0]) && ac[0] < 1.0 && ac[99] > 0.0);
        // DDIM ends on alpha_prev = 1 (set_alpha_to_one): the last step returns the clean sample.
        let last = *Sampler::DEFAULT.steps().last().unwrap();
        assert_eq!((last.t, last.c_orig, last.c_other), (0, 1.0, 0.0));
        let ddpm: Sampler = "ddpm:100".parse().unwrap();
        assert_eq!(ddpm.noise_draws(), 100);
        assert_eq!(Sampler::DEFAULT.noise_draws(), 1);
    }
}
