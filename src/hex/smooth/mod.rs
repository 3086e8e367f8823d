//! Smoothing and quality optimisation with the boundary held on the surface.
//!
//! 1. Laplacian sweeps of the free (interior) nodes within a band of the boundary; the grid's
//!    interior is already perfect and is left alone. The first sweeps are plain (Jacobi), to
//!    untangle what tucking the layer under the pillow folded; the later ones keep a move only if
//!    the worst hex around the node does not get worse.
//! 2. Tangential sweeps of the surface nodes: each goes towards the mean of its surface neighbours
//!    and is projected back onto the surface (one batched CGAL query a sweep); a move is kept only
//!    if the worst incident hex does not get worse (a node sitting on top of another one of its
//!    hexes always moves).
//! 3. Optimisation of the nodes of poor hexes: a pattern search (axis directions and the Laplacian
//!    direction for free nodes, tangent directions projected onto the surface for surface nodes,
//!    shrinking steps) that maximises the smallest scaled Jacobian of the node's hexes and, at an
//!    equal minimum, lowers a sum that weighs the hexes' shortfall below a target heavily, so that
//!    a node whose worst hex cannot rise still moves to make room for its neighbours' poor ones (a
//!    max-min alone stalls on plateaus of equal poor hexes); it never accepts a move that makes the
//!    minimum worse, so it untangles inverted hexes when it can and never tangles valid ones. A
//!    node that moved in the last pass first tries that move again, as far and two and four times
//!    as far (a pattern move, after Hooke and Jeeves); a node none of whose hexes changed since it
//!    was last tried is skipped, since it would refuse the same candidates again. The passes over
//!    the hexes below 0.6 are followed by passes over those still below 0.3 only.
//!
//! Before 3, untangling passes take the nodes of inverted or flat hexes (scaled Jacobian at most
//! [`tolerance::Measure::flat_sj`](crate::tolerance::Measure::flat_sj)) and of the hexes around
//! them to the exact maximum of their smallest corner Jacobian. Where that is not enough, validity
//! comes before fidelity, a step at a time and only at those hexes, each step followed by more
//! untangling passes: a curve node at a straight or reflex turn of its chain leaves the curve for
//! the patch beyond (see [`release_reflex_turns`]); the curve and patch nodes of hexes still
//! inverted may go anywhere on the surface; the surface nodes of hexes inverted even then leave the
//! surface. Each node let go of is tethered to where it was (curve nodes on the surface within the
//! curve capture tolerance), so the cost in Hausdorff distance and curve capture is bounded.
//!
//! In 3, outside the untangling passes, a curve node's move may not take the midpoints of its
//! chords (the mesh edges to its neighbours on its curve) farther from the curve than
//! [`tolerance::Smooth::chord_keep_rel_h`](crate::tolerance::Smooth::chord_keep_rel_h), unless they
//! were already: the max-min alone spaces curve nodes unevenly and the long chords of small arcs
//! leave the curve.
//!
//! In 2 and 3 no surface node may fold a boundary quad: bring a corner of its quads below a sine of
//! [`tolerance::Smooth::skin_floor_sine`](crate::tolerance::Smooth::skin_floor_sine) about the
//! surface normal, unless it was lower already and rises (see [`Skin`]).
//!
//! Sweeps 2 and 3 move nodes in colour classes: no two nodes of one class share a hex, so a class
//! moves in parallel and the result is what a sequential sweep in class order would give, on any
//! number of threads.
//!
//! Not guaranteed: that every hex ends with a positive scaled Jacobian (the quality stage counts
//! what is left and the run reports where), nor any particular minimum.

mod passes;
pub mod regularise;
pub mod resmooth;
mod star;
mod steps;
mod topology;
pub mod untangle;

pub use steps::{smooth, smooth_in, smooth_only, SmoothStats};
pub use topology::SweepOrder;
pub(crate) use topology::{colour_classes, shortest_edge, shortest_edge_but, sweep_classes, Skin, Topology};
