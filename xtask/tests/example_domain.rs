//! `cargo xtask` runs a domain it was not written for: with the registry's
//! example domain switched on (`IRLF_EXAMPLE_DOMAIN=1`), the help lists it
//! and `reproduce example` writes its summary and report section, with no
//! line of xtask naming it.

use std::process::Command;

fn xtask(args: &[&str]) -> (bool, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_xtask"))
        .args(args)
        .env("IRLF_EXAMPLE_DOMAIN", "1")
        .output()
        .expect("xtask runs");
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn the_registry_s_example_domain_is_listed_and_reproduced() {
    let (ok, help, err) = xtask(&["help"]);
    assert!(ok, "{err}");
    assert!(help.contains("  example "), "{help}");

    let dir = std::env::temp_dir().join(format!("xtask-example-{}", std::process::id()));
    let (ok, out, err) = xtask(&["reproduce", "example", "--out", dir.to_str().unwrap()]);
    assert!(ok, "{out}\n{err}");
    let summary: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("example/summary.json")).unwrap()).unwrap();
    assert_eq!(summary["domain"], "example");
    assert_eq!(summary["model"]["n_states"], 2);
    let report = std::fs::read_to_string(dir.join("REPORT.md")).unwrap();
    assert!(report.contains("## Example domain"), "{report}");
    std::fs::remove_dir_all(&dir).unwrap();

    // Without the switch there is no such domain.
    let out = Command::new(env!("CARGO_BIN_EXE_xtask"))
        .args(["reproduce", "example", "--out", dir.to_str().unwrap()])
        .env_remove("IRLF_EXAMPLE_DOMAIN")
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("unknown domain `example`"));
}
