//! The continuous simulator (`docs/domains/socialnav.md`, section 1): a holonomic robot and a
//! standing or walking person in a 5 m x 5 m arena with clamping walls.
//!
//! Time advances in physics steps of 0.1 s; the robot decides once per
//! second. The person ignores the robot, so the model's factorisation into a
//! robot factor and a person factor is exact.

use rand::Rng;
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

/// Side of the square arena, metres.
pub const ARENA: f64 = 5.0;
/// Physics step, seconds.
pub const PHYSICS_DT: f64 = 0.1;
/// Physics steps per decision (one decision per second).
pub const STEPS_PER_DECISION: usize = 10;
/// Commanded robot speed, m/s.
pub const ROBOT_SPEED: f64 = 0.40;
/// Standard deviation of the speed noise added at each decision, m/s.
pub const SPEED_NOISE: f64 = 0.03;
/// Standard deviation of the heading noise added at each decision, degrees.
pub const HEADING_NOISE_DEG: f64 = 8.0;
/// Standard deviation of a walker's heading noise, degrees.
pub const WALKER_NOISE_DEG: f64 = 5.0;
/// The target `T = (25/6, 2.5)` m (the centre of cell (12, 7) on the
/// 15 x 15 grid).
pub const TARGET: [f64; 2] = [25.0 / 6.0, 2.5];
/// Contact: robot-person distance below this (two radii of 0.25 m).
pub const CONTACT: f64 = 0.5;
/// The stop action.
pub const STOP: usize = 8;
/// Number of actions: 8 headings (`a * 45` degrees, 0 = +x,
/// counter-clockwise) and stop.
pub const N_ACTIONS: usize = 9;

/// Unit vector at `deg` degrees.
pub fn unit(deg: f64) -> [f64; 2] {
    let r = deg.to_radians();
    [r.cos(), r.sin()]
}

/// Euclidean distance.
pub fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

/// A standard normal draw (Box-Muller on two uniforms).
pub fn normal(rng: &mut ChaCha8Rng) -> f64 {
    let u1: f64 = 1.0 - rng.random::<f64>(); // (0, 1]
    let u2: f64 = rng.random();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

fn clamp_arena(p: [f64; 2]) -> [f64; 2] {
    [p[0].clamp(0.0, ARENA), p[1].clamp(0.0, ARENA)]
}

fn inside(p: [f64; 2]) -> bool {
    (0.0..=ARENA).contains(&p[0]) && (0.0..=ARENA).contains(&p[1])
}

/// The person: standing (keeps its facing) or walking at a constant speed
/// along one of 8 headings, turning back at a wall.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Person {
    /// Position, metres.
    pub pos: [f64; 2],
    /// Heading index `k`: the person faces (and a walker walks along)
    /// `k * 45` degrees.
    pub heading: usize,
    /// Walking (true) or standing.
    pub walking: bool,
    /// Walking speed, m/s (0 for a stander).
    pub speed: f64,
}

impl Person {
    /// The nominal heading `k * 45` in degrees.
    pub fn heading_deg(&self) -> f64 {
        self.heading as f64 * 45.0
    }

    /// Unit vector of the nominal heading.
    pub fn dir(&self) -> [f64; 2] {
        unit(self.heading_deg())
    }

    /// Where a constant-velocity prediction puts the person after `t`
    /// seconds: `p + u t h` (a stander stays).
    pub fn predict(&self, t: f64) -> [f64; 2] {
        let h = self.dir();
        [
            self.pos[0] + self.speed * t * h[0],
            self.pos[1] + self.speed * t * h[1],
        ]
    }

    /// The mode `m = k + 8 * standing` of the discrete model.
    pub fn mode(&self) -> usize {
        self.heading + if self.walking { 0 } else { 8 }
    }

    /// `(forward, lateral)` of `q` in the person's frame.
    pub fn frame(&self, q: [f64; 2]) -> (f64, f64) {
        let h = self.dir();
        let d = [q[0] - self.pos[0], q[1] - self.pos[1]];
        (d[0] * h[0] + d[1] * h[1], -d[0] * h[1] + d[1] * h[0])
    }

