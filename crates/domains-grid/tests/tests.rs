//! The gridworld against hand-worked moves, feature indices, encoding and
//! validation.

use domains_grid::{weights, Grid, State, SCENARIOS};

fn st(robot: (usize, usize), obstacle: (usize, usize), motion: usize) -> State {
    State {
        robot,
        obstacle,
        motion,
    }
}

#[test]
fn moves_by_hand() {
    let g = Grid::default();
    let step = |s: State, a: usize| g.decode(g.step(g.encode(s), a));
    // Robot moves; obstacle stopped stays.
    assert_eq!(step(st((1, 1), (3, 3), 0), 1), st((2, 1), (3, 3), 0));
    assert_eq!(step(st((1, 1), (3, 3), 0), 2), st((0, 1), (3, 3), 0));
    assert_eq!(step(st((1, 1), (3, 3), 0), 3), st((1, 2), (3, 3), 0));
    assert_eq!(step(st((1, 1), (3, 3), 0), 4), st((1, 0), (3, 3), 0));
    assert_eq!(step(st((1, 1), (3, 3), 0), 0), st((1, 1), (3, 3), 0));
    // Walls: the robot stays.
    assert_eq!(step(st((0, 0), (3, 3), 0), 2), st((0, 0), (3, 3), 0));
    assert_eq!(step(st((0, 0), (3, 3), 0), 4), st((0, 0), (3, 3), 0));
    assert_eq!(step(st((4, 4), (3, 3), 0), 1), st((4, 4), (3, 3), 0));
    assert_eq!(step(st((4, 4), (3, 3), 0), 3), st((4, 4), (3, 3), 0));
    // Each motion, with wrap-around at the edges.
    assert_eq!(step(st((0, 0), (2, 2), 1), 0), st((0, 0), (3, 2), 1));
    assert_eq!(step(st((0, 0), (4, 2), 1), 0), st((0, 0), (0, 2), 1));
    assert_eq!(step(st((0, 0), (0, 2), 2), 0), st((0, 0), (4, 2), 2));
    assert_eq!(step(st((0, 0), (2, 4), 3), 0), st((0, 0), (2, 0), 3));
    assert_eq!(step(st((0, 0), (2, 0), 4), 0), st((0, 0), (2, 4), 4));
}

#[test]
fn encode_decode_round_trip_and_index_formula() {
    let g = Grid::default();
    for s in 0..3125 {
        assert_eq!(g.encode(g.decode(s)), s);
    }
    // s = x_r + 5 y_r + 25 x_o + 125 y_o + 625 m.
    assert_eq!(g.encode(st((1, 2), (3, 4), 2)), 1 + 10 + 75 + 500 + 1250);
}

#[test]
fn features_of_named_states() {
    let g = Grid::default();
    // Robot on the target and on the obstacle: distances all 0.
    assert_eq!(
        g.active_features(g.encode(st((4, 4), (4, 4), 0))),
        [0, 5, 10, 15]
    );
    // Robot at (0, 1), obstacle at (3, 3): |0-4| = 4, |1-4| = 3, |0-3| = 3, |1-3| = 2.
    assert_eq!(
        g.active_features(g.encode(st((0, 1), (3, 3), 4))),
        [4, 8, 13, 17]
    );
}

#[test]
fn model_validates_with_the_expected_shape() {
    let m = Grid::default().build().unwrap();
    assert_eq!(
        (m.n_states(), m.n_actions(), m.transition().nnz()),
        (3125, 5, 3125 * 5)
    );
    assert_eq!(m.features().n_features(), 20);
    let small = Grid {
        size: 3,
        target: (2, 2),
    }
    .build()
    .unwrap();
    assert_eq!(small.n_states(), 5 * 81);
    assert!(Grid {
        size: 3,
        target: (3, 0)
    }
    .build()
    .is_err());
}

#[test]
fn ground_truth_weights() {
    let w = weights("reach_avoid", 5).unwrap();
    assert_eq!(
        (w[0], w[5], w[10], w[15], w[1]),
        (0.0, 0.0, -10.0, -10.0, -7.0)
    );
    let w = weights("collide", 5).unwrap();
    assert_eq!(
        (w[10], w[15], w[11], w[16], w[0]),
        (1.0, 1.0, 0.0, 0.0, -7.0)
    );
    let w = weights("reach", 5).unwrap();
    assert_eq!((w[0], w[5], w[10]), (-3.0, -3.0, -7.0));
    let w = weights("collide_reach", 5).unwrap();
    assert_eq!(
        (w[10], w[15], w[11], w[16], w[0], w[5]),
        (-1.0, -1.0, -7.0, -7.0, 1.0, 1.0)
    );
    assert!(weights("nope", 5).is_err());
    for (_, d, f) in SCENARIOS {
        assert_eq!(weights(d, 5).unwrap().len(), 20);
        assert_eq!(weights(f, 5).unwrap().len(), 20);
    }
}
