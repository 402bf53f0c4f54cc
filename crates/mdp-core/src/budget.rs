//! A memory budget for buffers whose size a declared count sets rather than
//! data of that size (a sparse feature map's feature count, say): a request
//! beyond it is refused with [`MdpError::OverBudget`] before anything is
//! allocated, rather than killed by the operating system half-way.

use crate::error::{MdpError, Result};

/// The most bytes a computation may plan to hold, and where that figure
/// came from (a flag, [`MemoryBudget::ENV`], the machine).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct MemoryBudget {
    /// The bytes.
    pub bytes: u64,
    /// Where the figure came from.
    pub origin: &'static str,
    /// How a user raises it, named in a refusal (`--max-memory`,
    /// `max_memory`).
    pub knob: &'static str,
}

impl MemoryBudget {
    /// The environment variable that sets the budget (a front end's own
    /// setting overrides it).
    pub const ENV: &'static str = "IRLF_MAX_MEMORY";

    /// The budget `given` by the caller's setting `knob`, else
    /// [`MemoryBudget::ENV`], else the memory the machine has available now
    /// ([`available_memory`]); `None` where none of these is known (no
    /// limit).
    ///
    /// # Errors
    /// [`MdpError::BadBudget`] for a setting or variable that is not a
    /// positive integer.
    pub fn resolve(given: Option<u64>, knob: &'static str) -> Result<Option<Self>> {
        let budget = |bytes, origin| MemoryBudget {
            bytes,
            origin,
            knob,
        };
        if let Some(bytes) = given {
            if bytes == 0 {
                return Err(MdpError::BadBudget {
                    origin: knob,
                    value: "0".into(),
                });
            }
            return Ok(Some(budget(bytes, knob)));
        }
        if let Ok(v) = std::env::var(Self::ENV) {
            return match v.trim().parse::<u64>() {
                Ok(bytes) if bytes > 0 => Ok(Some(budget(bytes, Self::ENV))),
                _ => Err(MdpError::BadBudget {
                    origin: Self::ENV,
                    value: v,
                }),
            };
        }
        Ok(available_memory().map(|b| budget(b, "the memory available on this machine")))
    }

    /// Refuses `vectors` vectors of `len` f64 values each when they exceed
    /// the budget; `what` says what they are for.
    ///
    /// # Errors
    /// [`MdpError::OverBudget`] naming the count, the bytes and the budget.
    pub fn check(&self, what: &'static str, vectors: u64, len: usize) -> Result<()> {
        if vector_bytes(vectors, len) <= u128::from(self.bytes) {
            return Ok(());
        }
        Err(MdpError::OverBudget {
            what,
            vectors,
            len,
            budget: self.bytes,
            origin: self.origin,
            knob: self.knob,
        })
    }
}

/// The bytes of `vectors` vectors of `len` f64 values (saturating).
pub(crate) fn vector_bytes(vectors: u64, len: usize) -> u128 {
    (u128::from(vectors) * len as u128).saturating_mul(8)
}

/// The memory this machine has available now, in bytes: `MemAvailable` of
/// `/proc/meminfo` (Linux), or `None` where it cannot be read.
pub fn available_memory() -> Option<u64> {
    std::fs::read_to_string("/proc/meminfo")
        .ok()
        .and_then(|s| mem_available(&s))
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
            origin: "--max-memory",
            knob: "--max-memory",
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
    fn the_given_setting_wins_and_zero_is_refused() {
        assert_eq!(
            MemoryBudget::resolve(Some(5), "--max-memory").unwrap(),
            Some(MemoryBudget {
                bytes: 5,
                origin: "--max-memory",
                knob: "--max-memory",
            })
        );
        let e = MemoryBudget::resolve(Some(0), "max_memory").unwrap_err();
        assert!(
            e.to_string()
                .contains("max_memory=\"0\" is not a positive number of bytes"),
            "{e}"
        );
    }
}
