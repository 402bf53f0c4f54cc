//! The Factory model against the specification's table, its non-zero count,
//! and its sanity values.

use domains_factory::{bit, build, outcomes, Action, FactoryVariant, W_D, W_F};
use feature_expect::{feature_expectations, value, ForwardPass};
use mdp_core::{Par, StartDistribution};
use soft_planner::{PlanSpec, SoftPlanner};

const C: FactoryVariant = FactoryVariant::Canonical;
const P: FactoryVariant = FactoryVariant::Prototype2015;

fn s(bits: &[u8]) -> usize {
    bits.iter().map(|b| 1usize << b).sum()
}

fn close(a: f64, b: f64) {
    assert!((a - b).abs() < 1e-12, "{a} vs {b}");
}

#[test]
fn actions_against_the_table() {
    use bit::*;
    // Bolt without both parts drilled does nothing.
    let shaped = s(&[A_SHAPED, B_SHAPED, A_DRILLED]);
    assert_eq!(outcomes(C, shaped, Action::Bolt), vec![(shaped, 1.0)]);
    // Bolt with everything ready joins with 0.8.
    let ready = s(&[A_SHAPED, B_SHAPED, A_DRILLED, B_DRILLED]);
    assert_eq!(
        outcomes(C, ready, Action::Bolt),
        vec![(ready, 0.2), (ready | 1 << JOINED, 0.8)]
    );
    // Glue with both parts shaped joins with 0.35 + 0.35 = 0.7 in total.
    let both = s(&[A_SHAPED, B_SHAPED, A_CLEAN, B_CLEAN]);
    let out = outcomes(C, both, Action::Glue);
    let joined: f64 = out
        .iter()
        .filter(|(x, _)| x & (1 << JOINED) != 0)
        .map(|(_, p)| p)
        .sum();
    close(joined, 0.7);
    // ... and dirties both parts with 0.35 + 0.15 = 0.5.
    let dirty: f64 = out.iter().filter(|(x, _)| x & 3 == 0).map(|(_, p)| p).sum();
    close(dirty, 0.5);
    // PaintA on a dirty part does nothing.
    assert_eq!(
        outcomes(C, s(&[A_SHAPED]), Action::PaintA),
        vec![(s(&[A_SHAPED]), 1.0)]
    );
    // PaintA on a clean part: 0.75 / 1.05, 0.25 / 1.05, 0.05 / 1.05.
    let clean = s(&[A_CLEAN]);
    let out = outcomes(C, clean, Action::PaintA);
    assert_eq!(out.len(), 3);
    close(out.iter().find(|(x, _)| *x == 0).unwrap().1, 0.25 / 1.05);
    close(
        out.iter().find(|(x, _)| *x == clean).unwrap().1,
        0.05 / 1.05,
    );
    close(
        out.iter()
            .find(|(x, _)| *x == s(&[A_CLEAN, A_PAINTED]))
            .unwrap()
            .1,
        0.75 / 1.05,
    );
    // Washing B: clean with 0.9.
    assert_eq!(
        outcomes(C, 0, Action::WashB),
        vec![(0, 0.1), (s(&[B_CLEAN]), 0.9)]
    );
    // Drilling a joined part does nothing; shaping it always succeeds.
    let j = s(&[JOINED, A_PAINTED]);
    assert_eq!(outcomes(C, j, Action::DrillA), vec![(j, 1.0)]);
    assert_eq!(
        outcomes(C, j, Action::ShapeA),
        vec![(s(&[JOINED, A_SHAPED]), 1.0)]
    );
    // Reshaping a shaped, unpainted part: the success and the paint-stripping
    // outcomes reach the same state and add up (0.9); ruin has 0.1.
    let sh = s(&[A_SHAPED, A_DRILLED, A_CLEAN]);
    let out = outcomes(C, sh, Action::ShapeA);
    assert_eq!(out.len(), 2);
    close(out.iter().find(|(x, _)| *x == sh).unwrap().1, 0.9);
    close(out.iter().find(|(x, _)| *x == 0).unwrap().1, 0.1);
    // Glue with A shaped and B not: spill with 0.5.
    let a_only = s(&[A_SHAPED, A_CLEAN, B_CLEAN]);
    assert_eq!(
        outcomes(C, a_only, Action::Glue),
        vec![(s(&[A_SHAPED]), 0.5), (a_only, 0.5)]
    );
}

