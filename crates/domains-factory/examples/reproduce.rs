//! The Factory reproduction (section 4.2) run from code, not from xtask:
//! the quick preset with two runs, its claims printed as the report has
//! them.
//!
//! `cargo run --release -p domains-factory --example reproduce [OUT_DIR]`
//! (under a minute; the folder, `target/factory-example` by default, holds
//! only what the domain caches).
#![allow(clippy::print_stdout)]

use std::collections::BTreeMap;

use domains_factory::Factory;
use irlf_experiment::domain::{Domain, Preset, Request, Silent};

fn main() -> Result<(), Box<dyn std::error::Error + Send + Sync>> {
    let dir = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "target/factory-example".to_string());
    let request = Request {
        preset: Preset::Quick,
        runs: Some(2),
        iterations: None,
        seed: 7,
        dir: dir.into(),
        options: BTreeMap::new(),
    };
    for part in Factory.reproduce(&request, &Silent)? {
        println!("{}", part.report);
        println!(
            "figures: {:?}",
            part.figures
                .iter()
                .map(|(name, _)| name)
                .collect::<Vec<_>>()
        );
    }
    Ok(())
}
