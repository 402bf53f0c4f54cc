//! `cargo xtask reproduce`: the reproduction suite.

use anyhow::Result;

pub fn run(_args: &[String]) -> Result<()> {
    anyhow::bail!("no domain yet")
}
