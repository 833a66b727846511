//! `/metrics`: the team's metrics after every step, as JSON messages a Foxglove Plot panel
//! draws (`/metrics.explored_fraction`, `/metrics.travel_m[0]`, ...).
//! With a method that selects among candidates by the `paper` or `frontier_gain` score, the
//! team's selection score of the step too (`/metrics.selection_score`; the tour scores choose
//! by a coverage route and give none).

use foxglove::bytes::BufMut;
use foxglove::{Encode, Schema};
use pcdp_sim::Episode;
use pcdp_sim::metrics::EpisodeMetrics;
use serde::{Deserialize, Serialize};

/// The team's metrics so far, one message per step on `/metrics`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TeamMetrics {
    /// Decision steps taken.
    pub steps: usize,
    /// Known free cells over free cells reachable from the start (0 to 1, never falls).
    pub explored_fraction: f64,
    /// Every agent's travel so far along the graph (m).
    pub travel_m: Vec<f64>,
    /// The longest travel of the team (m).
    pub d_max_m: f64,
    /// The team's total travel (m).
    pub d_sum_m: f64,
    /// Under physics, every robot's driven distance so far (m).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub driven_m: Option<Vec<f64>>,
    /// Whether the stall recovery moves the team this step (proposal-driven methods).
    pub recovering: bool,
    /// The team score of the step's selection among candidates (lower is better), when the
    /// method selects by a score that gives one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub selection_score: Option<f64>,
}

impl TeamMetrics {
    /// The metrics of `ep` now.
    pub fn of(ep: &Episode) -> Self {
        let travel_m = ep.travel_m().to_vec();
        let (d_max_m, d_sum_m, _) = EpisodeMetrics::travel_stats(&travel_m);
        Self {
            steps: ep.steps(),
            explored_fraction: ep.world.explored_rate(),
            travel_m,
            d_max_m,
            d_sum_m,
            driven_m: ep.robots().map(|r| r.driven_m().to_vec()),
            recovering: ep.recovering(),
            selection_score: ep.selection_score(),
        }
    }
}

const SCHEMA: &str = r#"{
  "title": "pcdp.TeamMetrics",
  "type": "object",
  "properties": {
    "steps": {"type": "integer", "description": "decision steps taken"},
    "explored_fraction": {"type": "number", "description": "known free over reachable free cells"},
    "travel_m": {"type": "array", "items": {"type": "number"}, "description": "travel per agent (m)"},
    "d_max_m": {"type": "number", "description": "longest travel (m)"},
    "d_sum_m": {"type": "number", "description": "total travel (m)"},
    "driven_m": {"type": "array", "items": {"type": "number"}, "description": "physics: driven per robot (m)"},
    "recovering": {"type": "boolean", "description": "the stall recovery moves the team"},
    "selection_score": {"type": "number", "description": "team score of the step's selection (lower is better)"}
  },
  "required": ["steps", "explored_fraction", "travel_m", "d_max_m", "d_sum_m", "recovering"]
}"#;

impl Encode for TeamMetrics {
    type Error = serde_json::Error;

    fn get_schema() -> Option<Schema> {
        Some(Schema::new(
            "pcdp.TeamMetrics",
            "jsonschema",
            SCHEMA.as_bytes(),
        ))
    }

    fn get_message_encoding() -> String {
        "json".to_string()
    }

    fn encode(&self, buf: &mut impl BufMut) -> Result<(), Self::Error> {
        serde_json::to_writer(buf.writer(), self)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_schema_is_json_and_names_every_field() {
        let schema: serde_json::Value = serde_json::from_str(SCHEMA).unwrap();
        let m = TeamMetrics {
            steps: 3,
            explored_fraction: 0.25,
            travel_m: vec![1.0, 2.0],
            d_max_m: 2.0,
            d_sum_m: 3.0,
            driven_m: Some(vec![1.5, 2.5]),
            recovering: false,
            selection_score: Some(0.5),
        };
        let mut buf = Vec::new();
        m.encode(&mut buf).unwrap();
        let value: serde_json::Value = serde_json::from_slice(&buf).unwrap();
        for key in value.as_object().unwrap().keys() {
            assert!(schema["properties"].get(key).is_some(), "{key}");
        }
        assert_eq!(serde_json::from_slice::<TeamMetrics>(&buf).unwrap(), m);
    }
}
