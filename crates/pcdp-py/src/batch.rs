//! Observations as one padded batch of numpy arrays.
//!
//! Keys: `features` f32 [B, T, N, 5], `node_mask` bool [B, T, N], `neighbours` i64
//! [B, T, N, 25] (graph neighbours, self included, padded with -1), `current` i64 [B, T]. N is
//! the largest node count in the batch.

use numpy::IntoPyArray;
use numpy::ndarray::Array;
use pcdp_graph::Observation;
use pcdp_graph::lattice::NEIGHBOURHOOD;
use pcdp_graph::observation::NODE_FEATURES;
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// One observation frame, from the live graph or from a dataset.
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

impl<'a> From<&'a pcdp_demos::schema::StepObservation> for Frame<'a> {
    fn from(o: &'a pcdp_demos::schema::StepObservation) -> Self {
        Self {
            features: &o.features,
            edges: &o.edges,
            current: o.current,
        }
    }
}

/// Padded arrays of `frames[b][t]`.
#[derive(Debug, Default)]
pub struct PaddedBatch {
    batch: usize,
    frames: usize,
    nodes: usize,
    features: Vec<f32>,
    node_mask: Vec<bool>,
    neighbours: Vec<i64>,
    current: Vec<i64>,
}

impl PaddedBatch {
    /// Pads `frames` (each item holds `T` observations) to their largest node count.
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

    /// The arrays as a Python dict; `squeeze_time` drops the T axis (single frames).
    pub fn into_dict(self, py: Python<'_>, squeeze_time: bool) -> PyResult<Bound<'_, PyDict>> {
        let (b, t, n) = (self.batch, self.frames, self.nodes);
        let shape = |rest: &[usize]| -> Vec<usize> {
            let mut s = vec![b];
            if !squeeze_time {
                s.push(t);
            }
            s.extend_from_slice(rest);
            s
        };
        let err = |e: numpy::ndarray::ShapeError| {
            pyo3::exceptions::PyRuntimeError::new_err(e.to_string())
        };
        let d = PyDict::new(py);
        d.set_item(
            "features",
            Array::from_shape_vec(shape(&[n, NODE_FEATURES]), self.features)
                .map_err(err)?
                .into_pyarray(py),
        )?;
        d.set_item(
            "node_mask",
            Array::from_shape_vec(shape(&[n]), self.node_mask)
                .map_err(err)?
                .into_pyarray(py),
        )?;
        d.set_item(
            "neighbours",
            Array::from_shape_vec(shape(&[n, NEIGHBOURHOOD]), self.neighbours)
                .map_err(err)?
                .into_pyarray(py),
        )?;
        d.set_item(
            "current",
            Array::from_shape_vec(shape(&[]), self.current)
                .map_err(err)?
                .into_pyarray(py),
        )?;
        Ok(d)
    }
}
