//! One row of the results CSV: which columns a file has ([`Columns`]), what made a row
//! ([`MethodIdentity`]), the row itself ([`EpisodeRow`]) and the header; a row's fields are
//! written in Rust's shortest round-trip form, so a row read back and written again is
//! byte-identical.

use csv::StringRecord;

use pcdp_sim::metrics::{EpisodeMetrics, PhysicsMetrics};

/// Which columns a results CSV has: the agents' travel columns, the physics columns, the
/// stall recovery's and the rows' identity.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Columns {
    /// Agents per episode (one `travel_m_*` column each).
    pub agents: usize,
    /// Hops under physics (`makespan_s`, `driven_m_*`, ...).
    pub physics: bool,
    /// Stall recovery on (`recovery_steps`).
    pub recovery: bool,
    /// The `spec` and `model_sha256` columns (every file written now; absent in older ones).
    pub identity: bool,
}

impl Columns {
    /// Plain columns for `agents` agents (with the identity columns).
    pub fn plain(agents: usize) -> Self {
        Self {
            agents,
            physics: false,
            recovery: false,
            identity: true,
        }
    }
}

/// What made a row: a learned method's spec and its model's hex SHA-256; both empty for a
/// classical planner, and unknown (empty) in files older than these columns.
#[derive(Clone, Debug, Default, PartialEq, Eq, Hash)]
pub struct MethodIdentity {
    /// The method spec (`pcdp methods`), or empty.
    pub spec: String,
    /// Hex SHA-256 of the model file, or empty.
    pub model_sha256: String,
}

impl MethodIdentity {
    /// Whether both fields are empty (a classical planner, or no identity given).
    pub fn is_empty(&self) -> bool {
        self.spec.is_empty() && self.model_sha256.is_empty()
    }

    /// Errors unless the hash is empty or 64 lowercase hex digits, and the spec is empty
    /// exactly when the hash is.
    pub fn check(&self) -> Result<(), String> {
        let hex = |s: &str| {
            s.len() == 64
                && s.bytes()
                    .all(|b| b.is_ascii_digit() || (b'a'..=b'f').contains(&b))
        };
        if !self.model_sha256.is_empty() && !hex(&self.model_sha256) {
            return Err(format!(
                "model_sha256 {:?} is not 64 lowercase hex digits",
                self.model_sha256
            ));
        }
        if self.spec.is_empty() != self.model_sha256.is_empty() {
            return Err(format!(
                "spec {:?} and model_sha256 {:?}: give both or neither",
                self.spec, self.model_sha256
            ));
        }
        Ok(())
    }
}

impl std::fmt::Display for MethodIdentity {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if self.is_empty() {
            f.write_str("no spec and no model hash")
        } else {
            write!(f, "spec {}, model sha256 {}", self.spec, self.model_sha256)
        }
    }
}

/// One finished episode.
#[derive(Clone, Debug, PartialEq)]
pub struct EpisodeRow {
    /// Map name.
    pub map: String,
    /// Map index in the evaluation's map order.
    pub map_index: usize,
    /// Method (planner) name.
    pub method: String,
    /// The method's spec and model hash (see [`MethodIdentity`]).
    pub identity: MethodIdentity,
    /// Agents.
    pub agents: usize,
    /// Episode seed.
    pub seed: u64,
    /// The episode's metrics.
    pub metrics: EpisodeMetrics,
}

impl EpisodeRow {
    /// The row with its timing columns (`wall_s`, `plan_ms_per_step`) zeroed, for comparisons.
    pub fn without_timing(&self) -> Self {
        let mut r = self.clone();
        r.metrics.wall_s = 0.0;
        r.metrics.plan_ms_per_step = 0.0;
        r
    }

    pub(super) fn record(&self, columns: Columns) -> Vec<String> {
        let m = &self.metrics;
        let mut f = vec![
            self.map.clone(),
            self.map_index.to_string(),
            self.method.clone(),
        ];
        if columns.identity {
            f.push(self.identity.spec.clone());
            f.push(self.identity.model_sha256.clone());
        }
        f.extend([
            self.agents.to_string(),
            self.seed.to_string(),
            m.success.to_string(),
            m.explored_rate.to_string(),
            m.steps.to_string(),
            m.d_max.to_string(),
            m.d_sum.to_string(),
            m.d_imbalance.to_string(),
        ]);
        f.extend(m.travel_m.iter().map(f64::to_string));
        f.push(m.d_max_at_90.map_or(String::new(), |d| d.to_string()));
        f.push(m.overlap_ratio.to_string());
        f.push(m.wall_s.to_string());
        f.push(m.plan_ms_per_step.to_string());
        f.push(m.stand_still_steps.to_string());
        f.push(m.return_steps.to_string());
        if let Some(p) = &m.physics {
            f.push(p.makespan_s.to_string());
            f.extend(p.driven_m.iter().map(f64::to_string));
            f.extend(
                [p.collisions, p.wall_contacts, p.near_misses, p.blocked_hops]
                    .map(|n| n.to_string()),
            );
        }
        if columns.recovery {
            f.push(m.recovery_steps.unwrap_or(0).to_string());
        }
        f
    }

