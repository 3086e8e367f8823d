//! Inputs the fuzz targets found crashing (in `fixtures/fuzz/`, each named after what it
//! exercises): each now gives a clear refusal or a valid mesh, through every stage the fuzz
//! targets drive.

use hexsculpt::pipeline::{run, Params, Size};

/// What each input must give: `Ok(())` for a valid mesh, or the words its refusal names.
fn expected(name: &str) -> Result<(), &'static str> {
    match name {
        // Far-apart coordinates that welding merges into duplicates of one another: every
        // triangle cancels out, and the input is refused as having no volume.
        "huge_coordinates_weld_into_split_duplicates.stl" => Err("no volume"),
        other => panic!("fixtures/fuzz/{other}: add what it must give to this list"),
    }
}

#[test]
fn every_input_the_fuzzers_found_is_refused_or_meshed_validly() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/fuzz");
    let mut names: Vec<_> = std::fs::read_dir(&dir).unwrap().map(|e| e.unwrap().path()).collect();
    names.sort();
    assert!(!names.is_empty());
    for path in names {
        let name = path.file_name().unwrap().to_string_lossy().to_string();
        let bytes = std::fs::read(&path).unwrap();
        let soup = hexsculpt::io::stl::parse_stl(&bytes).unwrap_or_else(|e| panic!("{name}: not read: {e}"));
        if let Ok(surface) = hexsculpt::surface::build_surface(&soup) {
            surface.validate().unwrap();
            hexsculpt::features::features(&surface, hexsculpt::tolerance::INPUT.feature_angle_deg).validate().unwrap();
        }
        let params = Params { size: Size::Cells(300), validate: true, ..Params::default() };
        match (run(&soup, &params, &|_| {}), expected(&name)) {
            (Ok(out), Ok(())) => {
                out.fitted.mesh.validate().unwrap_or_else(|e| panic!("{name}: {e}"));
                assert!(out.report.valid(), "{name}: {}", out.report.summary());
            }
            (Err(e), Err(words)) => {
                assert!(e.is_input_error(), "{name}: {e}");
                assert!(e.to_string().contains(words), "{name}: {e}");
            }
            (Ok(_), Err(words)) => panic!("{name}: meshed, but should be refused with \"{words}\""),
            (Err(e), Ok(())) => panic!("{name}: refused ({e}), but should mesh"),
        }
    }
}
