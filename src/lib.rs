//! hexsculpt: automatic all-hexahedral meshing of STL solids by the sculpting inside-out
//! scheme (Walton, Benzley, Shepherd). See `ARCHITECTURE.md` for the stage graph;
//! [`pipeline::run`] chains the stages.
pub mod cgal;
pub mod features;
pub mod fidelity;
pub mod grid;
pub mod hex;
pub mod inspect;
pub mod io;
pub mod pipeline;
pub mod predicates;
pub mod quality;
pub mod shapes;
pub mod surface;
pub mod tolerance;
