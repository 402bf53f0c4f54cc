//! The reachable restriction plans, pushes and rolls out as the full model
//! does at every state it keeps.

use domains_socialnav::{behaviour, behaviour_in, build, draw_start_states, Reachable, Settings};
use irl_maxent::Evaluator;
use mdp_core::{Par, StartDistribution};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

#[test]
fn the_reachable_model_plans_and_pushes_as_the_full_model_at_its_states() {
    let settings = Settings::quick(3);
    let built = build(&settings).unwrap();
    let grid = settings.grid;
    let (d, f) = (
        built.dataset(&built.d).unwrap(),
        built.dataset(&built.f).unwrap(),
    );
    let reach = Reachable::new(&grid, &built.transition, &built.features, &[&d, &f]).unwrap();
    let r = reach.restriction();
    let n_full = built.transition.n_states();
    let n = reach.transition().n_states();
    assert!(n < n_full, "{n} of {n_full} states kept");
    // Every data state is kept, and the restricted data is the data.
    let d_r = reach.dataset(&d).unwrap();
    for (a, b) in d.trajectories().iter().zip(d_r.trajectories()) {
        let back: Vec<u32> = b
            .states
            .iter()
            .map(|&s| r.to_full(s as usize) as u32)
            .collect();
        assert_eq!(back, a.states);
        assert_eq!(b.actions, a.actions);
    }

    let k = built.features.n_features();
    let w: Vec<f64> = (0..k)
        .map(|i| ((i * 37 % 101) as f64 / 101.0 - 0.5) * 3.0)
        .collect();
    let plan = settings.plan();
    let mut full = Evaluator::new(&built.transition, plan, Par::Rayon, 4);
    let mut red = Evaluator::new(reach.transition(), plan, Par::Rayon, 4);
    full.plan(&[(&built.features, &w)]).unwrap();
    red.plan(&[(reach.features(), &w)]).unwrap();
    let (pf, pr) = (full.policy(), red.policy());
    let a_n = built.transition.n_actions();
    for t in 0..pf.horizon() {
        let (at_f, at_r) = (pf.at(t), pr.at(t));
        let (vf, vr) = (pf.values_at(t), pr.values_at(t));
        for s in 0..n {
            let sf = r.to_full(s);
            assert_eq!(
                vr[s].to_bits(),
                vf[sf].to_bits(),
                "t {t}, state {sf}: value"
            );
            for a in 0..a_n {
                assert_eq!(
                    at_r[s * a_n + a].to_bits(),
                    at_f[sf * a_n + a].to_bits(),
                    "t {t}, state {sf}, action {a}"
                );
            }
        }
    }

    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let starts = draw_start_states(&grid, 30, &mut rng);
    let starts_r = r.map_states(&starts, "start").unwrap();
    let p_full = StartDistribution::from_states(&starts, n_full).unwrap();
    let p_red = StartDistribution::from_states(&starts_r, n).unwrap();
    full.push(&[&p_full], &[&built.features]).unwrap();
    red.push(&[&p_red], &[reach.features()]).unwrap();
    let mu_f = &full.expectations(&built.features).unwrap()[0];
    let mu_r = &red.expectations(reach.features()).unwrap()[0];
    // The same sums, grouped by chunks of a different model size.
    for (i, (a, b)) in mu_f.iter().zip(mu_r).enumerate() {
        assert!(
            (a - b).abs() <= 1e-12 * a.abs().max(1.0),
            "feature {i}: {a} vs {b}"
        );
    }
    assert!(mu_f.iter().sum::<f64>() > 0.0);

    // Rollouts: the same draws give the same paths, measured on the grid.
    let (pf, pr) = (full.policy(), red.policy());
    let to_grid = |s: usize| r.to_full(s);
    let bf = behaviour(&grid, &built.transition, pf, &starts, 5, 9);
    let br = behaviour_in(&grid, reach.transition(), &to_grid, pr, &starts_r, 5, 9);
    assert_eq!(bf.reach, br.reach);
    assert_eq!(bf.contact, br.contact);
    assert_eq!(bf.min_distance, br.min_distance);
}
