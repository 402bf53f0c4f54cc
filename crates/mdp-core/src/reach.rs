//! [`PassiveRestriction`]: a factored model cut down to the passive states
//! its starts can reach, with the maps between the two numberings.
//!
//! A finite-horizon plan and a forward pass from a set of starts only ever
//! read the states reachable from those starts: the value at a state needs
//! the values of its successors, and the mass only flows to successors. When
//! the passive factor (the person, who ignores the robot) cannot reach part
//! of its states from the starts' passive states, every state with such a
//! passive component is dead weight. Restricting the passive factor to the
//! closure of the seeds gives a smaller [`FactoredTransition`] whose every
//! row is a row of the full model, renumbered monotonically: the backup of a
//! kept state reads the same entries in the same order, so a plan on the
//! restriction gives the full plan's values and policy at the kept states,
//! and a forward pass the same occupancy, up to the order in which the
//! forward pass sums its chunks (which depends on the number of states).

use crate::error::{MdpError, Result};
use crate::factored::FactoredTransition;
use crate::transition::Transition;

/// A [`FactoredTransition`] restricted to the passive states reachable from
/// a seed set, and the maps between its states and the full model's.
///
/// States of the restriction are `c * n_kept + q`, with `q` the rank of the
/// passive state among the kept ones; a full state `c * n_P + p` with `p`
/// kept maps to `c * n_kept + rank(p)`. Both numberings are increasing in
/// each other.
#[derive(Clone, Debug)]
pub struct PassiveRestriction {
    transition: FactoredTransition,
    kept: Vec<u32>,
    rank: Vec<u32>,
    n_passive_full: usize,
}

impl PassiveRestriction {
    /// The restriction of `full` to the passive states reachable (in any
    /// number of steps, including none) from `seeds`, passive states of
    /// `full`.
    ///
    /// # Errors
    /// [`MdpError::Empty`] for no seeds, [`MdpError::StateOutOfRange`] for a
    /// seed outside the passive factor.
    pub fn new(full: &FactoredTransition, seeds: &[u32]) -> Result<Self> {
        let passive = full.passive();
        let n_p = passive.n_states();
        if seeds.is_empty() {
            return Err(MdpError::Empty {
                what: "the seeds of a passive restriction",
            });
        }
        let mut reached = vec![false; n_p];
        let mut stack = Vec::with_capacity(seeds.len());
        for &p in seeds {
            if p as usize >= n_p {
                return Err(MdpError::StateOutOfRange {
                    context: "seed of a passive restriction".into(),
                    state: u64::from(p),
                    n_states: n_p,
                });
            }
            if !reached[p as usize] {
                reached[p as usize] = true;
                stack.push(p);
            }
        }
        // Every stored successor counts, zero-valued entries included, so
        // that each kept row is kept whole.
        while let Some(p) = stack.pop() {
            for &q in passive.row(p as usize, 0).0 {
                if !reached[q as usize] {
                    reached[q as usize] = true;
                    stack.push(q);
                }
            }
        }
        let kept: Vec<u32> = (0..n_p as u32).filter(|&p| reached[p as usize]).collect();
        let mut rank = vec![u32::MAX; n_p];
        for (q, &p) in kept.iter().enumerate() {
            rank[p as usize] = q as u32;
        }
        let mut indptr = Vec::with_capacity(kept.len() + 1);
        let mut indices = Vec::new();
        let mut values = Vec::new();
        indptr.push(0);
        for &p in &kept {
            let (succ, probs) = passive.row(p as usize, 0);
            indices.extend(succ.iter().map(|&q| rank[q as usize]));
            values.extend_from_slice(probs);
            indptr.push(indices.len());
        }
        let restricted = Transition::from_csr(kept.len(), 1, indptr, indices, values)?;
        let transition = FactoredTransition::new(full.controlled().clone(), restricted)?;
        Ok(PassiveRestriction {
            transition,
            kept,
            rank,
            n_passive_full: n_p,
        })
    }

