//! The model's own description, as a checkpoint stores it: `pcdp.config.ModelConfig` (JSON in
//! the safetensors metadata) and the observation/action contract its weights were trained with.

use serde::{Deserialize, Serialize};

/// Sizes of the graph encoder and the denoiser, horizons and the planner vocabulary: the fields
/// of Python's `pcdp.config.ModelConfig`, read from a checkpoint (unknown fields are an error).
#[derive(Clone, Debug, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ModelConfig {
    /// Node feature columns (5: dx, dy, utility, guidepost, occupancy).
    pub node_features: usize,
    /// Width of the graph encoder.
    pub encoder_dim: usize,
    /// Encoder blocks.
    pub encoder_layers: usize,
    /// Heads of the encoder's attention (neighbour attention and pooling).
    pub encoder_heads: usize,
    /// Encoder feed-forward width.
    pub encoder_ff: usize,
    /// `"attention"` (DARE's neighbour attention) or `"mean"` (message passing by the mean).
    pub encoder_mixing: Mixing,
    /// Fourier position octaves (0: raw features only).
    #[serde(default)]
    pub position_octaves: usize,
    /// Most graph neighbours of a node (the neighbourhood, itself included).
    pub max_degree: usize,
    /// Width of the latents and the denoiser.
    pub model_dim: usize,
    /// Denoiser decoder layers.
    pub denoiser_layers: usize,
    /// Denoiser attention heads.
    pub denoiser_heads: usize,
    /// Denoiser feed-forward width.
    pub denoiser_ff: usize,
    /// Dropout of training (unused at inference).
    pub dropout: f64,
    /// Observation frames `T_o`.
    pub obs_horizon: usize,
    /// Predicted steps `T_p`.
    pub pred_horizon: usize,
    /// Dimension of one encoded step.
    pub action_dim: usize,
    /// Whether the denoiser sees a planner token (PCDP) or not (DARE).
    pub condition_on_planner: bool,
    /// Whether the planner embedding biases the pooling query.
    #[serde(default)]
    pub planner_pooling: bool,
    /// What the denoiser predicts.
    pub prediction: Prediction,
    /// Whether the network has the auxiliary action head (never used for sampling).
    #[serde(default)]
    pub action_head: bool,
    /// The planner vocabulary, in id order; the null id is its length.
    pub planners: Vec<String>,
}

/// How encoder nodes combine their graph neighbours.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Mixing {
    /// Multi-head attention over the gathered neighbours (DARE's).
    Attention,
    /// A node's own projection plus the mean of its neighbours' projections.
    Mean,
}

/// What the denoiser predicts.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Prediction {
    /// The noise (DARE's and the paper's choice).
    Epsilon,
    /// The clean actions.
    Sample,
}

/// The observation and action contract of the weights (`pcdp.checkpoint.CONTRACT`); a file
/// trained with other numbers is refused.
#[derive(Clone, Debug, PartialEq, Deserialize)]
pub struct Contract {
    /// `dx`, `dy` features are metres divided by this.
    pub feature_scale_m: f64,
    /// `utility` is visible frontier points divided by this.
    pub utility_scale: f64,
    /// Lattice spacing in metres.
    pub lattice_m: f64,
    /// Largest lattice offset per axis.
    pub max_offset: i64,
    /// Node feature columns.
    pub node_features: usize,
    /// Observation frames.
    pub obs_horizon: usize,
    /// Predicted steps.
    pub pred_horizon: usize,
}

impl Contract {
    /// The numbers of this build (the simulator's observation and action encoding).
    pub fn this_build() -> Self {
        Self {
            feature_scale_m: pcdp_graph::observation::POSITION_SCALE_M,
            utility_scale: pcdp_graph::observation::UTILITY_SCALE,
            lattice_m: pcdp_graph::lattice::NODE_SPACING_M,
            max_offset: MAX_OFFSET as i64,
            node_features: pcdp_graph::observation::NODE_FEATURES,
            obs_horizon: pcdp_sim::frames::OBS_HORIZON,
            pred_horizon: pcdp_sim::frames::PRED_HORIZON,
        }
    }
}

