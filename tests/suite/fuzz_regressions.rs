//! Inputs the fuzz targets found crashing (in `fixtures/fuzz/`, each named after what it
//! exercises): each now gives a clear refusal or a valid mesh, through every stage the fuzz
//! targets drive.

use hexsculpt::pipeline::{run, Params, Size};

#[test]
fn every_input_the_fuzzers_found_is_refused_or_meshed_validly() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/fuzz");
    let mut names: Vec<_> = std::fs::read_dir(&dir).unwrap().map(|e| e.unwrap().path()).collect();
    names.sort();
    assert!(!names.is_empty());
    for path in names {
        let bytes = std::fs::read(&path).unwrap();
        let Ok(soup) = hexsculpt::io::stl::parse_stl(&bytes) else { continue };
        if let Ok(surface) = hexsculpt::surface::build_surface(&soup) {
            surface.validate().unwrap();
            hexsculpt::features::features(&surface, hexsculpt::tolerance::FEATURE_ANGLE_DEG).validate().unwrap();
        }
        let params = Params { size: Size::Cells(300), validate: true, ..Params::default() };
        match run(&soup, &params, &|_| {}) {
            Ok(out) => out.fitted.mesh.validate().unwrap_or_else(|e| panic!("{}: {e}", path.display())),
            Err(e) => assert!(!e.to_string().is_empty()),
        }
    }
}