    /// The restricted model.
    pub fn transition(&self) -> &FactoredTransition {
        &self.transition
    }

    /// The kept passive states of the full model, increasing.
    pub fn kept_passive(&self) -> &[u32] {
        &self.kept
    }

    /// States of the full model.
    pub fn n_states_full(&self) -> usize {
        self.transition.factor_states()[0] * self.n_passive_full
    }

    /// The full model's number of a state of the restriction.
    ///
    /// # Panics
    /// If `s` is not a state of the restriction (a caller bug).
    pub fn to_full(&self, s: usize) -> usize {
        let n_kept = self.kept.len();
        let (c, q) = (s / n_kept, s % n_kept);
        assert!(
            c < self.transition.factor_states()[0],
            "state {s} of the restriction out of range"
        );
        c * self.n_passive_full + self.kept[q] as usize
    }

    /// The restriction's number of a full state, `None` if its passive
    /// component is not kept or it is out of range.
    pub fn to_restricted(&self, s: usize) -> Option<usize> {
        if s >= self.n_states_full() {
            return None;
        }
        let (c, p) = (s / self.n_passive_full, s % self.n_passive_full);
        let q = self.rank[p];
        (q != u32::MAX).then(|| c * self.kept.len() + q as usize)
    }

    /// [`PassiveRestriction::to_restricted`] of each of `states`.
    ///
    /// # Errors
    /// [`MdpError::NotInRestriction`] naming `context` and the first state
    /// that is not kept.
    pub fn map_states(&self, states: &[u32], context: &str) -> Result<Vec<u32>> {
        states
            .iter()
            .map(|&s| {
                self.to_restricted(s as usize)
                    .map(|r| r as u32)
                    .ok_or_else(|| MdpError::NotInRestriction {
                        context: context.to_string(),
                        state: u64::from(s),
                    })
            })
            .collect()
    }

