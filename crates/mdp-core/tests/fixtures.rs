//! The committed model file (`tests/data/two-state.irlf`, a link to the
//! workspace's `fixtures/`, packaged as a file) still decodes to the model
//! built here: a regression test of the file format.
#![cfg(feature = "serde")]

use std::path::PathBuf;

use mdp_core::{Features, Mdp, Support, TransitionBuilder};

/// The stay/switch model of the docs: two states; action 0 stays, action 1
/// moves to the other state with probability 0.9 and stays with 0.1. Feature:
/// "in state 1".
fn two_state() -> Mdp {
    let mut b = TransitionBuilder::new(2, 2);
    for s in 0..2 {
        b.add(s, 0, s, 1.0).unwrap();
        b.add(s, 1, 1 - s, 0.9).unwrap().add(s, 1, s, 0.1).unwrap();
    }
    let phi = Features::sparse_binary_from_rows(Support::State, 1, &[vec![], vec![0u32]]).unwrap();
    Mdp::new(b.build().unwrap(), phi).unwrap()
}

#[test]
fn committed_fixture_decodes_to_the_same_model() {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/two-state.irlf");
    if std::env::var_os("IRLF_WRITE_FIXTURES").is_some() {
        // The link's target, so that the atomic write (a rename) replaces
        // the file in `fixtures/`, not the link.
        two_state()
            .save(std::fs::canonicalize(&path).unwrap())
            .unwrap();
    }
    let loaded = Mdp::load(&path).unwrap();
    assert_eq!(loaded, two_state());
    assert_eq!(loaded.transition().prob(0, 1, 1), 0.9);
}
