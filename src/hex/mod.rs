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