    /// Whether `q` is in this walker's path: `0 < forward <= 1.5` m and
    /// `|lateral| <= 0.35` m (never for a stander).
    pub fn in_path(&self, q: [f64; 2]) -> bool {
        let (f, l) = self.frame(q);
        self.walking && f > 0.0 && f <= 1.5 && l.abs() <= 0.35
    }
}

/// The state of the world at one decision.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct World {
    /// Robot position, metres.
    pub robot: [f64; 2],
    /// The person.
    pub person: Person,
}

/// What one decision's ten physics steps logged.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepLog {
    /// Smallest robot-person distance over the physics steps (and the
    /// decision's end point).
    pub min_distance: f64,
    /// Any physics step with the robot in the walker's path.
    pub entered_path: bool,
    /// The walker turned at a wall during the decision.
    pub bounced: bool,
}

impl World {
    /// Advances one decision under action `a`: the robot moves at
    /// `0.40 + N(0, 0.03^2)` m/s along `a * 45 + N(0, 8^2)` degrees (stays
    /// for `a = STOP`), clamped at the walls; a walker keeps its heading
    /// with 5 degrees of noise and, at a wall, stays put that physics step
    /// and turns by 180 degrees.
    pub fn step(&mut self, a: usize, rng: &mut ChaCha8Rng) -> StepLog {
        let robot_v = if a < STOP {
            let speed = ROBOT_SPEED + SPEED_NOISE * normal(rng);
            let d = unit(a as f64 * 45.0 + HEADING_NOISE_DEG * normal(rng));
            [speed * d[0], speed * d[1]]
        } else {
            [0.0, 0.0]
        };
        let mut psi = if self.person.walking {
            self.person.heading_deg() + WALKER_NOISE_DEG * normal(rng)
        } else {
            self.person.heading_deg()
        };
        let mut log = StepLog {
            min_distance: dist(self.robot, self.person.pos),
            entered_path: self.person.in_path(self.robot),
            bounced: false,
        };
        for _ in 0..STEPS_PER_DECISION {
            self.robot = clamp_arena([
                self.robot[0] + robot_v[0] * PHYSICS_DT,
                self.robot[1] + robot_v[1] * PHYSICS_DT,
            ]);
            if self.person.walking {
                let d = unit(psi);
                let u = self.person.speed * PHYSICS_DT;
                let next = [self.person.pos[0] + u * d[0], self.person.pos[1] + u * d[1]];
                if inside(next) {
                    self.person.pos = next;
                } else {
                    self.person.heading = (self.person.heading + 4) % 8;
                    psi += 180.0;
                    log.bounced = true;
                }
            }
            log.min_distance = log.min_distance.min(dist(self.robot, self.person.pos));
            log.entered_path |= self.person.in_path(self.robot);
        }
        log
    }
}

/// Draws a start (`docs/domains/socialnav.md`, section 1): the robot uniform in `[0,1] x [0,5]`;
/// with probability 1/2 a stander uniform in `[1.67,3.33] x [1,4]` facing
/// one of 8 directions, else a walker with `x` in `[1.33,3.67]`, either from
/// `y < 0.67` heading N, NE or NW or from `y > 4.33` heading S, SE or SW,
/// at a speed uniform in `[0.3, 0.7]` m/s. `walking` forces the kind.
pub fn draw_start(rng: &mut ChaCha8Rng, walking: Option<bool>) -> World {
    let robot = [rng.random_range(0.0..1.0), rng.random_range(0.0..ARENA)];
    let walking = walking.unwrap_or_else(|| rng.random_bool(0.5));
    let region = if walking {
        let from_south = rng.random_bool(0.5);
        &START_REGIONS[if from_south { 0 } else { 1 }]
    } else {
        &START_REGIONS[2]
    };
    let pos = [
        rng.random_range(region.x.clone()),
        rng.random_range(region.y.clone()),
    ];
    let heading = region.headings[rng.random_range(0..region.headings.len())];
    let person = Person {
        pos,
        heading,
        walking,
        speed: if walking {
            rng.random_range(0.3..0.7)
        } else {
            0.0
        },
    };
    World { robot, person }
}

