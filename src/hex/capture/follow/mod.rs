//! Boundary nodes slid along their patches to bring the boundary closer to the surface where it
//! strays most, after smoothing.
//!
//! Smoothing places the boundary nodes for the hexes' quality: on a curved patch it may leave them
//! spread unevenly (a fillet of two cells' radius was spanned by quads of 12 to 48 degrees of arc;
//! a hole's wall by quads of 23 degrees next to its rims, 15 elsewhere), and the quads across the
//! wide gaps stray farthest from the surface. How far a quad strays is read both ways, as the
//! Hausdorff distance is: the farthest from the surface of its edges' and diagonals' midpoints (a
//! reader may split it along either diagonal), and the farthest from it (split either way, the
//! farther) of the input's vertices and edge midpoints that it is the nearest boundary quad to.
//! Each patch or curve node of a quad that strays more than
//! [`tolerance::Follow::above_rel_diag`](crate::tolerance::Follow::above_rel_diag) of the diagonal,
//! and within [`tolerance::Follow::near_farthest`](crate::tolerance::Follow::near_farthest) of the
//! farthest quad, tries steps along the frame's axes, projected back onto its patch or curve, and
//! takes the one that brings its quads' worst nearest, if by
//! [`tolerance::Follow::move_min_gain`](crate::tolerance::Follow::move_min_gain) of it at least, or
//! else one that keeps that worst as far and evens its quads out (`takes`): on a small hole's wall
//! a line of nodes from rim to rim stands a few degrees off, and no node of it gains alone while
//! the quads above and below it keep the wide span; each may move a step towards the even spread
//! so, and the line follows node by node (half the moves on a part with many small holes were such,
//! for 4 % nearer). Where single nodes stop, the edges of the farthest quads and those quads whole
//! try moving as one, each node by the same step projected onto its patch or curve (`group_move`),
//! and single nodes go on after them: a twisted quad on a wall whose lines of nodes zigzag may come
//! in only if two of its corners move together, each alone taking a hex past the floor or the quad
//! farther ([`tolerance::Follow::group_quads`](crate::tolerance::Follow::group_quads)). A curve
//! node's chords are read through the input's vertices on its curve, which are among the points
//! above. A node whose edge to the node under it (the one interior node all its hexes have) is
//! shorter than [`tolerance::Follow::thin_layer`](crate::tolerance::Follow::thin_layer) of its
//! other edges also tries each step with that node moved as far: moved alone, its outer face tilts
//! the thin hexes between them (a pocket floor next to a rounded tip stood on hexes 0.06 cells
//! thick, and its curve's chord there strayed 0.12 cells from the curve). A move may not take the
//! scaled Jacobian of any hex of the nodes it moves below where it was or
//! [`tolerance::Follow::keep_sj`](crate::tolerance::Follow::keep_sj) (or the mesh's minimum, if
//! higher), whichever is lower, nor by more than
//! [`tolerance::Follow::max_sj_loss`](crate::tolerance::Follow::max_sj_loss), nor make an edge of
//! the node's shorter than
//! [`tolerance::Measure::sliver_edge_rel_h`](crate::tolerance::Measure::sliver_edge_rel_h) of a
//! cell (and than it was: levelling moves made slivers without this), nor fold a boundary quad (see
//! `smooth::Skin`). Corner nodes stay, but for those at the tight turns of a curve
//! (`FeatureModel::turn_corners`): a rounded tip's corner is one vertex of it, the sharpest turn,
//! and the chords to the nodes either side may lie farther from the tip than with the node a little
//! along it (a floor-level tip was 0.112 % of the diagonal off with the node on the vertex and
//! 0.080 % where it slid to). Such a node slides along the curve. Nodes move in colour classes, a
//! class in parallel (a move with the node under it is checked again against the class's moves
//! before it), so the result does not depend on the number of threads. Quads with every corner on
//! one planar patch lie in its plane: their samples are not queried, and of the other quads a
//! candidate queries only the three samples its node moves.
//!
//! The stage runs only where the farthest quad strays at most
//! [`tolerance::Follow::within_rel_diag`](crate::tolerance::Follow::within_rel_diag) of the
//! diagonal, and stops after a sweep that gains less than
//! [`tolerance::Follow::min_gain`](crate::tolerance::Follow::min_gain).
//!
//! Not guaranteed: that the farthest point ends within any bound. A move is judged by the quads of
//! its node only, and the descent stops where the quality floor or a fold holds the nodes.

mod reading;
mod sweeps;

pub use reading::closest_on_triangle;
pub(crate) use reading::{samples, SAMPLES};
pub(crate) use sweeps::keeps_hex;
pub use sweeps::{follow, FollowStats};
