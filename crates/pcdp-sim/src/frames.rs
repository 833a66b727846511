//! What a policy sees at a decision: the last `T_o` observation frames of every agent, and a
//! batch of frames padded to one node count.
//!
//! One padding rule in time, shared by the live episodes (the bindings' `Episode.observe`) and
//! the training windows (`pcdp_demos::windows`): the frames of step `t` are the observations of
//! steps [`frame_steps`]`(t)` = `t - T_o + 1 ..= t`, clamped at 0, so the first step repeats its
//! observation (DARE's padding). One padding rule in space ([`PaddedBatch`]): every frame is
//! padded to the batch's largest node count with zero features, a false node mask and -1
//! neighbours.

use pcdp_graph::Observation;
use pcdp_graph::lattice::NEIGHBOURHOOD;
use pcdp_graph::observation::NODE_FEATURES;

/// Observation horizon `T_o`: frames per decision.
pub const OBS_HORIZON: usize = 2;
/// Prediction horizon `T_p`: actions per predicted trajectory.
pub const PRED_HORIZON: usize = 8;

/// The steps of the frames of step `t`, oldest first: `t - T_o + 1 ..= t`, clamped at 0.
///
/// ```
/// use pcdp_sim::frames::frame_steps;
/// assert_eq!(frame_steps(0), [0, 0]);
/// assert_eq!(frame_steps(5), [4, 5]);
/// ```
pub fn frame_steps(t: u32) -> [u32; OBS_HORIZON] {
    let mut steps = [0u32; OBS_HORIZON];
    for (k, slot) in steps.iter_mut().enumerate() {
        *slot = t.saturating_sub((OBS_HORIZON - 1 - k) as u32);
    }
    steps
}

/// Every agent's frames at one step of a live episode, kept from call to call: observing step
/// `t` after step `t - 1` reuses that step's observations as the older frame; observing the
/// first time, or after a step that was not observed, repeats the current observation (the
/// rule of [`frame_steps`], with the repeated frame standing in for the one not seen).
#[derive(Clone, Debug, Default)]
pub struct FrameHistory {
    last: Option<(usize, [Vec<Observation>; OBS_HORIZON])>,
}

impl FrameHistory {
    /// An empty history.
    pub fn new() -> Self {
        Self::default()
    }

    /// Forgets every frame (a new episode).
    pub fn clear(&mut self) {
        self.last = None;
    }

    /// The frames of `step`, given the current observations `now` (one per agent), oldest
    /// first; asking twice for the same step gives the same frames.
    pub fn frames(
        &mut self,
        step: usize,
        now: Vec<Observation>,
    ) -> &[Vec<Observation>; OBS_HORIZON] {
        let older = match self.last.take() {
            Some((s, [older, _])) if s == step => older,
            Some((s, [_, current])) if s + 1 == step => current,
            _ => now.clone(),
        };
        &self.last.insert((step, [older, now])).1
    }
}

/// One observation frame, from a live graph or from a dataset.
#[derive(Clone, Copy, Debug)]
pub struct Frame<'a> {
    /// Node features.
    pub features: &'a [[f32; NODE_FEATURES]],
    /// Directed edges `(from, to)`, sorted by `from`.
    pub edges: &'a [[u32; 2]],
    /// Index of the agent's node.
    pub current: u32,
}

impl<'a> From<&'a Observation> for Frame<'a> {
    fn from(o: &'a Observation) -> Self {
        Self {
            features: &o.features,
            edges: &o.edges,
            current: o.current,
        }
    }
}

/// Frames `[b][t]` padded to one node count `N`, as flat row-major arrays.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PaddedBatch {
    /// Items `B`.
    pub batch: usize,
    /// Frames per item `T`.
    pub frames: usize,
    /// Nodes per frame `N`.
    pub nodes: usize,
    /// `[B, T, N, NODE_FEATURES]`, zero for padding nodes.
    pub features: Vec<f32>,
    /// `[B, T, N]`, true for real nodes.
    pub node_mask: Vec<bool>,
    /// `[B, T, N, NEIGHBOURHOOD]`: each node's graph neighbours (itself included) in edge
    /// order, -1 after them and for padding nodes.
    pub neighbours: Vec<i64>,
    /// `[B, T]`: index of the agent's node.
    pub current: Vec<i64>,
}

