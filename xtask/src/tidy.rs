//! `cargo xtask tidy`: checks that no command can see by itself.
//!
//! - The crate stack is strict: each internal crate depends only on crates
//!   below it (`mdp-core` ← `mdp-io`, `soft-planner` ← `feature-expect` ← `irl-maxent`
//!   ← `irlf` ← `irlf-experiment` ← `domains-*` ← `irlf-cli`), its tests
//!   included (dev-dependencies are edges too).
//! - Every Rust source file opens with a `//!` doc comment and holds at
//!   most 750 lines before its test module; every module of the Python
//!   package opens with a docstring and holds at most 750 lines.
//! - Every crate that may be published (no `publish = false`) declares its
//!   description, repository, readme, keywords, categories and
//!   documentation, and has its README and both licence files.
//! - No front end (xtask, irlf-cli, irlf-py) depends on a domain crate or
//!   names one: they go through the `irlf-domains` registry (and what one
//!   domain has beyond the `Domain` trait, through its module there).

use std::path::Path;

use anyhow::{bail, Result};

use crate::project_root;

/// The stack, bottom first; a crate may depend on crates of a lower level.
const LEVELS: &[(&str, usize)] = &[
    ("mdp-core", 0),
    ("mdp-io", 1),
    ("soft-planner", 1),
    ("feature-expect", 2),
    ("irl-maxent", 3),
    ("irlf", 4),
    ("irlf-experiment", 5),
    ("domains-grid", 6),
    ("domains-factory", 6),
    ("domains-socialnav", 6),
    ("irlf-domains", 7),
    ("irlf-cli", 8),
    ("irlf-py", 8),
];

fn level(name: &str) -> Option<usize> {
    LEVELS.iter().find(|(n, _)| *n == name).map(|(_, l)| *l)
}

pub fn run(args: &[String]) -> Result<()> {
    crate::Flags::new(args).finish()?;
    let problems = check(&project_root())?;
    if !problems.is_empty() {
        bail!(
            "tidy found {} problem(s):\n  {}",
            problems.len(),
            problems.join("\n  ")
        );
    }
    println!("tidy: crate stack, file docs and sizes, package metadata, front ends through the registry, ARCHITECTURE.md's crate map and unsafe list ok");
    Ok(())
}

/// Every check on the tree at `root`: the problems found (none for a tidy
/// tree). `cargo xtask tidy` reports them; the test `the_tree_is_tidy`
/// fails on them, so `cargo test` keeps the tree tidy too.
pub fn check(root: &Path) -> Result<Vec<String>> {
    let mut problems = Vec::new();
    for entry in std::fs::read_dir(root.join("crates"))? {
        let dir = entry?.path();
        let manifest = dir.join("Cargo.toml");
        if !manifest.exists() {
            continue;
        }
        let name = dir.file_name().unwrap().to_string_lossy().to_string();
        let text = std::fs::read_to_string(&manifest)?;
        let Some(own) = level(&name) else {
            problems.push(format!(
                "{name}: not in the stack (add it to LEVELS in xtask/src/tidy.rs)"
            ));
            continue;
        };
        if !text.contains(&format!("name = \"{name}\"")) {
            problems.push(format!("{name}: directory name differs from package name"));
        }
        for dep in dependencies(&text) {
            if let Some(l) = level(&dep) {
                if l >= own {
                    problems.push(format!("{name} (level {own}) depends on {dep} (level {l}): the stack only points down"));
                }
            }
        }
        check_docs(&dir.join("src"), &mut problems)?;
        check_publishable(&dir, &name, &text, &mut problems);
    }
    check_docs(&root.join("xtask/src"), &mut problems)?;
    check_python(&root.join("crates/irlf-py/python"), &mut problems)?;
    check_front_ends(root, &mut problems)?;
    let architecture = std::fs::read_to_string(root.join("docs/ARCHITECTURE.md"))?;
    problems.extend(crate_map_problems(&architecture, &crate_dirs(root)?));
    problems.extend(unsafe_list_problems(
        &architecture,
        &files_with_unsafe(root)?,
    ));
    Ok(problems)
}

/// The folders of `crates/` that hold a crate.
fn crate_dirs(root: &Path) -> Result<Vec<String>> {
    let mut out = Vec::new();
    for entry in std::fs::read_dir(root.join("crates"))? {
        let dir = entry?.path();
        if dir.join("Cargo.toml").exists() {
            out.push(dir.file_name().unwrap().to_string_lossy().to_string());
        }
    }
    out.sort();
    Ok(out)
}

