//! What makes the section 4.3 experiment meaningful: one target region for
//! every caller, a model that supports its data, failed runs that fail, a
//! ground truth that converges, and the claim rows.

use domains_socialnav::features::{self, OFFSETS};
use domains_socialnav::generate::{generate, DataSpec, RunKind};
use domains_socialnav::grid::Grid;
use domains_socialnav::sim::STOP;
use domains_socialnav::{build, ground_truth, CellStats, Settings, SocialNav};
use irl_maxent::{
    Demonstrations, FitFailure, LearnConfig, MaxEntIrl, OnFailure, Optimizer, StopReason,
};
use irlf_experiment::domain::Silent;

#[test]
fn the_model_supports_every_demonstrated_step_on_the_quick_and_the_full_grid() {
    for settings in [Settings::quick(2016), Settings::full(2016)] {
        let built = build(&settings).unwrap();
        assert_eq!(
            built.zero_probability_steps().unwrap(),
            [0, 0],
            "grid {}",
            settings.grid.n
        );
        // The same check the learners make: every step of D and F passes.
        for runs in [&built.d, &built.f] {
            let data = built.dataset(runs).unwrap();
            data.check_transitions(&built.transition).unwrap();
        }
    }
}

#[test]
fn feature_b7_stop_at_target_is_the_target_region() {
    // On 15 x 15 cells R_T is the 3 x 3 block, so the flag, the expert's
    // stopping rule and the reach metric are tested against one function.
    let grid = Grid::FULL;
    let phi = features::build(&grid).unwrap();
    let (indptr, indices) = phi.sparse_parts().unwrap();
    let flag = (OFFSETS[6] + 3) as u32;
    let n_p = grid.n_person();
    let mut in_region = 0;
    for r in 0..grid.n_robot() {
        for (a, expect) in [(STOP, grid.in_target_region(r)), (0, false)] {
            let row = (r * n_p + 5) * 9 + a;
            let has = indices[indptr[row]..indptr[row + 1]].contains(&flag);
            assert_eq!(has, expect, "cell {r}, action {a}");
        }
        in_region += usize::from(grid.in_target_region(r));
    }
    assert_eq!(in_region, 9);
    // The expert stops on its first decision in R_T, and the cell measure
    // of the data finds that decision.
    let d = generate(&DataSpec::paper(3), &grid, false).unwrap();
    for run in &d {
        let t = run.reached_at.expect("every expert run arrives");
        assert!(grid.at_target(run.worlds[t].robot));
        assert!(t == 0 || !grid.at_target(run.worlds[t - 1].robot));
        assert_eq!(
            domains_socialnav::Events::of_run(&grid, run).arrival,
            Some(t)
        );
    }
    assert_eq!(CellStats::of_runs(&grid, &d).reach_rate, 1.0);
}

#[test]
fn failed_runs_fail_for_the_whole_episode_and_do_not_do_the_task() {
    let grid = Grid::FULL;
    let spec = DataSpec::paper(2016);
    let f = generate(&spec, &grid, true).unwrap();
    assert_eq!(f.len(), 59);
    let st = CellStats::of_runs(&grid, &f);
    // F never aims at the target: few runs pass through R_T at all, where
    // every run of D ends there.
    assert!(st.reach_rate < 0.3, "F reaches R_T in {}", st.reach_rate);
    // Blockers stay stopped once stopped (up to exploration): from the
    // first two stops in a row, at least 70 % of the decisions are stops.
    for run in f.iter().filter(|r| r.kind == RunKind::Block) {
        let first = run
            .actions
            .windows(2)
            .position(|w| w == [STOP, STOP])
            .expect("a blocker stops");
        let stops = run.actions[first..].iter().filter(|&&a| a == STOP).count();
        assert!(
            stops as f64 >= 0.7 * (run.actions.len() - first) as f64,
            "{stops} stops after {first}"
        );
    }
    // Run-into keeps pushing: contact in the second half of the episode too.
    let late_contact = f
        .iter()
        .filter(|r| r.kind == RunKind::RunInto)
        .filter(|r| {
            r.worlds[15..]
                .iter()
                .any(|w| domains_socialnav::sim::dist(w.robot, w.person.pos) < 0.6)
        })
        .count();
    assert!(late_contact >= 15, "{late_contact} of 20");
}