#[test]
fn prototype_deviations() {
    use bit::*;
    // 1: PaintA painted with 0.25 / 0.30 = 0.833, no change with 0.167, no dirt.
    let clean = s(&[A_CLEAN]);
    let out = outcomes(P, clean, Action::PaintA);
    assert_eq!(out.len(), 2);
    close(
        out.iter()
            .find(|(x, _)| *x == s(&[A_CLEAN, A_PAINTED]))
            .unwrap()
            .1,
        0.25 / 0.30,
    );
    // PaintB is as in Canonical.
    assert_eq!(
        outcomes(P, s(&[B_CLEAN]), Action::PaintB),
        outcomes(C, s(&[B_CLEAN]), Action::PaintB)
    );
    // 2: reshaping an already shaped, unpainted part ruins it with 0.5.
    let sh = s(&[A_SHAPED]);
    let out = outcomes(P, sh, Action::ShapeA);
    close(out.iter().find(|(x, _)| *x == 0).unwrap().1, 0.5);
    // 3: gluing with A shaped and B unshaped does nothing.
    let a_only = s(&[A_SHAPED, A_CLEAN, B_CLEAN]);
    assert_eq!(outcomes(P, a_only, Action::Glue), vec![(a_only, 1.0)]);
    // ... but with A unshaped it spills.
    assert_eq!(outcomes(P, s(&[A_CLEAN]), Action::Glue).len(), 2);
}

#[test]
fn transition_has_the_specified_size_and_validates() {
    // build() goes through mdp-core's validation (rows sum to one, sorted, in range).
    let m = build(C).unwrap();
    assert_eq!(m.n_states(), 512);
    assert_eq!(m.n_actions(), 10);
    assert_eq!(m.transition().nnz(), 7872);
    let max_row = (0..512 * 10)
        .map(|r| m.transition().indptr()[r + 1] - m.transition().indptr()[r])
        .max();
    assert_eq!(max_row, Some(4));
    assert!(build(P).is_ok());
}

#[test]
fn sanity_values_of_the_specification() {
    // Section 6: uniform start, h = 15, features counted at t = 1..15.
    let m = build(C).unwrap();
    let start = StartDistribution::uniform(512);
    let mu_of = |w: &[f64]| {
        let pi = SoftPlanner::new(PlanSpec::time_indexed(15), Par::Seq)
            .plan(m.transition(), &m.features().reward(w))
            .unwrap();
        let occ = ForwardPass::new(Par::Seq)
            .occupancy(m.transition(), &pi, &[&start], 1.0)
            .unwrap();
        (
            feature_expectations(&occ, m.features(), Par::Seq)
                .unwrap()
                .remove(0),
            pi,
        )
    };
    let check = |got: &[f64], want: &[f64]| {
        for (g, w) in got.iter().zip(want) {
            assert!((g - w).abs() <= 5e-4, "{got:?} vs {want:?}");
        }
    };
    let (mu_d, pi_d) = mu_of(&W_D);
    check(&mu_d, &[9.152, 9.152, 8.030, 8.030, 10.380]);
    check(&[value(&W_D, &mu_d), value(&W_F, &mu_d)], &[9.194, -9.313]);
    let (mu_f, pi_f) = mu_of(&W_F);
    check(&mu_f, &[13.228, 7.968, 10.886, 5.571, 7.509]);
    check(&[value(&W_F, &mu_f), value(&W_D, &mu_f)], &[1.769, 8.415]);
    let (mu_u, _) = mu_of(&[0.0; 5]);
    check(&mu_u, &[7.832, 7.832, 5.430, 5.430, 8.955]);
    // At s = 0, t = 1: pi_D highest on WashA and WashB (0.164 each); pi_F puts 0.702 on WashA.
    let wa = Action::WashA as usize;
    let wb = Action::WashB as usize;
    check(&[pi_d.prob(0, 0, wa), pi_d.prob(0, 0, wb)], &[0.164, 0.164]);
    let best = (0..10)
        .max_by(|&a, &b| pi_d.prob(0, 0, a).total_cmp(&pi_d.prob(0, 0, b)))
        .unwrap();
    assert!(best == wa || best == wb);
    check(&[pi_f.prob(0, 0, wa)], &[0.702]);
}
