//! The integration tests, one module per subject, in one test binary: linked once (each binary
//! links the CGAL bridge), run by one harness that spreads every test over the cores, and able to
//! share a mesh that several subjects read (see `common::default_mesh`). The one test that runs
//! the interrupt handler has a binary of its own (`tests/atomic.rs`): after it nothing more is
//! written in its process.
mod common;

mod boundary_untangle;
mod bridge;
mod capture;
mod cli;
mod collapse;
mod corpus;
mod formats;
mod frame;
mod fuzz_regressions;
mod pipeline;
mod predicates;
mod properties;
mod quality_floors;
mod robustness;
mod solver;
mod surface;
mod untangle;