#[test]
fn the_quick_ground_truth_converges_and_without_a_penalty_is_shown_infeasible() {
    let settings = Settings::quick(2016);
    let built = build(&settings).unwrap();
    let (gt, cached) = ground_truth(&built, None, &Silent).unwrap();
    assert!(!cached);
    for fit in [&gt.fit_d, &gt.fit_f] {
        assert!(fit.converged, "{fit:?}");
        assert_eq!(fit.stop, "converged");
        assert!(fit.planner_calls <= settings.ground_truth_planner_calls);
    }
    // At the penalised optimum mu_pi - mu~ = -l2 w: the residual mismatch
    // is at most l2 |w|_inf plus the tolerance.
    for (fit, w) in [(&gt.fit_d, &gt.w_d), (&gt.fit_f, &gt.w_f)] {
        let w_max = w.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        assert!(fit.final_mismatch <= settings.ground_truth_l2 * w_max + gt.tolerance + 1e-9);
    }
    // Without the penalty the dual of D is unbounded below, with a proof.
    let demos = Demonstrations::from_dataset(
        built.dataset(&built.d).unwrap(),
        &built.features,
        &built.transition,
        1.0,
    )
    .unwrap();
    let config = LearnConfig {
        optimizer: Optimizer::Lbfgs(Default::default()),
        max_iterations: 100,
        max_planner_calls: Some(100),
        tolerance: settings.ground_truth_tolerance,
        on_failure: OnFailure::Stop,
        ..LearnConfig::new(settings.data.horizon)
    };
    let fit = MaxEntIrl::new(config)
        .fit(&built.transition, &built.features, &demos)
        .unwrap();
    assert!(
        matches!(fit.stop, StopReason::Unbounded { .. }),
        "{}",
        fit.stop
    );
    let Some(FitFailure::Unbounded(u)) = &fit.failure else {
        panic!("no certificate")
    };
    assert!(u.certificate_dual < 0.0);
}

#[test]
fn claim_rows_on_a_synthetic_result() {
    let dir = std::env::temp_dir().join(format!("socialnav-claims-{}", std::process::id()));
    let mut s = Settings::quick(9);
    s.grid.n = 3;
    s.ground_truth_iterations = 3;
    s.step_iterations = 2;
    s.runs = 6;
    s.iterations = 12;
    s.n_test = 4;
    s.rollouts_per_start = 1;
    let out = SocialNav.run(&s, &dir, &Silent).unwrap();
    let mut r = out.summary.scenarios["socialnav"].clone();
    // Synthetic curves: IRL flat at 1; IRLF rising to 5 with a swing of
    // 4 in its first iterations and none in its last; annealed rising
    // smoothly to 6. V_F: every learner at the success policy's level.
    let success = r.reference["success_policy"].v_f_test;
    let failure = success + 10.0;
    r.reference.get_mut("failure_policy").unwrap().v_f_test = failure;
    let curve = |f: &dyn Fn(usize) -> f64| -> Vec<(f64, f64)> {
        (0..12).map(|i| (f(i), success + 0.01 * i as f64)).collect()
    };
    for run in 0..6 {
        let k = run as f64 * 0.01;
        r.learners.get_mut("irl").unwrap().curves[run] = curve(&|_| 1.0 + k);
        r.learners.get_mut("irlf").unwrap().curves[run] = curve(&|i| {
            if i < 6 {
                [2.0, 6.0][i % 2] + k
            } else {
                5.0 + k
            }
        });
        r.learners.get_mut("irlf_annealed").unwrap().curves[run] =
            curve(&|i| (i as f64 * 0.5).min(6.0) + k);
    }
    let rows = domains_socialnav::claims::claims(&r).unwrap();
    // The verdicts of the rows whose statement contains `needle` (or, with
    // `start`, begins with it).
    let verdicts = |needle: &str, start: bool| -> Vec<String> {
        rows.iter()
            .filter(|c| {
                if start {
                    c.statement.starts_with(needle)
                } else {
                    c.statement.contains(needle)
                }
            })
            .map(|c| format!("{:?}", c.verdict).to_lowercase())
            .collect()
    };
    let verdict = |needle: &str| verdicts(needle, false);
    assert_eq!(rows.len(), 12);
    assert_eq!(
        verdicts(
            "IRLF substantially outperforms IRL with respect to w^D* (final",
            true
        ),
        ["holds"]
    );
    assert_eq!(
        verdicts(
            "IRLF substantially outperforms IRL with respect to w^D* (first",
            true
        ),
        ["holds"]
    );
    assert_eq!(verdict("sufficient to score very low"), ["holds"; 3]);
    assert_eq!(verdict("still converges"), ["holds"]);
    assert_eq!(verdict("clearly oscillates"), ["holds"]);
    assert_eq!(verdict("is stable"), ["holds"]);
    // The "score very low" differences by hand: |V - failure| - |V - success|.
    let row = rows
        .iter()
        .find(|c| c.statement.contains("(IRL: final"))
        .unwrap();
    let v = success + 0.11;
    assert!((row.differences[0] - ((v - failure).abs() - (v - success).abs())).abs() < 1e-9);
    let _ = std::fs::remove_dir_all(&dir);
}
