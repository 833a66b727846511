//! The per-episode results CSV: one row per finished episode, appended as episodes finish.
//!
//! Columns: `map, map_index, method, spec, model_sha256, agents, seed, success, explored_rate,
//! steps, d_max, d_sum, d_imbalance, travel_m_0 .. travel_m_{agents-1}, d_max_at_90,
//! overlap_ratio, wall_s, plan_ms_per_step, stand_still_steps, return_steps`, and under physics
//! (`--physics`) also `makespan_s, driven_m_0 .. driven_m_{agents-1}, collisions, wall_contacts,
//! near_misses, blocked_hops`, and with stall recovery (`--recovery`) last `recovery_steps`.
//! Floats are written in Rust's shortest round-trip form, so a row read back and written again
//! is byte-identical; `d_max_at_90` is empty when 90% was never reached. `wall_s` and
//! `plan_ms_per_step` are timings and vary between runs; every other column is a function of
//! the arguments alone.
//!
//! `spec` and `model_sha256` name what made the row ([`MethodIdentity`]): a learned method's
//! spec and the hex SHA-256 of its model file, both empty for a classical planner (and for an
//! externally run method whose caller gave none). Files written before these two columns
//! existed (`Columns::identity` false) are read, resumed and rewritten in their own format.
//!
//! `row.rs` is the row format (columns, identity, header, fields), `file.rs` the file
//! (reading, appending, rewriting).

mod file;
mod row;
#[cfg(test)]
mod tests;

pub use file::{Appender, ResultsFile, read_results, to_csv};
pub use row::{Columns, EpisodeRow, MethodIdentity, header};