impl PaddedBatch {
    /// Pads `frames` (each item holds `T` frames) to their largest node count.
    pub fn new(frames: &[Vec<Frame<'_>>]) -> Self {
        Self::with_min_nodes(frames, 1)
    }

    /// Pads `frames` to their largest node count or `min_nodes`, whichever is more.
    pub fn with_min_nodes(frames: &[Vec<Frame<'_>>], min_nodes: usize) -> Self {
        let batch = frames.len();
        let t = frames.first().map_or(0, Vec::len);
        let nodes = frames
            .iter()
            .flatten()
            .map(|o| o.features.len())
            .max()
            .unwrap_or(0)
            .max(min_nodes.max(1));
        let mut p = Self {
            batch,
            frames: t,
            nodes,
            features: vec![0.0; batch * t * nodes * NODE_FEATURES],
            node_mask: vec![false; batch * t * nodes],
            neighbours: vec![-1; batch * t * nodes * NEIGHBOURHOOD],
            current: vec![0; batch * t],
        };
        for (b, item) in frames.iter().enumerate() {
            for (f, o) in item.iter().enumerate() {
                let frame = b * t + f;
                p.current[frame] = i64::from(o.current);
                for (i, feat) in o.features.iter().enumerate() {
                    let at = (frame * nodes + i) * NODE_FEATURES;
                    p.features[at..at + NODE_FEATURES].copy_from_slice(feat);
                    p.node_mask[frame * nodes + i] = true;
                }
                // Edges are sorted by source: fill each node's slots in order.
                let mut fill = vec![0usize; o.features.len()];
                for &[from, to] in o.edges {
                    let (from, to) = (from as usize, to as usize);
                    if fill[from] < NEIGHBOURHOOD {
                        p.neighbours[(frame * nodes + from) * NEIGHBOURHOOD + fill[from]] =
                            to as i64;
                        fill[from] += 1;
                    }
                }
            }
        }
        p
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn obs(current: u32) -> Observation {
        Observation {
            features: vec![[current as f32; NODE_FEATURES]; 2],
            edges: vec![[0, 0], [0, 1], [1, 1]],
            current,
            nodes: vec![0, 1],
        }
    }

    #[test]
    fn history_repeats_the_first_frame_then_keeps_the_previous_step() {
        let mut h = FrameHistory::new();
        let at = |h: &mut FrameHistory, step, c| {
            let [a, b] = h.frames(step, vec![obs(c)]);
            (a[0].current, b[0].current)
        };
        assert_eq!(at(&mut h, 0, 10), (10, 10));
        assert_eq!(at(&mut h, 0, 11), (10, 11)); // the same step again
        assert_eq!(at(&mut h, 1, 12), (11, 12));
        assert_eq!(at(&mut h, 3, 13), (13, 13)); // step 2 was not observed
    }

    /// `pcdp-rerank` uses nothing of ours but `pcdp-map`'s hashes, so its benchmark walks
    /// restate the horizon; this ties the two.
    #[test]
    fn the_rerank_benchmark_walks_are_as_long_as_the_prediction_horizon() {
        assert_eq!(pcdp_rerank::bench_support::WALK_STEPS, PRED_HORIZON);
    }

    #[test]
    fn padding_fills_neighbours_in_edge_order() {
        let o = obs(1);
        let p = PaddedBatch::with_min_nodes(&[vec![Frame::from(&o)]], 3);
        assert_eq!((p.batch, p.frames, p.nodes), (1, 1, 3));
        assert_eq!(p.node_mask, [true, true, false]);
        assert_eq!(&p.neighbours[..3], &[0, 1, -1]);
        assert_eq!(p.neighbours[NEIGHBOURHOOD], 1);
        assert_eq!(p.current, [1]);
    }
}
