//! The overlay grid: its frame (placement, orientation, node coordinates) and the
//! classification of its nodes and cells against the solid.
pub mod classify;
pub mod frame;
pub mod orient;

pub use classify::{classify, classify_point, CellClasses, NodeClass};
pub use frame::{GridError, GridFrame};