    pub(super) fn parse(r: &StringRecord, columns: Columns) -> Result<Self, String> {
        let Columns {
            agents,
            physics,
            recovery,
            identity,
        } = columns;
        let fields = 17
            + agents
            + if physics { 5 + agents } else { 0 }
            + usize::from(recovery)
            + if identity { 2 } else { 0 };
        if r.len() != fields {
            return Err(format!("{} fields, expected {fields}", r.len()));
        }
        let mut f = Fields { r, next: 0 };
        let map = f.text();
        let map_index = f.num()?;
        let method = f.text();
        let identity = if identity {
            let id = MethodIdentity {
                spec: f.text(),
                model_sha256: f.text(),
            };
            id.check()?;
            id
        } else {
            MethodIdentity::default()
        };
        let agents_field = f.num()?;
        let seed = f.num()?;
        let success = match f.text().as_str() {
            "true" => true,
            "false" => false,
            s => return Err(format!("success is not true/false: {s:?}")),
        };
        let explored_rate = f.num()?;
        let steps = f.num()?;
        let d_max = f.num()?;
        let d_sum = f.num()?;
        let d_imbalance = f.num()?;
        let travel_m = (0..agents)
            .map(|_| f.num())
            .collect::<Result<Vec<f64>, _>>()?;
        let d_max_at_90 = f.optional_num()?;
        let overlap_ratio = f.num()?;
        let wall_s = f.num()?;
        let plan_ms_per_step = f.num()?;
        let stand_still_steps = f.num()?;
        let return_steps = f.num()?;
        let physics = if physics {
            Some(PhysicsMetrics {
                makespan_s: f.num()?,
                driven_m: (0..agents)
                    .map(|_| f.num())
                    .collect::<Result<Vec<f64>, _>>()?,
                collisions: f.num()?,
                wall_contacts: f.num()?,
                near_misses: f.num()?,
                blocked_hops: f.num()?,
            })
        } else {
            None
        };
        let recovery_steps = if recovery { Some(f.num()?) } else { None };
        Ok(Self {
            map,
            map_index,
            method,
            identity,
            agents: agents_field,
            seed,
            metrics: EpisodeMetrics {
                success,
                explored_rate,
                steps,
                travel_m,
                d_max,
                d_sum,
                d_imbalance,
                d_max_at_90,
                overlap_ratio,
                wall_s,
                plan_ms_per_step,
                stand_still_steps,
                return_steps,
                recovery_steps,
                physics,
            },
        })
    }
}

/// The fields of a record, read in order.
struct Fields<'a> {
    r: &'a StringRecord,
    next: usize,
}

impl Fields<'_> {
    fn text(&mut self) -> String {
        self.next += 1;
        self.r[self.next - 1].to_string()
    }

    fn num<T: std::str::FromStr>(&mut self) -> Result<T, String> {
        let i = self.next;
        self.next += 1;
        self.r[i]
            .parse()
            .map_err(|_| format!("field {} is not a number: {:?}", i + 1, &self.r[i]))
    }

    fn optional_num<T: std::str::FromStr>(&mut self) -> Result<Option<T>, String> {
        if self.r[self.next].is_empty() {
            self.next += 1;
            Ok(None)
        } else {
            self.num().map(Some)
        }
    }
}

/// The CSV header of `columns`.
pub fn header(columns: Columns) -> Vec<String> {
    let Columns {
        agents,
        physics,
        recovery,
        identity,
    } = columns;
    let mut h: Vec<String> = ["map", "map_index", "method"].map(String::from).to_vec();
    if identity {
        h.extend(["spec", "model_sha256"].map(String::from));
    }
    h.extend(
        [
            "agents",
            "seed",
            "success",
            "explored_rate",
            "steps",
            "d_max",
            "d_sum",
            "d_imbalance",
        ]
        .map(String::from),
    );
    h.extend((0..agents).map(|a| format!("travel_m_{a}")));
    h.extend(
        [
            "d_max_at_90",
            "overlap_ratio",
            "wall_s",
            "plan_ms_per_step",
            "stand_still_steps",
            "return_steps",
        ]
        .map(String::from),
    );
    if physics {
        h.push("makespan_s".into());
        h.extend((0..agents).map(|a| format!("driven_m_{a}")));
        h.extend(["collisions", "wall_contacts", "near_misses", "blocked_hops"].map(String::from));
    }
    if recovery {
        h.push("recovery_steps".into());
    }
    h
}
