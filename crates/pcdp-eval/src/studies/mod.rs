//! Studies built on the simulator beside the evaluation: [`safety`] (collision-aware selection
//! under physics) and [`scenario`] (the paper's two-robot scenario). Each has its own settings,
//! rows and Markdown table; neither writes an evaluation folder.

pub mod safety;
pub mod scenario;

pub use safety::{SafetyConfig, SafetyError, SafetyRow, run_safety_study, safety_episode};
pub use scenario::{ScenarioError, TwoRobotRun, two_robot_run};
