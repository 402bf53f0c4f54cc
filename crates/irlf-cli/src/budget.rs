//! The memory a command may plan to hold: a declared size that its data do
//! not back (a feature count of a sparse bundle, say) is refused before any
//! buffer of that size is allocated, rather than killed by the operating
//! system half-way.

use crate::error::{CliError, Result};

/// The most bytes a fit may plan to hold in feature-sized vectors.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct MemoryBudget {
    /// The bytes.
    pub bytes: u64,
    /// Where the figure came from (the flag, the variable, the machine).
    pub source: &'static str,
}

impl MemoryBudget {
    /// The environment variable that sets the budget (the `--max-memory`
    /// flag overrides it).
    pub const ENV: &'static str = "IRLF_MAX_MEMORY";

    /// The budget from the flag, else [`MemoryBudget::ENV`], else the
    /// memory the machine has available now (`MemAvailable` of
    /// `/proc/meminfo`); `None` where none of these is known (no limit).
    ///
    /// # Errors
    /// [`CliError::Usage`] for a flag or variable that is not a positive
    /// integer.
    pub fn resolve(flag: Option<u64>) -> Result<Option<Self>> {
        if let Some(bytes) = flag {
            if bytes == 0 {
                return Err(CliError::Usage("--max-memory must be positive".into()));
            }
            return Ok(Some(MemoryBudget {
                bytes,
                source: "--max-memory",
            }));
        }
        if let Ok(v) = std::env::var(Self::ENV) {
            return match v.trim().parse::<u64>() {
                Ok(bytes) if bytes > 0 => Ok(Some(MemoryBudget {
                    bytes,
                    source: Self::ENV,
                })),
                _ => Err(CliError::Usage(format!(
                    "{}={v:?} is not a positive number of bytes",
                    Self::ENV
                ))),
            };
        }
        Ok(std::fs::read_to_string("/proc/meminfo")
            .ok()
            .and_then(|s| mem_available(&s))
            .map(|bytes| MemoryBudget {
                bytes,
                source: "the memory available on this machine",
            }))
    }

    /// Refuses `vectors` vectors of `len` f64 values each when they exceed
    /// the budget; `what` says what they are for.
    ///
    /// # Errors
    /// [`CliError::Usage`] naming the count, the bytes and the budget.
    pub fn check(&self, what: &str, vectors: u64, len: usize) -> Result<()> {
        let bytes = (u128::from(vectors) * len as u128).saturating_mul(8);
        if bytes <= u128::from(self.bytes) {
            return Ok(());
        }
        Err(CliError::Usage(format!(
            "{what} would hold about {vectors} vectors of {len} values ({bytes} bytes), \
             more than the {} bytes of {}; raise it with --max-memory or {}",
            self.bytes,
            self.source,
            Self::ENV
        )))
    }
}

/// `MemAvailable` of a `/proc/meminfo` text, in bytes.
fn mem_available(meminfo: &str) -> Option<u64> {
    let line = meminfo.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let mut words = line["MemAvailable:".len()..].split_whitespace();
    let value: u64 = words.next()?.parse().ok()?;
    match words.next() {
        Some("kB") => value.checked_mul(1024),
        None => Some(value),
        Some(_) => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mem_available_reads_kilobytes() {
        let text = "MemTotal:       24576000 kB\nMemFree:  100 kB\nMemAvailable:   20000000 kB\n";
        assert_eq!(mem_available(text), Some(20_000_000 * 1024));
        assert_eq!(mem_available("MemTotal: 5 kB\n"), None);
        assert_eq!(mem_available("MemAvailable: 12 MB\n"), None);
        assert_eq!(mem_available("MemAvailable: x kB\n"), None);
    }

    #[test]
    fn check_refuses_beyond_the_budget_and_names_it() {
        let b = MemoryBudget {
            bytes: 800,
            source: "--max-memory",
        };
        // 10 vectors of 10 values are 800 bytes: allowed; one more value is not.
        assert!(b.check("the fit", 10, 10).is_ok());
        let e = b.check("the fit", 10, 11).unwrap_err().to_string();
        assert!(e.contains("10 vectors of 11 values (880 bytes)"), "{e}");
        assert!(e.contains("800 bytes of --max-memory"), "{e}");
        // No overflow for counts whose product exceeds u64.
        assert!(b.check("the fit", u64::MAX, usize::MAX).is_err());
    }

    #[test]
    fn the_flag_wins_and_zero_is_refused() {
        assert_eq!(
            MemoryBudget::resolve(Some(5)).unwrap(),
            Some(MemoryBudget {
                bytes: 5,
                source: "--max-memory"
            })
        );
        assert!(MemoryBudget::resolve(Some(0)).is_err());
    }
}