/// ARCHITECTURE.md's code map has one `### \`crates/NAME\`` section per
/// crate of `crates/`, and none for a crate that is not there.
fn crate_map_problems(architecture: &str, crates: &[String]) -> Vec<String> {
    let mapped: Vec<&str> = architecture
        .lines()
        .filter_map(|l| l.strip_prefix("### `crates/")?.strip_suffix('`'))
        .collect();
    let mut problems = Vec::new();
    for c in crates.iter().filter(|c| !mapped.contains(&c.as_str())) {
        problems.push(format!(
            "docs/ARCHITECTURE.md: no section \"### `crates/{c}`\" in the code map"
        ));
    }
    for m in mapped.iter().filter(|m| !crates.iter().any(|c| c == *m)) {
        problems.push(format!(
            "docs/ARCHITECTURE.md: the code map has crates/{m}, which is not in crates/"
        ));
    }
    problems
}

/// The Rust files (relative to `root`, `/`-separated) that allow
/// `unsafe_code`: with the lint denied workspace-wide, the only files that
/// can hold `unsafe`.
fn files_with_unsafe(root: &Path) -> Result<Vec<String>> {
    let mut out = Vec::new();
    let mut stack = vec![root.join("crates"), root.join("xtask")];
    while let Some(dir) = stack.pop() {
        for entry in std::fs::read_dir(&dir)? {
            let p = entry?.path();
            if p.is_dir() {
                stack.push(p);
            } else if p.extension().is_some_and(|e| e == "rs") {
                let text = std::fs::read_to_string(&p)?;
                let allows = text.lines().any(|l| {
                    let l = l.trim_start();
                    l.starts_with("#") && l.contains("allow(") && l.contains("unsafe_code")
                });
                if allows {
                    let rel = p.strip_prefix(root).expect("below the root");
                    out.push(rel.to_string_lossy().replace('\\', "/"));
                }
            }
        }
    }
    out.sort();
    Ok(out)
}

/// The sentence that opens ARCHITECTURE.md's list of the files with
/// `unsafe`, one `` - `path` `` bullet each after it.
const UNSAFE_LIST: &str = "`unsafe` appears only in these files";

/// ARCHITECTURE.md's list of the files with `unsafe` is the code's.
fn unsafe_list_problems(architecture: &str, in_code: &[String]) -> Vec<String> {
    let Some(start) = architecture.find(UNSAFE_LIST) else {
        return vec![format!(
            "docs/ARCHITECTURE.md: no list of the files with unsafe (a line with \"{UNSAFE_LIST}\", then one bullet per file)"
        )];
    };
    let listed: Vec<&str> = architecture[start..]
        .lines()
        .skip(1)
        .skip_while(|l| !l.starts_with("- `"))
        .take_while(|l| l.starts_with("- `") || l.starts_with("  "))
        .filter_map(|l| l.strip_prefix("- `")?.split('`').next())
        .collect();
    let mut problems = Vec::new();
    for f in in_code.iter().filter(|f| !listed.contains(&f.as_str())) {
        problems.push(format!(
            "{f}: allows unsafe_code but docs/ARCHITECTURE.md's list of the files with unsafe does not name it"
        ));
    }
    for f in listed.iter().filter(|f| !in_code.iter().any(|c| c == *f)) {
        problems.push(format!(
            "docs/ARCHITECTURE.md: lists {f} among the files with unsafe, but it allows no unsafe_code"
        ));
    }
    problems
}

/// What crates.io and docs.rs show of a package, which every crate that may
/// be published declares.
const PACKAGE_FIELDS: &[&str] = &[
    "description",
    "repository",
    "readme",
    "keywords",
    "categories",
    "documentation",
];

/// A crate without `publish = false` has the metadata of
/// [`PACKAGE_FIELDS`], its README and the two licence files (links to the
/// root's are packaged as files).
fn check_publishable(dir: &Path, name: &str, manifest: &str, problems: &mut Vec<String>) {
    if manifest.lines().any(|l| l.trim() == "publish = false") {
        return;
    }
    for field in missing_package_fields(manifest) {
        problems.push(format!(
            "{name}: Cargo.toml has no `{field}` (every published crate declares {})",
            PACKAGE_FIELDS.join(", ")
        ));
    }
    if !dir.join("README.md").is_file() {
        problems.push(format!("{name}: no README.md (what it is, and an example)"));
    }
    for file in ["LICENSE-MIT", "LICENSE-APACHE"] {
        if !dir.join(file).is_file() {
            problems.push(format!("{name}: no {file} (a link to the root's will do)"));
        }
    }
}