    /// The full model's number of every state of the restriction, in the
    /// restriction's order (increasing).
    pub fn full_states(&self) -> Vec<u32> {
        (0..self.transition.n_states())
            .map(|s| self.to_full(s) as u32)
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dynamics::Dynamics;
    use crate::features::{Features, Support};
    use crate::transition::TransitionBuilder;

    /// Controlled: 3 cells, 2 actions. Passive: 6 states, of which 0, 1, 2
    /// form a class reachable from 1; 3 and 4 another; 5 leads into the
    /// first class but nothing leads to 5.
    fn model() -> FactoredTransition {
        let mut c = TransitionBuilder::new(3, 2);
        for x in 0..3 {
            c.add(x, 0, x, 1.0).unwrap();
            c.add(x, 1, (x + 1) % 3, 0.7).unwrap();
            c.add(x, 1, x, 0.3).unwrap();
        }
        let mut p = TransitionBuilder::new(6, 1);
        for (s, succ) in [
            (0, vec![(0, 0.5), (1, 0.5)]),
            (1, vec![(1, 0.2), (2, 0.8)]),
            (2, vec![(0, 1.0)]),
            (3, vec![(3, 0.4), (4, 0.6)]),
            (4, vec![(4, 1.0)]),
            (5, vec![(0, 0.1), (5, 0.9)]),
        ] {
            for (q, pr) in succ {
                p.add(s, 0, q, pr).unwrap();
            }
        }
        FactoredTransition::new(c.build().unwrap(), p.build().unwrap()).unwrap()
    }

    #[test]
    fn the_closure_of_the_seeds_is_kept_and_nothing_else() {
        let full = model();
        let r = PassiveRestriction::new(&full, &[1]).unwrap();
        assert_eq!(r.kept_passive(), &[0, 1, 2]);
        let r = PassiveRestriction::new(&full, &[5, 4]).unwrap();
        assert_eq!(r.kept_passive(), &[0, 1, 2, 4, 5]);
        assert_eq!(r.transition().n_states(), 3 * 5);
        assert!(matches!(
            PassiveRestriction::new(&full, &[6]),
            Err(MdpError::StateOutOfRange { state: 6, .. })
        ));
        assert!(matches!(
            PassiveRestriction::new(&full, &[]),
            Err(MdpError::Empty { .. })
        ));
    }

    #[test]
    fn restricted_rows_are_the_full_rows_renumbered() {
        let full = model();
        let r = PassiveRestriction::new(&full, &[5]).unwrap();
        let t = r.transition();
        let n = t.n_states();
        for s in 0..n {
            let sf = r.to_full(s);
            assert_eq!(r.to_restricted(sf), Some(s));
            for a in 0..2 {
                let mut sum = 0.0;
                for s2 in 0..n {
                    let p = t.prob(s, a, s2);
                    assert_eq!(p.to_bits(), full.prob(sf, a, r.to_full(s2)).to_bits());
                    sum += p;
                }
                // Closed: a kept state's row has all its mass on kept states.
                assert!((sum - 1.0).abs() < 1e-12, "state {s} action {a}: {sum}");
            }
        }
        // A full state whose passive part was dropped has no restricted number.
        assert_eq!(r.to_restricted(full.state(1, 3)), None);
        assert!(matches!(
            r.map_states(&[full.state(2, 0) as u32, full.state(0, 3) as u32], "test starts"),
            Err(MdpError::NotInRestriction { state, .. }) if state == full.state(0, 3) as u64
        ));
        assert_eq!(r.full_states().len(), n);
    }

    #[test]
    fn the_backup_of_a_kept_state_is_the_full_backup_bit_for_bit() {
        let full = model();
        let r = PassiveRestriction::new(&full, &[1]).unwrap();
        let t = r.transition();
        let v_full: Vec<f64> = (0..full.n_states())
            .map(|s| (s as f64 * 0.37).sin())
            .collect();
        let v: Vec<f64> = r
            .full_states()
            .iter()
            .map(|&s| v_full[s as usize])
            .collect();
        let mut out_full = vec![0.0; full.n_states() * 2];
        let mut out = vec![0.0; t.n_states() * 2];
        full.expected_next(&v_full, 0..full.n_states(), &mut out_full);
        t.expected_next(&v, 0..t.n_states(), &mut out);
        for s in 0..t.n_states() {
            let sf = r.to_full(s);
            for a in 0..2 {
                assert_eq!(out[s * 2 + a].to_bits(), out_full[sf * 2 + a].to_bits());
            }
        }
    }

    #[test]
    fn selected_feature_rows_are_copies() {
        let rows: Vec<Vec<u32>> = (0..12u32).map(|r| vec![r % 4, 4 + r % 3]).collect();
        let phi = Features::sparse_binary_from_rows(Support::StateAction, 7, &rows).unwrap();
        let sel = phi.select_states(&[1, 5], 2).unwrap();
        assert_eq!(sel.rows(), 4);
        let w: Vec<f64> = (0..7).map(|k| 1.5f64.powi(k)).collect();
        for (i, &s) in [1usize, 5].iter().enumerate() {
            for a in 0..2 {
                assert_eq!(sel.dot_row(i * 2 + a, &w), phi.dot_row(s * 2 + a, &w));
            }
        }
        let dense =
            Features::dense(Support::State, 3, 2, vec![1.0, 2.0, 3.0, 4.0, 5.0, 6.0]).unwrap();
        let sel = dense.select_states(&[2, 0], 4).unwrap();
        assert_eq!(sel.dot_row(0, &[1.0, 10.0]), 65.0);
        assert_eq!(sel.dot_row(1, &[1.0, 10.0]), 21.0);
        assert!(matches!(
            dense.select_states(&[3], 4),
            Err(MdpError::StateOutOfRange { state: 3, .. })
        ));
    }
}
