//! Per-planner summary of a dataset, from episode headers alone.

use std::fmt;

use serde::Serialize;

use crate::reader::EpisodeRecord;
use crate::schema::EpisodeHeader;

/// Figures of one planner class.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct PlannerStats {
    /// Class name.
    pub planner: String,
    /// Episodes.
    pub episodes: u64,
    /// Episodes fully explored within the step limit.
    pub successes: u64,
    /// Agent steps (decision steps times agents).
    pub steps: u64,
    /// Mean per-agent travel in metres.
    pub mean_travel_m: f64,
    /// Mean explored rate.
    pub mean_explored: f64,
    /// Mean executed lattice action `(di, dj)` over agent steps (from steps by
    /// [`DatasetStats::from_episodes`]; `None` from headers alone).
    pub mean_action: Option<[f64; 2]>,
}

impl PlannerStats {
    /// Successes over episodes.
    pub fn completion_rate(&self) -> f64 {
        if self.episodes == 0 {
            0.0
        } else {
            self.successes as f64 / self.episodes as f64
        }
    }
}

/// The summary of a dataset: one row per planner class present, then the total.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct DatasetStats {
    /// Rows by class id (classes with episodes only).
    pub planners: Vec<PlannerStats>,
    /// All episodes together.
    pub total: PlannerStats,
    /// Bytes of the files, when known.
    pub bytes: Option<u64>,
}

impl DatasetStats {
    /// Summarises episode headers; `classes` names the class ids (the dataset's vocabulary,
    /// see [`crate::classes`]; ids past it count as `?`).
    pub fn from_headers<'a>(
        headers: impl IntoIterator<Item = &'a EpisodeHeader>,
        classes: &[String],
    ) -> Self {
        let unknown = classes.len();
        let mut rows: Vec<PlannerStats> = (classes.iter().map(String::as_str))
            .chain(["?"])
            .map(|name| PlannerStats {
                planner: name.into(),
                ..PlannerStats::default()
            })
            .collect();
        let mut total = PlannerStats {
            planner: "all".into(),
            ..PlannerStats::default()
        };
        for h in headers {
            let row = &mut rows[(h.planner as usize).min(unknown)];
            for r in [&mut *row, &mut total] {
                r.episodes += 1;
                r.successes += u64::from(h.success);
                r.steps += u64::from(h.steps) * h.agents() as u64;
                r.mean_travel_m += h.mean_travel_m();
                r.mean_explored += h.explored_rate;
            }
        }
        for r in rows.iter_mut().chain(std::iter::once(&mut total)) {
            if r.episodes > 0 {
                r.mean_travel_m /= r.episodes as f64;
                r.mean_explored /= r.episodes as f64;
            }
        }
        Self {
            planners: rows.into_iter().filter(|r| r.episodes > 0).collect(),
            total,
            bytes: None,
        }
    }

    /// Summarises episodes, with the mean action of each planner from their steps.
    pub fn from_episodes(episodes: &[EpisodeRecord], classes: &[String]) -> Self {
        let mut stats = Self::from_headers(episodes.iter().map(|e| &e.header), classes);
        for row in &mut stats.planners {
            let id = classes
                .iter()
                .position(|c| *c == row.planner)
                .map(|i| i as u8);
            let mut sum = [0i64; 2];
            for s in episodes
                .iter()
                .filter(|e| {
                    Some(e.header.planner) == id
                        || (id.is_none() && e.header.planner as usize >= classes.len())
                })
                .flat_map(|e| &e.steps)
            {
                sum[0] += i64::from(s.action[0]);
                sum[1] += i64::from(s.action[1]);
            }
            row.mean_action = Some(sum.map(|v| v as f64 / row.steps.max(1) as f64));
        }
        let mut sum = [0i64; 2];
        for s in episodes.iter().flat_map(|e| &e.steps) {
            sum[0] += i64::from(s.action[0]);
            sum[1] += i64::from(s.action[1]);
        }
        stats.total.mean_action = Some(sum.map(|v| v as f64 / stats.total.steps.max(1) as f64));
        stats
    }

    /// Bytes per agent step, when the file size is known.
    pub fn bytes_per_step(&self) -> Option<f64> {
        self.bytes
            .map(|b| b as f64 / self.total.steps.max(1) as f64)
    }
}

impl fmt::Display for DatasetStats {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(
            f,
            "{:<16} {:>8} {:>9} {:>10} {:>12} {:>9} {:>14}",
            "planner", "episodes", "steps", "completed", "travel (m)", "explored", "mean (di, dj)"
        )?;
        for r in self.planners.iter().chain(std::iter::once(&self.total)) {
            writeln!(
                f,
                "{:<16} {:>8} {:>9} {:>9.1}% {:>12.1} {:>9.4} {:>14}",
                r.planner,
                r.episodes,
                r.steps,
                100.0 * r.completion_rate(),
                r.mean_travel_m,
                r.mean_explored,
                r.mean_action
                    .map_or("-".to_string(), |a| format!("{:+.2}, {:+.2}", a[0], a[1]))
            )?;
        }
        if let (Some(b), Some(per)) = (self.bytes, self.bytes_per_step()) {
            writeln!(
                f,
                "files {:.1} MB, {:.0} bytes per step, {:.1} KB per episode",
                b as f64 / 1e6,
                per,
                b as f64 / 1e3 / self.total.episodes.max(1) as f64
            )?;
        }
        Ok(())
    }
}