/// The fields of [`PACKAGE_FIELDS`] that the `[package]` table lacks
/// (`field.workspace = true` counts).
fn missing_package_fields(manifest: &str) -> Vec<&'static str> {
    let package: Vec<&str> = manifest
        .lines()
        .skip_while(|l| l.trim() != "[package]")
        .skip(1)
        .take_while(|l| !l.trim_start().starts_with('['))
        .collect();
    PACKAGE_FIELDS
        .iter()
        .copied()
        .filter(|field| {
            !package.iter().any(|l| {
                l.split_once(['=', '.'])
                    .is_some_and(|(key, _)| key.trim() == *field)
            })
        })
        .collect()
}

/// Names in the `[dependencies]`, `[dev-dependencies]` and
/// `[build-dependencies]` tables: a test that reaches up the stack is an
/// upward edge too.
fn dependencies(manifest: &str) -> Vec<String> {
    let mut in_deps = false;
    let mut out = Vec::new();
    for line in manifest.lines() {
        let l = line.trim();
        if l.starts_with('[') {
            in_deps = matches!(
                l,
                "[dependencies]" | "[dev-dependencies]" | "[build-dependencies]"
            );
            continue;
        }
        if in_deps {
            if let Some((name, _)) = l.split_once(['=', '.']) {
                let name = name.trim();
                if !name.is_empty() && !name.starts_with('#') {
                    out.push(name.to_string());
                }
            }
        }
    }
    out
}

/// The front ends: they reach the domains through the `irlf-domains` registry
/// only, never a domain crate.
const FRONT_ENDS: &[&str] = &["xtask", "crates/irlf-cli", "crates/irlf-py"];

/// The domain crates, as dependencies and as paths in Rust source.
const DOMAIN_CRATES: &[(&str, &str)] = &[
    ("domains-grid", "domains_grid"),
    ("domains-factory", "domains_factory"),
    ("domains-socialnav", "domains_socialnav"),
];

/// No front end depends on a domain crate or names one in its source
/// (tests included).
fn check_front_ends(root: &Path, problems: &mut Vec<String>) -> Result<()> {
    for fe in FRONT_ENDS {
        let dir = root.join(fe);
        let manifest = std::fs::read_to_string(dir.join("Cargo.toml"))?;
        for dep in dependencies(&manifest) {
            if let Some((krate, _)) = DOMAIN_CRATES.iter().find(|(k, _)| *k == dep) {
                problems.push(format!(
                    "{fe} depends on {krate}: a front end reaches domains through the `irlf-domains` registry"
                ));
            }
        }
        let mut files = Vec::new();
        for sub in ["src", "tests", "benches"] {
            rust_files(&dir.join(sub), &mut files)?;
        }
        for file in files {
            let text = std::fs::read_to_string(&file)?;
            for (_, path) in DOMAIN_CRATES {
                if text.contains(&format!("{path}::")) {
                    problems.push(format!(
                        "{}: names `{path}`: a front end reaches domains through the `irlf-domains` registry",
                        file.display()
                    ));
                }
            }
        }
    }
    Ok(())
}

/// Every `.rs` file below `dir`.
fn rust_files(dir: &Path, out: &mut Vec<std::path::PathBuf>) -> Result<()> {
    if !dir.exists() {
        return Ok(());
    }
    for entry in std::fs::read_dir(dir)? {
        let p = entry?.path();
        if p.is_dir() {
            rust_files(&p, out)?;
        } else if p.extension().is_some_and(|e| e == "rs") {
            out.push(p);
        }
    }
    Ok(())
}

/// The most lines a source file may have, its test module excepted.
const MAX_SOURCE_LINES: usize = 750;

/// Lines of `text` before its test module (the first `#[cfg(test)]` at the
/// start of a line), or all of them.
fn source_lines(text: &str) -> usize {
    text.lines()
        .take_while(|l| !l.starts_with("#[cfg(test)]"))
        .count()
}

/// Every `.rs` file below `dir` (a crate's `src/`, so integration tests,
/// benches and examples are not walked): opens with a `//!` doc comment
/// and holds at most [`MAX_SOURCE_LINES`] lines of source.
fn check_docs(dir: &Path, problems: &mut Vec<String>) -> Result<()> {
    check_files(
        dir,
        "rs",
        "a //! doc comment",
        "//!",
        source_lines,
        problems,
    )
}

