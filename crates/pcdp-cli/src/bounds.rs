//! The sizes of [`pcdp_run::bounds`] as clap value parsers: an absurd size is a clear error
//! before anything is allocated for it.

pub use pcdp_run::bounds::*;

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