/// A region a start's person is drawn from: a box of positions and the
/// headings allowed in it.
#[derive(Clone, Debug)]
pub struct StartRegion {
    /// Walking (else standing).
    pub walking: bool,
    /// Range of the x coordinate (m).
    pub x: std::ops::Range<f64>,
    /// Range of the y coordinate (m).
    pub y: std::ops::Range<f64>,
    /// Headings (multiples of 45 degrees) drawn uniformly.
    pub headings: &'static [usize],
}

/// The regions of [`draw_start`]: a walker entering from the south edge
/// (heading north, north-east or north-west), one entering from the north
/// edge, and a stander in the middle of the arena (any heading).
pub const START_REGIONS: [StartRegion; 3] = [
    StartRegion {
        walking: true,
        x: 1.33..3.67,
        y: 0.0..0.67,
        headings: &[2, 1, 3],
    },
    StartRegion {
        walking: true,
        x: 1.33..3.67,
        y: 4.33..ARENA,
        headings: &[6, 7, 5],
    },
    StartRegion {
        walking: false,
        x: 1.67..3.33,
        y: 1.0..4.0,
        headings: &[0, 1, 2, 3, 4, 5, 6, 7],
    },
];

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn walls_clamp_the_robot() {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let mut w = World {
            robot: [0.1, 4.9],
            person: Person {
                pos: [2.5, 2.5],
                heading: 0,
                walking: false,
                speed: 0.0,
            },
        };
        for _ in 0..5 {
            w.step(3, &mut rng); // north-west, into the corner
        }
        assert_eq!(w.robot, [0.0, ARENA]);
    }

    #[test]
    fn a_stander_stays_and_stop_stays() {
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        let p = Person {
            pos: [2.0, 3.0],
            heading: 5,
            walking: false,
            speed: 0.0,
        };
        let mut w = World {
            robot: [1.0, 1.0],
            person: p,
        };
        for _ in 0..10 {
            w.step(STOP, &mut rng);
        }
        assert_eq!(w.person, p);
        assert_eq!(w.robot, [1.0, 1.0]);
    }

    #[test]
    fn a_walker_bounces_exactly() {
        // Heading north at 0.5 m/s from y = 4.7: the first physics step that
        // would leave the arena (4.7 + 7 * 0.05 = 5.05) is skipped and the
        // heading flips; the walker then comes back.
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let mut w = World {
            robot: [0.5, 0.5],
            person: Person {
                pos: [2.0, 4.7],
                heading: 2,
                walking: true,
                speed: 0.5,
            },
        };
        let log = w.step(STOP, &mut rng);
        assert!(log.bounced);
        assert_eq!(w.person.heading, 6);
        assert!(w.person.pos[1] <= ARENA);
        // Six steps up (to about 5.0), one skipped, three back down.
        assert!((w.person.pos[1] - (4.7 + 0.05 * 6.0 * 0.996 - 0.05 * 3.0 * 0.996)).abs() < 0.02);
        let after = w.person.pos[1];
        let log = w.step(STOP, &mut rng);
        assert!(!log.bounced);
        assert!(w.person.pos[1] < after - 0.45);
    }

    #[test]
    fn in_path_is_ahead_of_a_walker_only() {
        let walker = Person {
            pos: [2.0, 2.0],
            heading: 0,
            walking: true,
            speed: 0.5,
        };
        assert!(walker.in_path([3.0, 2.2]));
        assert!(!walker.in_path([3.0, 2.5]));
        assert!(!walker.in_path([1.5, 2.0]));
        assert!(!walker.in_path([3.6, 2.0]));
        let stander = Person {
            walking: false,
            speed: 0.0,
            ..walker
        };
        assert!(!stander.in_path([3.0, 2.0]));
    }
}
