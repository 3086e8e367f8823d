//! The boundary layer of the sculpted mesh: the paper's collapse of chains of collapsible edges,
//! pillowing split along convex CAD curves, and, after the fit, rows along re-entrant curves.
pub mod collapse;
pub mod pillow;
pub mod reentrant;
