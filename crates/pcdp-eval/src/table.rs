//! The evaluation summary (`summary.json`) and its Markdown table (`table.md`).
//!
//! Everything above the `## Timing` heading of the Markdown is a function of the arguments
//! alone; the timing section varies between runs.

use std::fmt::Write;

use serde::Serialize;

use crate::compare::Comparison;
use crate::plan::{Manifest, MapsManifest};
use crate::stats::{MethodSummary, PRIVILEGED_METHODS, Stat};

/// Heading of the Markdown's timing section (the only part that varies between runs).
pub const TIMING_HEADING: &str = "## Timing";

/// An evaluation's aggregates.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct EvalSummary {
    /// The resolved configuration.
    pub config: Manifest,
    /// Maps evaluated.
    pub maps: usize,
    /// Per-method aggregates in method order.
    pub methods: Vec<MethodSummary>,
    /// Episode-level comparison.
    pub comparison: Comparison,
}

fn pm(s: &Stat, decimals: usize) -> String {
    if s.n == 0 {
        return "–".into();
    }
    format!("{:.d$} ± {:.d$}", s.mean, s.std, d = decimals)
}

fn name(m: &MethodSummary) -> String {
    dagger(&m.method)
}

/// The method's name, marked † when privileged.
fn dagger(method: &str) -> String {
    if PRIVILEGED_METHODS.contains(&method) {
        format!("{method}†")
    } else {
        method.to_string()
    }
}

/// The Markdown table of `s`.
pub fn markdown(s: &EvalSummary) -> String {
    let mut t = String::new();
    for section in [
        settings,
        main_table,
        learned_rows,
        diagnostics,
        recovery,
        physics,
        comparison,
        timing,
    ] {
        section(&mut t, s);
    }
    t
}

/// The heading and the line of settings: maps, agents, seed, step limit, physics, recovery.
fn settings(t: &mut String, s: &EvalSummary) {
    let c = &s.config;
    let maps = match &c.maps {
        MapsManifest::Folder { folder, files } => {
            format!("{} map files of `{}`", files.len(), folder.display())
        }
        MapsManifest::Generated {
            size_m,
            count,
            first_seed,
        } => format!(
            "{count} generated {size_m} m maps (generator seeds {first_seed}..={})",
            first_seed.wrapping_add(*count as u64 - 1)
        ),
    };
    let steps = c.max_steps.map_or("the default step limit".into(), |n| {
        format!("at most {n} steps")
    });
    let _ = writeln!(t, "# Evaluation\n");
    let physics = if c.physics {
        "; every hop under physics"
    } else {
        ""
    };
    let recovery = c.recovery.map_or(String::new(), |w| {
        format!(
            "; stall recovery: after {w} decisions in which no useful node was used up, the \
             diffusion methods' agents follow their guideposts until one is"
        )
    });
    let _ = writeln!(
        t,
        "{maps}; {} agents; seed {}; {steps}{physics}{recovery}. Every method on the same maps; \
         mean ± std (population) over episodes.\n",
        c.agents, c.seed
    );
}

/// The main table: success, explored rate and the distances of every method.
fn main_table(t: &mut String, s: &EvalSummary) {
    let _ = writeln!(
        t,
        "| Method | Episodes | Success | Explored | D_max (m) | D_sum (m) | D_imbalance (m) |"
    );
    let _ = writeln!(t, "|---|---|---|---|---|---|---|");
    for m in &s.methods {
        let _ = writeln!(
            t,
            "| {} | {} | {:.1}% | {} | {} | {} | {} |",
            name(m),
            m.episodes,
            100.0 * m.success_rate,
            pm(&m.explored_rate, 4),
            pm(&m.d_max, 2),
            pm(&m.d_sum, 2),
            pm(&m.d_imbalance, 2)
        );
    }
    if s.methods.iter().any(|m| m.privileged) {
        let _ = writeln!(t, "\n† privileged: plans with the ground-truth map.");
    }
}

/// The learned rows: their spec, model hash, sampler and sampling seed (none without one).
fn learned_rows(t: &mut String, s: &EvalSummary) {
    let c = &s.config;
    let learned: Vec<_> = (s.methods.iter())
        .filter_map(|m| Some((&m.method, c.learned.get(&m.method)?)))
        .collect();
    if !learned.is_empty() {
        let _ = writeln!(t, "\nLearned rows (`pcdp methods`):\n");
        let _ = writeln!(
            t,
            "| Method | Spec | Model sha256 | Sampler | Sampling seed |"
        );
        let _ = writeln!(t, "|---|---|---|---|---|");
        for (name, e) in learned {
            let hash = &e.model_sha256[..e.model_sha256.len().min(12)];
            let _ = writeln!(
                t,
                "| {name} | `{}` | {hash} | {} | {} |",
                e.spec, e.sampler, e.sampling_seed
            );
        }
    }
}

