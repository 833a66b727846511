//! Typed errors for the whole crate.

use thiserror::Error;

/// Everything that can go wrong when building candidates, groups or selections.
///
/// Each variant names the offending value so a caller can report it directly.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum RerankError {
    /// A selector name that is not one of [`crate::Selector::NAMES`].
    #[error("unknown selector {name:?}; known: {known}", known = crate::Selector::NAMES.join(", "))]
    UnknownSelector {
        /// The name given.
        name: String,
    },
    /// The proximity radius was negative or NaN.
    #[error("coordination radius must be a non-negative number, got {radius}")]
    InvalidRadius {
        /// The rejected radius in metres.
        radius: f64,
    },
    /// An agent position had a NaN or infinite coordinate.
    #[error("agent {agent} has a non-finite position ({x}, {y})")]
    InvalidPosition {
        /// Index of the agent.
        agent: usize,
        /// Its x coordinate in metres.
        x: f64,
        /// Its y coordinate in metres.
        y: f64,
    },
    /// A score weight was NaN, infinite or negative.
    #[error("weight `{name}` must be finite and non-negative, got {value}")]
    InvalidWeight {
        /// Name of the weight field.
        name: &'static str,
        /// The rejected value.
        value: f64,
    },
    /// A candidate cost (travel, gain, waypoint) was NaN, infinite or negative.
    #[error("{what} must be finite and non-negative, got {value}")]
    InvalidCost {
        /// Which quantity was rejected.
        what: &'static str,
        /// The rejected value.
        value: f64,
    },
    /// The grid cell size was not a positive finite number.
    #[error("cell size must be positive and finite, got {cell_size}")]
    InvalidCellSize {
        /// The rejected cell size in metres.
        cell_size: f64,
    },
    /// An agent was given no candidate at all.
    #[error("agent {agent} has zero candidates")]
    NoCandidates {
        /// Index of the agent (within the group or team, see context).
        agent: usize,
    },
    /// Two inputs that must have the same length did not.
    #[error("length mismatch for {what}: expected {expected}, found {found}")]
    LengthMismatch {
        /// What was being compared.
        what: &'static str,
        /// The expected length.
        expected: usize,
        /// The actual length.
        found: usize,
    },
    /// A group referenced an agent index outside the team.
    #[error("agent index {agent} is out of range for a team of {agents}")]
    AgentOutOfRange {
        /// The bad index.
        agent: usize,
        /// Team size.
        agents: usize,
    },
    /// An agent appeared in more than one group (or twice in one).
    #[error("agent {agent} appears in more than one group")]
    DuplicateAgent {
        /// The repeated index.
        agent: usize,
    },
    /// An agent appeared in no group.
    #[error("agent {agent} is not in any group")]
    MissingAgent {
        /// The missing index.
        agent: usize,
    },
    /// A group with no agents was given.
    #[error("group {group} is empty")]
    EmptyGroup {
        /// Position of the empty group in the list.
        group: usize,
    },
    /// Exhaustive enumeration was asked for more combinations than allowed.
    #[error("exhaustive search over {agents} agents needs more than {limit} combinations")]
    TooManyCombinations {
        /// Number of agents in the group.
        agents: usize,
        /// The enumeration limit.
        limit: u64,
    },
}

/// Shorthand result type of this crate.
pub type Result<T> = std::result::Result<T, RerankError>;
