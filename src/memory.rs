//! The memory budget: every engine that allocates in proportion to a size the user
//! chooses (query points, a training batch, validation points) estimates its peak
//! before it allocates and refuses above one process-wide limit, so that an allowed
//! size is refused with a message, never an allocation abort (SIGABRT) minutes in.
//!
//! The estimates are of the resident peak. The limit is [`DEFAULT_MEMORY_LIMIT`],
//! 1.5 GB: geolab must run where its address space is capped at 3 GB (a student's
//! laptop, a CI container), and the address space a run reserves is up to twice its
//! resident peak (mimalloc's arenas: a SIREN step of 1.59 GB resident reserved 3.79 GB;
//! without the arenas it reserved 2.19 GB but trained 2.3× slower, so they stay).
//! `GEOLAB_MAX_MEMORY` (in GB) or the CLI's `--max-memory GB` raises or lowers it.

use std::sync::atomic::{AtomicU64, Ordering};

/// The limit when neither `GEOLAB_MAX_MEMORY` nor `--max-memory` gives one, in bytes.
pub const DEFAULT_MEMORY_LIMIT: u64 = 1_500_000_000;

/// The environment variable that sets the limit, in GB (`GEOLAB_MAX_MEMORY=8`).
pub const MEMORY_LIMIT_VAR: &str = "GEOLAB_MAX_MEMORY";

/// 0: not set yet (read the environment on first use).
static LIMIT: AtomicU64 = AtomicU64::new(0);

/// An estimated peak above the limit.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error(
    "{what} needs about {needed} of memory, more than the limit of {limit}: {shrink}, or raise the limit with --max-memory GB (or {MEMORY_LIMIT_VAR}=GB) on a machine that has the memory",
    needed = gigabytes(*bytes),
    limit = gigabytes(*limit)
)]
pub struct MemoryError {
    /// What was asked for (`16,777,216 query points`).
    pub what: String,
    /// The estimated peak, in bytes.
    pub bytes: u64,
    /// The limit it exceeds, in bytes.
    pub limit: u64,
    /// How to ask for less (`use a lower --resolution`).
    pub shrink: String,
}

/// `2.35 GB`, `0.40 GB`.
fn gigabytes(bytes: u64) -> String {
    format!("{:.2} GB", bytes as f64 / 1e9)
}

/// Parses a limit in GB (`8`, `0.5`): a finite number above 0 and at most 1e6.
pub fn parse_gigabytes(text: &str) -> Result<u64, String> {
    match text.trim().parse::<f64>() {
        // At least a byte: 0 is the "not set" mark of the process-wide limit.
        Ok(gb) if gb.is_finite() && gb > 0.0 && gb <= 1e6 => Ok(((gb * 1e9) as u64).max(1)),
        _ => Err(format!(
            "`{text}` is not a memory size in GB: give a number above 0 and at most 1e6 (e.g. 8)"
        )),
    }
}

/// Sets the process-wide limit, in bytes.
pub fn set_memory_limit(bytes: u64) {
    LIMIT.store(bytes.max(1), Ordering::Relaxed);
}

/// The process-wide limit in bytes: the one set, else `GEOLAB_MAX_MEMORY` (a bad value
/// there is reported once on stderr and the default kept), else the default.
pub fn memory_limit() -> u64 {
    let set = LIMIT.load(Ordering::Relaxed);
    if set != 0 {
        return set;
    }
    let limit = match std::env::var(MEMORY_LIMIT_VAR) {
        Ok(text) => parse_gigabytes(&text).unwrap_or_else(|why| {
            eprintln!(
                "warning: {MEMORY_LIMIT_VAR}: {why}; using {}",
                gigabytes(DEFAULT_MEMORY_LIMIT)
            );
            DEFAULT_MEMORY_LIMIT
        }),
        Err(_) => DEFAULT_MEMORY_LIMIT,
    };
    // Another thread may have set it meanwhile: keep what it set.
    let _ = LIMIT.compare_exchange(0, limit, Ordering::Relaxed, Ordering::Relaxed);
    LIMIT.load(Ordering::Relaxed)
}

/// Refuses `bytes` (an estimated peak, saturating arithmetic welcome) above the limit.
pub fn check_memory(
    what: impl FnOnce() -> String,
    bytes: u64,
    shrink: &str,
) -> Result<(), MemoryError> {
    let limit = memory_limit();
    if bytes <= limit {
        return Ok(());
    }
    Err(MemoryError {
        what: what(),
        bytes,
        limit,
        shrink: shrink.to_owned(),
    })
}

/// `count × per_item + fixed` in bytes, saturating (sizes from user input may be huge).
pub fn bytes_for(count: usize, per_item: u64, fixed: u64) -> u64 {
    (count as u64)
        .saturating_mul(per_item)
        .saturating_add(fixed)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_parse_and_refusals_name_the_need_the_limit_and_the_way_out() {
        assert_eq!(parse_gigabytes("8"), Ok(8_000_000_000));
        assert_eq!(parse_gigabytes("0.5"), Ok(500_000_000));
        for bad in ["0", "-1", "inf", "NaN", "2e6", "lots", ""] {
            assert!(parse_gigabytes(bad).is_err(), "{bad}");
        }
        assert_eq!(bytes_for(usize::MAX, 1000, 5), u64::MAX);
        let error = MemoryError {
            what: "16,777,216 query points".into(),
            bytes: 2_350_000_000,
            limit: 2_000_000_000,
            shrink: "use a lower --resolution".into(),
        }
        .to_string();
        for needle in [
            "16,777,216 query points",
            "2.35 GB",
            "2.00 GB",
            "--resolution",
            "--max-memory",
        ] {
            assert!(error.contains(needle), "{error}");
        }
    }
}
