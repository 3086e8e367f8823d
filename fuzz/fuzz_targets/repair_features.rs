//! Repair and feature extraction on any parsed soup: a refusal or a valid surface and feature
//! graph, never a panic.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(soup) = hexsculpt::io::stl::parse_stl(data) else { return };
    if soup.triangles.len() > 2000 {
        return;
    }
    if let Ok(surface) = hexsculpt::surface::build_surface(&soup) {
        surface.validate().expect("a built surface is valid");
        let f = hexsculpt::features::features(&surface, hexsculpt::tolerance::INPUT.feature_angle_deg);
        f.validate().expect("a feature graph is valid");
    }
});
