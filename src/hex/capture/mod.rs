//! Capturing the CAD model: which corner, curve or patch each boundary node takes before anything
//! moves (assign, over the chains of boundary edges along the curves), and, after smoothing, the
//! boundary slid nearer the surface (follow) and set off it by half its quads' sag (sag).
pub mod assign;
pub mod chains;
pub mod follow;
pub mod sag;
