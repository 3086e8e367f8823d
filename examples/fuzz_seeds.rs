//! `cargo run --example fuzz_seeds DIR`: write the seed inputs of the fuzz targets to DIR: small
//! solids and the structured mutations that readers and repairs meet in practice (flipped, NaN,
//! infinite, huge and tiny, duplicate and degenerate triangles, counts that lie, truncation).
use glam::DVec3;
use hexsculpt::io::stl::to_binary_stl;
use hexsculpt::shapes;
use std::path::Path;

fn ascii(tris: &[shapes::Tri]) -> Vec<u8> {
    let mut s = String::from("solid seed\n");
    for t in tris {
        s += "facet normal 0 0 0\n outer loop\n";
        for p in t {
            s += &format!("  vertex {} {} {}\n", p.x, p.y, p.z);
        }
        s += " endloop\nendfacet\n";
    }
    s += "endsolid seed\n";
    s.into_bytes()
}

fn main() {
    let dir = std::env::args().nth(1).expect("usage: fuzz_seeds DIR");
    let dir = Path::new(&dir);
    std::fs::create_dir_all(dir).unwrap();
    let cube = shapes::cuboid(DVec3::ZERO, DVec3::ONE);
    let mut seeds: Vec<(&str, Vec<u8>)> = vec![
        ("cube.stl", to_binary_stl(&cube)),
        ("cube_ascii.stl", ascii(&cube)),
        ("sphere.stl", to_binary_stl(&shapes::sphere(DVec3::ZERO, 1.0, 1))),
        ("l_block.stl", to_binary_stl(&shapes::l_block())),
        ("boss.stl", to_binary_stl(&shapes::plate_with_circle(2.0, 0.6, 0.7, 16, Some(1.0)))),
        ("empty.stl", Vec::new()),
        ("header_only.stl", vec![0u8; 84]),
    ];
    let mut flipped = cube.clone();
    flipped[3] = [flipped[3][0], flipped[3][2], flipped[3][1]];
    seeds.push(("flipped.stl", to_binary_stl(&flipped)));
    let mut nan = cube.clone();
    nan[5][1].y = f64::NAN;
    seeds.push(("nan.stl", to_binary_stl(&nan)));
    let mut inf = cube.clone();
    inf[2][0].z = f64::INFINITY;
    seeds.push(("inf.stl", to_binary_stl(&inf)));
    seeds.push(("huge.stl", to_binary_stl(&shapes::transform(&cube, glam::DMat3::IDENTITY * 1e30, DVec3::ZERO))));
    seeds.push(("tiny.stl", to_binary_stl(&shapes::transform(&cube, glam::DMat3::IDENTITY * 1e-30, DVec3::ZERO))));
    let mut dup = cube.clone();
    dup.push(cube[0]);
    seeds.push(("duplicate.stl", to_binary_stl(&dup)));
    let mut degenerate = cube.clone();
    degenerate.push([DVec3::ZERO, DVec3::ZERO, DVec3::X]);
    seeds.push(("degenerate.stl", to_binary_stl(&degenerate)));
    seeds.push(("open.stl", to_binary_stl(&cube[1..])));
    let mut touching = cube.clone();
    touching.extend(shapes::cuboid(DVec3::X, DVec3::new(2.0, 1.0, 1.0)));
    seeds.push(("touching.stl", to_binary_stl(&touching)));
    let mut lying = to_binary_stl(&cube);
    lying[80..84].copy_from_slice(&100u32.to_le_bytes());
    seeds.push(("count_too_high.stl", lying.clone()));
    lying[80..84].copy_from_slice(&3u32.to_le_bytes());
    seeds.push(("count_too_low.stl", lying));
    let full = to_binary_stl(&cube);
    seeds.push(("truncated.stl", full[..full.len() - 17].to_vec()));
    let mut a = ascii(&cube);
    a.truncate(a.len() / 2);
    seeds.push(("ascii_truncated.stl", a));
    seeds.push(("ascii_garbage.stl", b"solid x\nfacet normal 0 0 0\n outer loop\n  vertex 1 2\n".to_vec()));
    for (name, bytes) in seeds {
        std::fs::write(dir.join(name), bytes).unwrap();
    }
}
