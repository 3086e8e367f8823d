//! `cargo run --example shape_stl NAME OUT`: write one of the test shapes as STL (plate, needle, boss, hole, gear).
use glam::DVec3;
use hexsculpt::io::stl::to_binary_stl;
use hexsculpt::shapes;

fn main() {
    let a: Vec<String> = std::env::args().collect();
    let t = match a[1].as_str() {
        "plate" => shapes::cuboid(DVec3::ZERO, DVec3::new(1.0, 1.0, 0.01)),
        "needle" => shapes::transform(&shapes::cylinder(0.005, 10.0, 12), shapes::rotation(0.3, 0.2, 0.1), DVec3::ZERO),
        "boss" => shapes::plate_with_circle(2.0, 0.6, 0.7, 48, Some(1.0)),
        "hole" => shapes::plate_with_circle(2.0, 0.8, 0.7, 48, None),
        "gear" => shapes::gear(24, 44.0, 50.0, 12.0, 15.0),
        _ => panic!("unknown shape"),
    };
    std::fs::write(&a[2], to_binary_stl(&t)).unwrap();
}
