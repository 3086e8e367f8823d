//! Regenerates the generated fixtures in `fixtures/`: `cargo run --example make_fixtures`.
use glam::DVec3;
use hexsculpt::io::stl::{to_ascii_stl, to_binary_stl};
use hexsculpt::shapes;

fn main() -> std::io::Result<()> {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures");
    let write = |name: &str, bytes: &[u8]| std::fs::write(dir.join(name), bytes);
    write("unit_cube.stl", to_ascii_stl(&shapes::cuboid(DVec3::ZERO, DVec3::ONE)).as_bytes())?;
    let bx = shapes::cuboid(DVec3::ZERO, DVec3::new(3.0, 2.0, 1.0));
    write(
        "box_rotated.stl",
        &to_binary_stl(&shapes::transform(&bx, shapes::rotation(0.3, 0.5, 0.7), DVec3::new(1.0, -2.0, 0.5))),
    )?;
    write("sphere.stl", &to_binary_stl(&shapes::sphere(DVec3::ZERO, 1.0, 4)))?;
    write("torus.stl", &to_binary_stl(&shapes::torus(2.0, 0.7, 96, 48)))?;
    let r = shapes::rotation(0.2, -0.4, 1.1);
    write(
        "l_block_rotated.stl",
        &to_binary_stl(&shapes::transform(&shapes::l_block(), r, DVec3::new(0.3, 0.1, -2.0))),
    )?;
    write("stepped_block_rotated.stl", &to_binary_stl(&shapes::transform(&shapes::stepped_block(), r, DVec3::ZERO)))?;
    write("thin_ring.stl", &to_binary_stl(&shapes::torus(3.0, 0.35, 128, 24)))?;
    Ok(())
}
