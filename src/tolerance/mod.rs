//! Every tolerance and tuning constant of hexsculpt, with the reason for its value.
//!
//! Lengths are relative to the cell size `h` or to the bounding-box diagonal of the input, and are
//! turned into absolute numbers once, after loading. Sign decisions never use these: they go
//! through the exact predicates in [`crate::predicates`].
//!
//! They are grouped by the stage that reads them, one struct each, with one `const` instance
//! (`tolerance::SMOOTH.focus_below_sj`). Each says why it has its value: round-off, geometry, a bar
//! of the project or another tolerance. Where the value was chosen by measuring the repository's
//! fixtures and has not yet been decided on the corpus (`scripts/corpus`), it ends with "Evidence:
//! fixtures", and `docs/tolerances.md` has the measurements under its name.

mod meshing;
mod placing;
mod shaping;

pub use meshing::*;
pub use placing::*;
pub use shaping::*;