/// Largest lattice offset per axis of an action component.
pub const MAX_OFFSET: i32 = 2;
/// Values of one action component (a 5-way one-hot).
pub const NUM_BINS: usize = 2 * MAX_OFFSET as usize + 1;
/// The window index of the current action (`T_o - 1`).
pub const CURRENT_STEP: usize = pcdp_sim::frames::OBS_HORIZON - 1;

/// Upper bounds of the sizes (as `pcdp.config.SIZE_LIMITS`): a lying config cannot make
/// loading allocate without bound.
const SIZE_LIMITS: usize = 65_536;

/// The most planner classes a model may name (its planner vocabulary; the null id is one past
/// the last): Python's `pcdp.constants.MAX_PLANNERS`.
pub const MAX_PLANNERS: usize = 256;

impl ModelConfig {
    /// The null (planner-agnostic) id: one past the last planner.
    pub fn null_id(&self) -> usize {
        self.planners.len()
    }

    /// Condition tokens of the denoiser's memory, the time token included.
    pub fn cond_tokens(&self) -> usize {
        1 + self.obs_horizon + usize::from(self.condition_on_planner)
    }

    /// Why this config cannot be run here, if it cannot.
    pub fn problem(&self) -> Option<String> {
        let sizes = [
            ("node_features", self.node_features),
            ("encoder_dim", self.encoder_dim),
            ("encoder_layers", self.encoder_layers),
            ("encoder_heads", self.encoder_heads),
            ("encoder_ff", self.encoder_ff),
            ("model_dim", self.model_dim),
            ("denoiser_layers", self.denoiser_layers),
            ("denoiser_heads", self.denoiser_heads),
            ("denoiser_ff", self.denoiser_ff),
            ("pred_horizon", self.pred_horizon),
        ];
        if let Some((name, v)) = sizes.iter().find(|(_, v)| *v == 0 || *v > SIZE_LIMITS) {
            return Some(format!("{name} = {v} is outside 1..={SIZE_LIMITS}"));
        }
        if !self.encoder_dim.is_multiple_of(self.encoder_heads) {
            return Some(format!(
                "encoder_dim {} is not divisible by encoder_heads {}",
                self.encoder_dim, self.encoder_heads
            ));
        }
        if !self.model_dim.is_multiple_of(self.denoiser_heads) || !self.model_dim.is_multiple_of(2)
        {
            return Some(format!(
                "model_dim {} must be even and divisible by denoiser_heads {}",
                self.model_dim, self.denoiser_heads
            ));
        }
        if self.position_octaves > 16 {
            return Some(format!(
                "position_octaves {} is above 16",
                self.position_octaves
            ));
        }
        if self.planners.is_empty() || self.planners.len() > MAX_PLANNERS {
            return Some(format!(
                "{} planners; a model names 1 to {MAX_PLANNERS}",
                self.planners.len()
            ));
        }
        if self.planner_pooling && !self.condition_on_planner {
            return Some("planner_pooling needs condition_on_planner".into());
        }
        let contract = Contract::this_build();
        if self.node_features != contract.node_features
            || self.obs_horizon != contract.obs_horizon
            || self.pred_horizon != contract.pred_horizon
            || self.action_dim != 2 * NUM_BINS
        {
            return Some(format!(
                "node_features {}, obs_horizon {}, pred_horizon {}, action_dim {}: this build \
                 observes {} features over {} frames and predicts {} steps of {} values",
                self.node_features,
                self.obs_horizon,
                self.pred_horizon,
                self.action_dim,
                contract.node_features,
                contract.obs_horizon,
                contract.pred_horizon,
                2 * NUM_BINS
            ));
        }
        None
    }
}
