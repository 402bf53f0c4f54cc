//! Project automation for irlf-rs, run as `cargo xtask <command>`.
//!
//! - `cargo xtask reproduce [DOMAIN] [--quick|--full] ...`: the reproduction suite.
//! - `cargo xtask bench [--quick] [--models all|both|main|factored|convergence] [--repeats N] [--learner-runs N] [--out FILE]`:
//!   the paper-scale core benchmark and the factored navigation-sized model,
//!   written to `target/bench/core.json` and printed as a table; with
//!   `--models convergence`, the optimizers' planner calls to a converged
//!   reward, written to `target/bench/convergence.json`.
//! - `cargo xtask tidy`: repository checks (the crate stack is strict, every
//!   source file opens with a `//!` doc comment).
#![allow(clippy::print_stdout, clippy::print_stderr)]

mod bench;
mod convergence;
mod figures;
mod floor;
mod reproduce;
mod tidy;

use std::path::PathBuf;

use anyhow::{bail, Result};

fn main() -> Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let (cmd, rest) = match args.split_first() {
        Some((c, r)) => (c.as_str(), r),
        None => ("help", &[][..]),
    };
    // `cargo xtask <command> --help` prints the usage rather than failing on
    // an unknown flag.
    let cmd = if rest.iter().any(|a| a == "--help" || a == "-h") {
        "help"
    } else {
        cmd
    };
    match cmd {
        "bench" => bench::run(rest),
        "reproduce" => reproduce::run(rest),
        "tidy" => tidy::run(rest),
        "help" | "--help" | "-h" => {
            println!("{}", help());
            Ok(())
        }
        other => bail!("unknown command `{other}`\n\n{}", help()),
    }
}

/// The help text, its list of domains and their options from the registry.
fn help() -> String {
    format!("{HELP_HEAD}{}{HELP_TAIL}", irlf_domains::help())
}

const HELP_HEAD: &str = "\
usage: cargo xtask <command> [options]

commands:
  reproduce [DOMAIN] [--quick|--full] [--runs N] [--iterations N] [--seed S] [--out DIR]
            [--DOMAIN-OPTION VALUE ...]
                     run the reproduction suite (default: quick, every domain); the domains:
";

const HELP_TAIL: &str = "  bench [--quick] [--models all|both|main|factored|convergence] [--repeats N] [--learner-runs N] [--out FILE]
                     paper-scale core benchmark (837,808 states x 9 actions; both = with the
                     uniform-successor model) and the factored navigation-sized model against
                     its CSR (factored; all = these, the default); convergence = planner calls
                     to a converged reward for the fixed step, Adam and L-BFGS
  tidy               repository checks: crate stack, file docs and sizes, no domain named
                     by a front end";

/// The workspace root.
pub fn project_root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("xtask lives in the workspace")
        .to_path_buf()
}

/// A tiny flag parser: `--name value` and `--switch`.
pub struct Flags {
    args: Vec<String>,
}

impl Flags {
    /// Wraps raw arguments.
    pub fn new(args: &[String]) -> Self {
        Flags {
            args: args.to_vec(),
        }
    }

    /// Removes `--name` and reports whether it was there.
    pub fn switch(&mut self, name: &str) -> bool {
        match self.args.iter().position(|a| a == name) {
            Some(i) => {
                self.args.remove(i);
                true
            }
            None => false,
        }
    }

    /// Removes `--name VALUE` and parses the value.
    pub fn value<T: std::str::FromStr>(&mut self, name: &str) -> Result<Option<T>>
    where
        T::Err: std::fmt::Display,
    {
        let Some(i) = self.args.iter().position(|a| a == name) else {
            return Ok(None);
        };
        if i + 1 >= self.args.len() {
            bail!("{name} needs a value");
        }
        let v = self.args.remove(i + 1);
        self.args.remove(i);
        match v.parse() {
            Ok(x) => Ok(Some(x)),
            Err(e) => bail!("{name} {v}: {e}"),
        }
    }

    /// Takes the remaining positional arguments, failing on unknown flags.
    pub fn finish(self) -> Result<Vec<String>> {
        if let Some(f) = self.args.iter().find(|a| a.starts_with("--")) {
            bail!("unknown flag {f}");
        }
        Ok(self.args)
    }
}
