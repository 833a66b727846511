//! Sane ranges for the sizes the command line accepts (counts, agents, candidates, limits), as
//! clap value parsers: an absurd size is a clear error before anything is allocated for it.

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

/// Parses an integer in `MIN..=MAX`.
pub fn in_range<const MIN: u64, const MAX: u64>(s: &str) -> Result<u64, String> {
    let v: u64 = s
        .trim()
        .parse()
        .map_err(|_| format!("{s:?} is not a whole number in {MIN}..={MAX}"))?;
    if !(MIN..=MAX).contains(&v) {
        return Err(format!("{v} is outside {MIN}..={MAX}"));
    }
    Ok(v)
}

/// [`in_range`] as a `usize`.
pub fn in_range_usize<const MIN: u64, const MAX: u64>(s: &str) -> Result<usize, String> {
    in_range::<MIN, MAX>(s).and_then(|v| usize::try_from(v).map_err(|e| e.to_string()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ranges_hold_their_ends_and_refuse_the_rest() {
        assert_eq!(in_range::<1, 8>("1"), Ok(1));
        assert_eq!(in_range::<1, 8>("8"), Ok(8));
        assert!(in_range::<1, 8>("0").unwrap_err().contains("outside 1..=8"));
        assert!(in_range::<1, 8>("18446744073709551615").is_err());
        assert!(in_range::<1, 8>("18446744073709551616").is_err());
        assert!(in_range::<1, 8>("-1").is_err());
    }
}
