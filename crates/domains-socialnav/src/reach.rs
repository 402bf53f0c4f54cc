//! The part of the navigation model the experiment can reach, on which the
//! ground truth and the learners plan.
//!
//! Of the 16 person modes at a cell, a start gives only some (walkers enter
//! at the south or north edge heading into the arena, standers stand in the
//! middle), and the person's counted dynamics from those keep to a part of
//! the 3,600 person states: on the 15 x 15 grid about 1,400 of them. A state
//! whose person part no start can reach is never read by a plan or a
//! forward pass from a start ([`mdp_core::PassiveRestriction`]), so the
//! learners plan on the restricted model: the same values and policy at
//! every state a start can reach, at about 40 % of the work and memory. The
//! model itself keeps all 810,000 states (its size, its CSR count and the
//! benchmark are about the full product).

use mdp_core::{Dataset, FactoredTransition, Features, PassiveRestriction, Trajectory};

use crate::grid::{Grid, MODES};
use crate::sim::{StartRegion, START_REGIONS};
use crate::Error;

/// Every person state a start of [`crate::sim::draw_start`] can have: the
/// cells that meet each [`START_REGIONS`] box, with the region's modes.
/// (A cell that only touches a box's open end is included too; a seed too
/// many only keeps a few states more.)
pub fn start_person_states(grid: &Grid) -> Vec<u32> {
    let mut out = Vec::new();
    for StartRegion {
        walking,
        x,
        y,
        headings,
    } in &START_REGIONS
    {
        for cx in grid.cell(x.start)..=grid.cell(x.end) {
            for cy in grid.cell(y.start)..=grid.cell(y.end) {
                for &h in headings.iter() {
                    let mode = h + if *walking { 0 } else { 8 };
                    out.push(((cx * grid.n + cy) * MODES + mode) as u32);
                }
            }
        }
    }
    out.sort_unstable();
    out.dedup();
    out
}

/// The navigation model restricted to the person states reachable from the
/// starts and from the data, with its features.
#[derive(Clone, Debug)]
pub struct Reachable {
    restriction: PassiveRestriction,
    features: Features,
}

impl Reachable {
    /// The restriction of `transition` and `features` (the full model on
    /// `grid`) to the person states reachable from any start and from every
    /// person state of `data`.
    ///
    /// # Errors
    /// A model of the wrong size for `grid`; a data state out of range.
    pub fn new(
        grid: &Grid,
        transition: &FactoredTransition,
        features: &Features,
        data: &[&Dataset],
    ) -> Result<Self, Error> {
        let n_p = grid.n_person();
        if transition.factor_states() != [grid.n_robot(), n_p] {
            return Err(Error::Mismatch(format!(
                "the transition's factors have {:?} states; the grid has [{}, {}]",
                transition.factor_states(),
                grid.n_robot(),
                n_p
            )));
        }
        let mut seeds = start_person_states(grid);
        for d in data {
            for t in d.trajectories() {
                seeds.extend(t.states.iter().map(|&s| s % n_p as u32));
            }
        }
        seeds.sort_unstable();
        seeds.dedup();
        let restriction = PassiveRestriction::new(transition, &seeds)?;
        let features =
            features.select_states(&restriction.full_states(), transition.n_actions())?;
        Ok(Reachable {
            restriction,
            features,
        })
    }

    /// The restricted transition.
    pub fn transition(&self) -> &FactoredTransition {
        self.restriction.transition()
    }

    /// The features of the restricted states.
    pub fn features(&self) -> &Features {
        &self.features
    }

    /// The maps between the restricted and the full numbering.
    pub fn restriction(&self) -> &PassiveRestriction {
        &self.restriction
    }

    /// `data` in the restricted numbering.
    ///
    /// # Errors
    /// [`mdp_core::MdpError::NotInRestriction`] for a state the restriction
    /// does not keep.
    pub fn dataset(&self, data: &Dataset) -> Result<Dataset, Error> {
        let trajs = data
            .trajectories()
            .iter()
            .enumerate()
            .map(|(i, t)| {
                let states = self
                    .restriction
                    .map_states(&t.states, &format!("trajectory {i}"))?;
                Ok(Trajectory::new(states, t.actions.clone()))
            })
            .collect::<Result<Vec<_>, Error>>()?;
        Ok(Dataset::new(
            trajs,
            self.transition().n_states(),
            self.transition().n_actions(),
        )?)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::behaviour::draw_start_states;
    use rand::SeedableRng;

    #[test]
    fn every_drawn_start_has_a_seeded_person_state() {
        for n in [9, 15] {
            let grid = Grid { n };
            let seeds = start_person_states(&grid);
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
            for s in draw_start_states(&grid, 20_000, &mut rng) {
                let p = s as usize % grid.n_person();
                assert!(
                    seeds.binary_search(&(p as u32)).is_ok(),
                    "grid {n}: person state {p}"
                );
            }
            // Not every mode: walkers never start heading east or west.
            assert!(
                seeds.len() < grid.n_person() / 2,
                "grid {n}: {} seeds",
                seeds.len()
            );
        }
    }
}