/// The diagnostics: travel, D_max at 90 % explored, overlap, steps, stand-still and return rates.
fn diagnostics(t: &mut String, s: &EvalSummary) {
    let _ = writeln!(t, "\n## Diagnostics\n");
    let _ = writeln!(
        t,
        "| Method | Travel per agent (m) | D_max at 90% explored (m) | Reached 90% | Overlap ratio | Steps | Stand-still rate | Return rate |"
    );
    let _ = writeln!(t, "|---|---|---|---|---|---|---|---|");
    for m in &s.methods {
        let _ = writeln!(
            t,
            "| {} | {} | {} | {}/{} | {} | {} | {} | {} |",
            name(m),
            pm(&m.travel_per_agent, 2),
            pm(&m.d_max_at_90, 2),
            m.d_max_at_90.n,
            m.episodes,
            pm(&m.overlap_ratio, 3),
            pm(&m.steps, 1),
            pm(&m.stand_still_rate, 4),
            pm(&m.return_rate, 4)
        );
    }
}

/// The stall recovery section (only when a method used it).
fn recovery(t: &mut String, s: &EvalSummary) {
    if s.methods.iter().any(|m| m.recovery.is_some()) {
        let _ = writeln!(t, "\n## Stall recovery\n");
        let _ = writeln!(
            t,
            "Decisions whose moves the stall recovery made (the agents' guidepost hops), per \
             decision, and the episodes in which it made any.\n"
        );
        let _ = writeln!(t, "| Method | Recovered decisions | Episodes with any |");
        let _ = writeln!(t, "|---|---|---|");
        for m in &s.methods {
            if let Some(r) = &m.recovery {
                let _ = writeln!(
                    t,
                    "| {} | {} | {}/{} |",
                    name(m),
                    pm(&r.rate, 4),
                    r.episodes,
                    m.episodes
                );
            }
        }
    }
}

/// The physics section (only when a method ran under physics).
fn physics(t: &mut String, s: &EvalSummary) {
    if s.methods.iter().any(|m| m.physics.is_some()) {
        let _ = writeln!(t, "\n## Physics\n");
        let _ = writeln!(
            t,
            "Every hop driven by mecanum robots under rapier; counts per episode.\n"
        );
        let _ = writeln!(
            t,
            "| Method | Makespan (s) | Driven / lattice travel | Collisions | Near misses | Wall contacts | Blocked hops |"
        );
        let _ = writeln!(t, "|---|---|---|---|---|---|---|");
        for m in &s.methods {
            if let Some(p) = &m.physics {
                let _ = writeln!(
                    t,
                    "| {} | {} | {} | {} | {} | {} | {} |",
                    name(m),
                    pm(&p.makespan_s, 1),
                    pm(&p.driven_over_travel, 3),
                    pm(&p.collisions, 2),
                    pm(&p.near_misses, 2),
                    pm(&p.wall_contacts, 2),
                    pm(&p.blocked_hops, 1)
                );
            }
        }
    }
}

/// The episode-level comparison of the methods (only with more than one).
fn comparison(t: &mut String, s: &EvalSummary) {
    if s.methods.len() > 1 {
        let _ = writeln!(t, "\n## Episode-level comparison\n");
        let _ = writeln!(
            t,
            "Episodes where the method has a strictly lower D_max (D_sum) than the other.\n"
        );
        let _ = writeln!(t, "| Method | vs | Lower D_max | Lower D_sum |");
        let _ = writeln!(t, "|---|---|---|---|");
        for p in &s.comparison.pairs {
            let _ = writeln!(
                t,
                "| {} | {} | {}/{} | {}/{} |",
                dagger(&p.method),
                dagger(&p.versus),
                p.lower_d_max,
                p.episodes,
                p.lower_d_sum,
                p.episodes
            );
        }
        let _ = writeln!(
            t,
            "\nMaps (of {}) where the method's D_max is the lowest / highest (ties count for each).\n",
            s.comparison.maps
        );
        let _ = writeln!(t, "| Method | Best D_max | Worst D_max |");
        let _ = writeln!(t, "|---|---|---|");
        for r in &s.comparison.ranks {
            let _ = writeln!(
                t,
                "| {} | {} | {} |",
                dagger(&r.method),
                r.best_d_max,
                r.worst_d_max
            );
        }
    }
}

/// The timing section (the only part that varies between runs).
fn timing(t: &mut String, s: &EvalSummary) {
    let _ = writeln!(t, "\n{TIMING_HEADING}\n");
    let _ = writeln!(
        t,
        "Timings vary between runs and with the number of threads.\n"
    );
    let _ = writeln!(
        t,
        "| Method | Wall per episode (s) | Planning per step (ms) |"
    );
    let _ = writeln!(t, "|---|---|---|");
    for m in &s.methods {
        let _ = writeln!(
            t,
            "| {} | {} | {} |",
            name(m),
            pm(&m.wall_s, 3),
            pm(&m.plan_ms_per_step, 3)
        );
    }
}
