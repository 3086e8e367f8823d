//! The whole pipeline at a coarse size on any parsed soup: a refusal or a conformal mesh whose
//! report agrees with it, never a panic. Inputs of odd length are meshed without the rows along
//! re-entrant curves (`--reentrant-rows off`).
#![no_main]
use hexsculpt::pipeline::{run, Params, Size};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(soup) = hexsculpt::io::stl::parse_stl(data) else { return };
    if soup.triangles.len() > 500 {
        return;
    }
    let params =
        Params { size: Size::Cells(300), validate: true, reentrant_rows: data.len() % 2 == 0, ..Params::default() };
    if let Ok(out) = run(&soup, &params, &|_| {}) {
        out.fitted.mesh.validate().expect("the mesh is conformal");
        assert_eq!(out.report.quality.hexes, out.fitted.mesh.hexes.len());
    }
});
