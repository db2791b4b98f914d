//! Pseudo-arclength continuation in the multiplier of a problem's constraint: paths of
//! prescribed load (force control, $\lambda = -F$) that pass limit points of the load and
//! follow the unstable branch.
//!
//! The equilibria of $f - \lambda c$ on the free unknowns form a curve $g(x, \lambda) =
//! \nabla f - \lambda\nabla c = 0$. From a solved point $(x_k, \lambda_k)$ with unit tangent
//! $t = (\dot x, \dot\lambda)$ ($K\dot x = \dot\lambda\\,a$, $K = \nabla^2 f - \lambda\nabla^2 c$,
//! $a = \nabla c$, oriented along the previous tangent), the predictor is
//! $y_k + \Delta s\\,t$ and Newton's corrector solves
//! $$\begin{bmatrix}K & -a\\\\ \dot x^\top & \dot\lambda\end{bmatrix}
//! \begin{bmatrix}dx\\\\ d\lambda\end{bmatrix} = -\begin{bmatrix}g\\\\ t^\top(y - y_k) - \Delta s\end{bmatrix}$$
//! with two banded LDLᵀ solves ($K$ is indefinite but regular away from the limit point
//! itself; a dense LU of the bordered matrix otherwise). This bordered matrix stays
//! regular at a fold, where $K$ is singular.
//!
//! A path may also hold equality constraints $h_j = h_j^\star$ beside the one it is
//! followed in (the isometric test holds the height while the pressure, the volume's
//! multiplier, is ramped: [`pressure_arclength_held`]): their multipliers $\mu_j$
//! are unknowns of the corrector, whose matrix gains the borders $-\nabla h_j$ and
//! $\nabla h_j^\top$; the arclength stays in $(x, \lambda)$.
//!
//! A step that passes the target load is replaced by the landing on it (the corrector on
//! the hyperplane λ = target from the last level); a landing that does not converge is
//! halved like a step.
//!
//! The active set of the bounds is frozen within a step (the unknowns on a bound stay
//! there) and updated between steps: a step whose result leaves the box is redone with the
//! offending unknowns held on their bound, one whose held unknowns are pulled off their
//! bound is redone with them released. A step that does not converge is halved.
//!
//! The module's jobs, one file each: [`curve`] (an equilibrium curve, its tangent and the
//! bordered Newton corrector), [`stepper`] (the arclength stepper with its step adaptation
//! and active-set updates, and force control by arclength) and [`pressure`] (the pressure
//! controls by arclength, which start at a held axial condition reached by a hidden ramp).

mod curve;
mod pressure;
mod stepper;

pub(crate) use pressure::{pressure_arclength, pressure_arclength_held};
pub use stepper::force_arclength;
