//! Training windows: `T_o` observations and `T_p` actions around each decision step.
//!
//! The window of agent `a` at step `t` holds the observations `[o_{t-1}, o_t]` (at `t = 0`,
//! `o_{-1}` is `o_0` repeated, DARE's padding: [`pcdp_sim::frames::frame_steps`], the rule live
//! episodes follow too) and the actions `[a_{t-1}, a_t, …, a_{t+6}]`:
//! the action of the current observation sits at index `T_o - 1 = 1`. `a_{-1}` at the episode
//! start and every action past the episode end are the zero move `(0, 0)` (stay). A step that
//! carries its demonstrator's plan ([`crate::StepRecord::plan`], `pcdp demos --labels plan`)
//! takes `a_{t+1} …` from that plan instead of from the moves executed later (stays past the
//! plan's end): the targets are then a function of what the step's observation holds, not of
//! what the true map showed on the way. One window per agent and step; failed episodes (step
//! limit reached) are skipped unless asked for.

use crate::reader::EpisodeRecord;
use crate::schema::StepObservation;

use pcdp_sim::frames::frame_steps;
pub use pcdp_sim::frames::{OBS_HORIZON, PRED_HORIZON};

/// One training sample: which observations, which actions, which planner.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Window {
    /// Position of the episode in the slice the windows were built from.
    pub position: u32,
    /// Global episode index.
    pub episode: u64,
    /// Agent.
    pub agent: u16,
    /// Current decision step `t`.
    pub t: u32,
    /// Planner class id (the condition `c_t`).
    pub planner: u8,
    /// Steps of the observations `[t-1, t]`, clamped at 0 (the padding repeats step 0).
    pub obs_steps: [u32; OBS_HORIZON],
    /// Lattice actions `(di, dj)` of steps `t-1 ..= t+6`, zero moves outside the episode.
    pub actions: [[i8; 2]; PRED_HORIZON],
}

impl Window {
    /// The window's observations in `episode` (read with full detail), oldest first.
    pub fn observations<'a>(
        &self,
        episode: &'a EpisodeRecord,
    ) -> [Option<&'a StepObservation>; OBS_HORIZON] {
        self.obs_steps.map(|t| {
            episode
                .step(t, self.agent)
                .and_then(|s| s.observation.as_ref())
        })
    }
}

/// The windows of `episodes`, in episode then step then agent order; failed episodes only with
/// `include_failed`.
pub fn build_windows(episodes: &[EpisodeRecord], include_failed: bool) -> Vec<Window> {
    let total: usize = episodes
        .iter()
        .filter(|e| include_failed || e.header.success)
        .map(|e| e.steps.len())
        .sum();
    let mut out = Vec::with_capacity(total);
    for (position, e) in episodes.iter().enumerate() {
        if !include_failed && !e.header.success {
            continue;
        }
        let agents = e.header.agents();
        let steps = e.header.steps as i64;
        let action = |t: i64, a: usize| -> [i8; 2] {
            if t < 0 || t >= steps {
                [0, 0]
            } else {
                e.steps[t as usize * agents + a].action
            }
        };
        for s in &e.steps {
            let t = i64::from(s.t);
            let a = s.agent as usize;
            let mut actions = [[0i8; 2]; PRED_HORIZON];
            for (k, slot) in actions.iter_mut().enumerate() {
                *slot = match (k.checked_sub(OBS_HORIZON), &s.plan) {
                    (Some(ahead), Some(plan)) => plan.get(ahead).copied().unwrap_or([0, 0]),
                    _ => action(t + k as i64 - (OBS_HORIZON as i64 - 1), a),
                };
            }
            let obs_steps = frame_steps(s.t);
            out.push(Window {
                position: position as u32,
                episode: e.header.index,
                agent: s.agent,
                t: s.t,
                planner: s.planner,
                obs_steps,
                actions,
            });
        }
    }
    out
}
