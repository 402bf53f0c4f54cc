//! What only the social-navigation domain has, for the front ends that
//! expose it beyond [`Domain::instance`](crate::Domain::instance) (Python's
//! `irlf.SocialNav`): its settings and generated runs by kind, the
//! simulator's start states and rollouts of a policy, and a ground truth
//! that can be learned on a model the caller already holds and interrupted
//! between iterations. Front ends reach the domain crate only through this
//! module, so that the registry stays the one place that names it.

pub use domains_socialnav::{
    behaviour, build, draw_start_states, ground_truth_of, Built, Error, GroundTruthInput, Settings,
};
