//! [`AnyTransition`]: a transition of any of the crate's storages, for code
//! that receives a model whose storage it does not choose (a domain's
//! instance, a front end), and [`with_transition!`](crate::with_transition),
//! the one way to run generic code on whichever it holds, monomorphised
//! for each storage.

use std::borrow::Cow;

use crate::compact::CompactTransition;
use crate::dynamics::Dynamics;
use crate::error::{MdpError, Result};
use crate::factored::FactoredTransition;
use crate::transition::Transition;

/// A transition in one of the three storages.
#[derive(Clone, Debug, PartialEq)]
pub enum AnyTransition {
    /// CSR with f64 probabilities.
    Csr(Transition),
    /// CSR with f32 probabilities.
    Compact(CompactTransition),
    /// The product of two factors, never materialised.
    Factored(FactoredTransition),
}

/// Evaluates `$body` with `$t` bound to the [`AnyTransition`]'s transition
/// as its concrete type, so that generic code (planner, forward pass) is
/// compiled once per storage and never dispatched per row.
///
/// ```
/// use mdp_core::{with_transition, AnyTransition, Dynamics, TransitionBuilder};
/// let mut b = TransitionBuilder::new(1, 1);
/// b.add(0, 0, 0, 1.0)?;
/// let any = AnyTransition::from(b.build()?);
/// assert_eq!(with_transition!(&any, |t| t.n_states()), 1);
/// # Ok::<(), mdp_core::MdpError>(())
/// ```
#[macro_export]
macro_rules! with_transition {
    ($any:expr, |$t:ident| $body:expr) => {
        match $any {
            $crate::AnyTransition::Csr($t) => $body,
            $crate::AnyTransition::Compact($t) => $body,
            $crate::AnyTransition::Factored($t) => $body,
        }
    };
}

impl AnyTransition {
    /// The storage's name: `"csr"`, `"compact"` or `"factored"`.
    pub fn kind(&self) -> &'static str {
        match self {
            AnyTransition::Csr(_) => "csr",
            AnyTransition::Compact(_) => "compact",
            AnyTransition::Factored(_) => "factored",
        }
    }

    /// Number of states.
    pub fn n_states(&self) -> usize {
        with_transition!(self, |t| t.n_states())
    }

    /// Number of actions.
    pub fn n_actions(&self) -> usize {
        with_transition!(self, |t| t.n_actions())
    }

    /// Stored transition entries: the CSR's, or both factors' together.
    pub fn nnz(&self) -> usize {
        match self {
            AnyTransition::Csr(t) => t.nnz(),
            AnyTransition::Compact(t) => t.nnz(),
            AnyTransition::Factored(t) => t.factor_nnz().iter().sum(),
        }
    }

    /// Entries of the transition as CSR: [`nnz`](Self::nnz) for a CSR or
    /// compact transition; for a factored one, the product's entries it
    /// never stores.
    pub fn nnz_equivalent(&self) -> usize {
        match self {
            AnyTransition::Factored(t) => t.nnz_equivalent(),
            _ => self.nnz(),
        }
    }

    /// The CSR form with f64 probabilities: borrowed if that is the
    /// storage, built for a factored model.
    ///
    /// # Errors
    /// [`MdpError::NoExactCsr`] for a compact (f32) transition, whose
    /// rounded rows are not an exact f64 model; errors of
    /// [`FactoredTransition::to_csr`].
    pub fn to_csr(&self) -> Result<Cow<'_, Transition>> {
        match self {
            AnyTransition::Csr(t) => Ok(Cow::Borrowed(t)),
            AnyTransition::Factored(t) => Ok(Cow::Owned(t.to_csr()?)),
            AnyTransition::Compact(_) => Err(MdpError::NoExactCsr { kind: "compact" }),
        }
    }

    /// The CSR transition, if that is the storage.
    pub fn as_csr(&self) -> Option<&Transition> {
        match self {
            AnyTransition::Csr(t) => Some(t),
            _ => None,
        }
    }

    /// The factored transition, if that is the storage.
    pub fn as_factored(&self) -> Option<&FactoredTransition> {
        match self {
            AnyTransition::Factored(t) => Some(t),
            _ => None,
        }
    }
}

impl From<Transition> for AnyTransition {
    fn from(t: Transition) -> Self {
        AnyTransition::Csr(t)
    }
}

impl From<CompactTransition> for AnyTransition {
    fn from(t: CompactTransition) -> Self {
        AnyTransition::Compact(t)
    }
}

impl From<FactoredTransition> for AnyTransition {
    fn from(t: FactoredTransition) -> Self {
        AnyTransition::Factored(t)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synthetic::{SyntheticFactored, SyntheticMdp};

    #[test]
    fn every_storage_answers_through_one_macro() {
        let mdp = SyntheticMdp::small(40, 3, 2, 1).build().unwrap();
        let csr = AnyTransition::from(mdp.transition().clone());
        let compact =
            AnyTransition::from(CompactTransition::from_transition(mdp.transition()).unwrap());
        for (any, kind) in [(&csr, "csr"), (&compact, "compact")] {
            assert_eq!((any.kind(), any.n_states(), any.n_actions()), (kind, 40, 3));
        }
        assert!(matches!(csr.to_csr().unwrap(), Cow::Borrowed(t) if t == mdp.transition()));
        assert!(matches!(
            compact.to_csr(),
            Err(MdpError::NoExactCsr { kind: "compact" })
        ));
        let (factored, _) = SyntheticFactored::small(7).build().unwrap();
        let any = AnyTransition::from(factored.clone());
        assert_eq!(any.n_states(), factored.n_states());
        assert_eq!(*any.to_csr().unwrap(), factored.to_csr().unwrap());
        assert!(any.as_csr().is_none() && any.as_factored() == Some(&factored));
        // The CSR's entries are the count of the product it stands for.
        let product = any.to_csr().unwrap().nnz();
        assert_eq!(any.nnz_equivalent(), product);
        assert_eq!(any.nnz(), factored.factor_nnz().iter().sum::<usize>());
        assert!(any.nnz() < product);
        for flat in [&csr, &compact] {
            assert_eq!(flat.nnz(), mdp.transition().nnz());
            assert_eq!(flat.nnz_equivalent(), flat.nnz());
        }
    }
}
