//! `cargo run --example rotate_stl IN OUT A B C [SCALE]`: rotate (radians about x, y, z) and
//! scale an STL, for invariance checks by hand.
use glam::DVec3;
use hexsculpt::io::stl::{read_stl, to_binary_stl};
use hexsculpt::shapes;

fn main() {
    let a: Vec<String> = std::env::args().collect();
    let soup = read_stl(a[1].as_ref()).unwrap();
    let r = shapes::rotation(a[3].parse().unwrap(), a[4].parse().unwrap(), a[5].parse().unwrap());
    let s: f64 = a.get(6).map_or(1.0, |x| x.parse().unwrap());
    let t = shapes::transform(&soup.triangles, r * s, DVec3::new(0.1, 0.2, 0.3));
    std::fs::write(&a[2], to_binary_stl(&t)).unwrap();
}
