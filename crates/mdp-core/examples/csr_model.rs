//! A model from your own CSR arrays, checked on the way in.
//!
//! A corridor of four states; action 0 moves left and action 1 right, each
//! succeeding with probability 0.8 and staying put otherwise. The arrays are
//! what `scipy.sparse.csr_matrix` of shape `(S * A, S)` holds, rows
//! `s * A + a`. Then the same arrays with one probability mistyped, to show
//! the error a bad row gets.
//!
//! `cargo run -p mdp-core --example csr_model`
#![allow(clippy::print_stdout)]

use mdp_core::{Features, Mdp, MdpError, Support, Transition};

const S: usize = 4;
const A: usize = 2;

/// The corridor's CSR arrays: per row, the successors in increasing order.
fn corridor(p_move: f64) -> (Vec<usize>, Vec<u32>, Vec<f64>) {
    let (mut indptr, mut indices, mut values) = (vec![0], Vec::new(), Vec::new());
    for s in 0..S {
        for a in 0..A {
            let target = if a == 0 {
                s.saturating_sub(1)
            } else {
                (s + 1).min(S - 1)
            };
            let mut row = vec![(s as u32, 1.0 - p_move)];
            match target.cmp(&s) {
                std::cmp::Ordering::Equal => row[0].1 = 1.0,
                std::cmp::Ordering::Less => row.insert(0, (target as u32, p_move)),
                std::cmp::Ordering::Greater => row.push((target as u32, p_move)),
            }
            for (j, p) in row {
                indices.push(j);
                values.push(p);
            }
            indptr.push(indices.len());
        }
    }
    (indptr, indices, values)
}

fn main() -> Result<(), MdpError> {
    let (indptr, indices, values) = corridor(0.8);
    let t = Transition::from_csr(S, A, indptr, indices, values)?;
    // One feature: "at the right end".
    let rows: Vec<Vec<u32>> = (0..S)
        .map(|s| if s == S - 1 { vec![0] } else { vec![] })
        .collect();
    let phi = Features::sparse_binary_from_rows(Support::State, 1, &rows)?;
    let mdp = Mdp::new(t, phi)?;
    println!(
        "{} states, {} actions, {} non-zeros; P(s'=2 | s=1, right) = {}",
        mdp.n_states(),
        mdp.n_actions(),
        mdp.transition().nnz(),
        mdp.transition().prob(1, 1, 2)
    );

    // The same arrays with 0.8 typed as 0.08 in row (2, right).
    let (indptr, indices, mut values) = corridor(0.8);
    let row = 2 * A + 1;
    values[indptr[row] + 1] = 0.08;
    match Transition::from_csr(S, A, indptr, indices, values) {
        Err(e @ MdpError::RowNotStochastic { .. }) => println!("refused: {e}"),
        other => panic!("a row summing to 0.28 must be refused, got {other:?}"),
    }
    Ok(())
}
