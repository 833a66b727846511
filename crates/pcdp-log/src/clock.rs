//! When a log's messages happen: a wall-clock start plus the episode's simulated time.
//!
//! A log's base time is the wall clock when its run started (or a fixed time a caller gives, so
//! that two runs of one seed write the same bytes); every message is stamped with that base plus
//! the episode's simulated time ([`episode_time_s`]). Two runs of one seed therefore give the
//! same messages apart from the one base time, which the log keeps in its `clock` metadata
//! record.

use std::collections::BTreeMap;
use std::time::{SystemTime, UNIX_EPOCH};

use foxglove::schemas::Timestamp;
use pcdp_sim::Episode;

/// The wall-clock time a log's step times count from, in nanoseconds since the Unix epoch.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct LogStart {
    unix_ns: u64,
}

impl LogStart {
    /// The wall clock now.
    pub fn now() -> Self {
        let since = SystemTime::now()
            .duration_since(UNIX_EPOCH)
            .unwrap_or_default();
        Self {
            unix_ns: u64::try_from(since.as_nanos()).unwrap_or(u64::MAX),
        }
    }

    /// A fixed start, `unix_s` whole seconds after the Unix epoch (a foxglove timestamp's
    /// seconds, so until 2106).
    ///
    /// ```
    /// let start = pcdp_log::LogStart::from_unix_s(1_767_225_600);
    /// assert_eq!(start.utc(), "2026-01-01T00:00:00.000000000Z");
    /// ```
    pub fn from_unix_s(unix_s: u32) -> Self {
        Self {
            unix_ns: u64::from(unix_s) * 1_000_000_000,
        }
    }

    /// Nanoseconds since the Unix epoch.
    pub fn unix_ns(self) -> u64 {
        self.unix_ns
    }

    /// The log time of simulated time `time_s` (s, not negative): the start plus `time_s`.
    pub fn at(self, time_s: f64) -> u64 {
        self.unix_ns
            .saturating_add((time_s.max(0.0) * 1e9).round() as u64)
    }

    /// The start as UTC, RFC 3339 with nanoseconds (`2026-12-23T19:36:42.123456789Z`).
    pub fn utc(self) -> String {
        let secs = self.unix_ns / 1_000_000_000;
        let nanos = self.unix_ns % 1_000_000_000;
        let (days, rest) = (secs / 86_400, secs % 86_400);
        let (y, m, d) = civil_from_days(days);
        format!(
            "{y:04}-{m:02}-{d:02}T{:02}:{:02}:{:02}.{nanos:09}Z",
            rest / 3600,
            rest / 60 % 60,
            rest % 60
        )
    }

    /// The `clock` metadata record: the start in nanoseconds and as UTC, and what the message
    /// times add to it.
    pub(crate) fn metadata(self) -> BTreeMap<String, String> {
        BTreeMap::from([
            ("start_unix_ns".to_string(), self.unix_ns.to_string()),
            ("start_utc".to_string(), self.utc()),
            (
                "message_time".to_string(),
                "start + the episode's simulated time: one second per decision step, or the \
                 physics makespan"
                    .to_string(),
            ),
        ])
    }
}

/// A log time as a foxglove timestamp.
pub(crate) fn timestamp(unix_ns: u64) -> Timestamp {
    let secs = u32::try_from(unix_ns / 1_000_000_000).unwrap_or(u32::MAX);
    Timestamp::new(secs, (unix_ns % 1_000_000_000) as u32)
}

/// An episode's simulated time (s): its physics makespan, else one second per decision step.
pub fn episode_time_s(ep: &Episode) -> f64 {
    ep.robots().map_or(ep.steps() as f64, |r| r.time_s())
}

/// The proleptic Gregorian date of `days` after 1970-01-01 (H. Hinnant's `civil_from_days`).
fn civil_from_days(days: u64) -> (u64, u64, u64) {
    let z = days + 719_468;
    let era = z / 146_097;
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + u64::from(m <= 2);
    (y, m, d)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn utc_dates_match_known_days() {
        assert_eq!(
            LogStart::from_unix_s(0).utc(),
            "1970-01-01T00:00:00.000000000Z"
        );
        // A leap day and the turn of a century that is a leap year.
        assert_eq!(
            LogStart::from_unix_s(951_782_400).utc(),
            "2000-02-29T00:00:00.000000000Z"
        );
        assert_eq!(
            LogStart::from_unix_s(1_798_054_602).utc(),
            "2026-12-23T19:36:42.000000000Z"
        );
    }

    #[test]
    fn log_times_add_the_simulated_time_to_the_start() {
        let start = LogStart::from_unix_s(1_800_000_000);
        assert_eq!(start.at(0.0), 1_800_000_000_000_000_000);
        assert_eq!(start.at(2.5), 1_800_000_002_500_000_000);
        let stamp = timestamp(start.at(2.5));
        assert_eq!((stamp.sec(), stamp.nsec()), (1_800_000_002, 500_000_000));
        assert!(LogStart::now().unix_ns() > LogStart::from_unix_s(1_577_836_800).unix_ns());
    }
}