/// Every `.py` file below `dir` (the Python package's sources): opens with
/// a docstring and holds at most [`MAX_SOURCE_LINES`] lines.
fn check_python(dir: &Path, problems: &mut Vec<String>) -> Result<()> {
    check_files(
        dir,
        "py",
        "a docstring",
        "\"\"\"",
        |t| t.lines().count(),
        problems,
    )
}

/// Every file ending in `.ext` below `dir` opens with `opening` (named
/// `what`) and has at most [`MAX_SOURCE_LINES`] lines by `count`.
fn check_files(
    dir: &Path,
    ext: &str,
    what: &str,
    opening: &str,
    count: fn(&str) -> usize,
    problems: &mut Vec<String>,
) -> Result<()> {
    if !dir.exists() {
        return Ok(());
    }
    for entry in std::fs::read_dir(dir)? {
        let p = entry?.path();
        if p.is_dir() {
            check_files(&p, ext, what, opening, count, problems)?;
        } else if p.extension().is_some_and(|e| e == ext) {
            let text = std::fs::read_to_string(&p)?;
            if !text.trim_start().starts_with(opening) {
                problems.push(format!("{}: does not open with {what}", p.display()));
            }
            let lines = count(&text);
            if lines > MAX_SOURCE_LINES {
                problems.push(format!(
                    "{}: {lines} lines of source (tests excepted), over {MAX_SOURCE_LINES}: split it by what it holds",
                    p.display()
                ));
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_files_test_module_does_not_count_toward_its_size() {
        assert_eq!(source_lines("//! a\nfn f() {}\n"), 2);
        assert_eq!(
            source_lines("//! a\nfn f() {}\n#[cfg(test)]\nmod tests {\n}\n"),
            2
        );
        // An attribute inside an item is not the module.
        assert_eq!(source_lines("//! a\n    #[cfg(test)]\nfn f() {}\n"), 3);
    }

    #[test]
    fn the_tree_is_tidy() {
        let problems = check(&project_root()).unwrap();
        assert!(problems.is_empty(), "tidy:\n  {}", problems.join("\n  "));
    }

    #[test]
    fn a_stale_unsafe_list_or_crate_map_is_a_problem() {
        let doc = "text\n\n`unsafe` appears only in these files (checked):\n\n- `a/x.rs`: gathers\n  more words\n- `a/y.rs`\n\nafter\n- `a/z.rs`\n";
        let code = |files: &[&str]| files.iter().map(|f| f.to_string()).collect::<Vec<_>>();
        assert!(unsafe_list_problems(doc, &code(&["a/x.rs", "a/y.rs"])).is_empty());
        // A file the list misses, and a listed file with no unsafe.
        let p = unsafe_list_problems(doc, &code(&["a/x.rs", "a/w.rs"]));
        assert_eq!(p.len(), 2, "{p:?}");
        assert!(p[0].starts_with("a/w.rs: allows unsafe_code"));
        assert!(p[1].contains("lists a/y.rs"));
        assert_eq!(unsafe_list_problems("no list", &[]).len(), 1);
        // The code map against the crates.
        let map = "### `crates/a`\n### `crates/b`\n";
        assert!(crate_map_problems(map, &code(&["a", "b"])).is_empty());
        let p = crate_map_problems(map, &code(&["a", "c"]));
        assert_eq!(p.len(), 2, "{p:?}");
    }

    #[test]
    fn a_package_without_its_metadata_is_named_field_by_field() {
        let full = "[package]\nname = \"x\"\ndescription = \"d\"\nrepository.workspace = true\nreadme = \"README.md\"\nkeywords = []\ncategories = []\ndocumentation = \"u\"\n\n[dependencies]\n";
        assert!(missing_package_fields(full).is_empty());
        // A field of another table does not count.
        let partial =
            "[package]\nname = \"x\"\ndescription = \"d\"\n\n[dependencies]\nreadme = \"1\"\n";
        assert_eq!(
            missing_package_fields(partial),
            [
                "repository",
                "readme",
                "keywords",
                "categories",
                "documentation"
            ]
        );
    }

    #[test]
    fn dev_and_build_dependencies_count_as_edges() {
        let manifest = "[package]\nname = \"x\"\n\n[dependencies]\nmdp-core.workspace = true\nserde = { version = \"1\" }\n\n[dev-dependencies]\ndomains-factory.workspace = true\n\n[build-dependencies]\ncc = \"1\"\n\n[lints]\nworkspace = true\n";
        assert_eq!(
            dependencies(manifest),
            ["mdp-core", "serde", "domains-factory", "cc"]
        );
    }
}
