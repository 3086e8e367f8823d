//! Reading and writing: STL in; VTU and the JSON report out, each written atomically.
pub mod atomic;
pub mod exodus;
pub mod html;
pub mod report;
pub mod solver;
pub mod stl;
pub mod vtu;
