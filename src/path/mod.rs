//! Load paths and what is computed along them: [`continuation`] (sequences of equilibria),
//! [`sensitivity`] (exact tangent stiffness and energy curvatures), [`locking`] (the force
//! of a fully locked state), [`reach`] (the reachable height range) and [`snap`]
//! (snap-through detection under force control).

pub mod continuation;
pub mod locking;
pub mod reach;
pub mod sensitivity;
pub mod snap;
pub mod stability;
pub mod arclength;
