//! Sane ranges for the sizes the tools accept (counts, agents, candidates, limits): an absurd
//! size is a clear error before anything is allocated for it. The command line turns them into
//! value parsers; the libraries check the settings they are given against them.

/// Most maps a command generates or evaluates.
pub const MAX_MAPS: u64 = 100_000;
/// Most agents in one episode or coordination group.
pub const MAX_AGENTS: u64 = 64;
/// Most decisions per episode.
pub const MAX_STEPS: u64 = 1_000_000;
/// Most demonstration episodes per planner.
pub const MAX_EPISODES_PER_PLANNER: u64 = 1_000_000;
/// Most agents in one `bench rerank` group.
pub const MAX_GROUP: u64 = 16;
/// Most candidates per agent in `bench rerank`.
pub const MAX_CANDIDATES: u64 = 256;
/// Most repetitions of a timing.
pub const MAX_REPEATS: u64 = 100_000;
/// Most worker threads.
pub const MAX_THREADS: u64 = 1024;
/// Largest rotation size of demonstration files in MB (1 TiB).
pub const MAX_ROTATE_MB: u64 = 1 << 20;
