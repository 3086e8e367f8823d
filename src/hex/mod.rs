//! Hex meshes and the stages that make and shape them.
pub mod assign;
pub mod collapse;
pub mod fit;
pub mod mesh;
pub mod pillow;
pub mod project;
pub mod sculpt;
pub mod smooth;
pub mod untangle;

pub use mesh::{meet_properly, HexMesh, MeshDefect, CELL_CORNERS, HEX_EDGES, HEX_FACES};

/// The frame's axes, both ways: the directions node-by-node searches step along (surface nodes'
/// steps are projected back by role after).
pub const AXIS_DIRECTIONS: [glam::DVec3; 6] =
    [glam::DVec3::X, glam::DVec3::NEG_X, glam::DVec3::Y, glam::DVec3::NEG_Y, glam::DVec3::Z, glam::DVec3::NEG_Z];
