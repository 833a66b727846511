//! The learned policies without Python: a shipped checkpoint (safetensors: weights, config,
//! contract) read directly, the graph encoder and denoiser of every shipped architecture (their
//! linear layers over weights packed once, [`kernel`]; attention vectorised across tokens,
//! [`attention`]), the DDIM/DDPM reverse processes as training defines them, planner-id
//! conditioning, the null id, classifier-free guidance and the frame cache.
//!
//! One definition of each architecture wins: the torch modules (`python/pcdp/model`) train;
//! this crate mirrors their inference, and `tests/python/test_runtime_parity.py` pins the two
//! together (every shipped model, both samplers, the same noise, 1e-4).

pub mod attention;
pub mod checkpoint;
pub mod config;
pub mod denoiser;
pub mod dump;
pub mod encoder;
pub mod error;
pub mod kernel;
pub mod learned;
pub mod math;
pub mod method;
pub mod moments;
pub mod nn;
pub mod noise;
pub mod policy;
pub mod schedule;
pub mod sleef;

pub use config::ModelConfig;
pub use encoder::FrameInput;
pub use error::PolicyError;
pub use learned::{LearnedDriver, ResolvedMethod, run_episode};
pub use method::{LearnedMethod, Method, PRESETS};
pub use noise::{Noise, RecordedNoise, SeededNoise};
pub use policy::{Actions, Network, Policy};
pub use schedule::{Sampler, SamplerKind};
