//! Property tests: Rust's exact point classification against CGAL's `Side_of_triangle_mesh` on
//! points drawn to hit the degenerate cases (vertices, edges, faces, rows through vertices and
//! along edges, points a hair off a face). Zero disagreements allowed.

use crate::common::*;
use glam::DVec3;
use hexsculpt::cgal::{Side, SurfaceQuery};
use hexsculpt::grid::{classify_point, NodeClass};
use hexsculpt::shapes;
use hexsculpt::surface::{build_surface, Surface};

/// SplitMix64: a fixed-seed generator, so every run draws the same cases.
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    fn unit(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }
}

fn cases(s: &Surface, rng: &mut Rng, random: usize) -> Vec<DVec3> {
    let mut pts = Vec::new();
    let (lo, hi) = (s.bbox.min - s.bbox.extent() * 0.1, s.bbox.max + s.bbox.extent() * 0.1);
    for _ in 0..random {
        pts.push(DVec3::new(rng.unit(), rng.unit(), rng.unit()) * (hi - lo) + lo);
    }
    let eps = s.bbox.diagonal() * 1e-12;
    for t in 0..s.triangles.len() {
        let [a, b, c] = s.triangle(t);
        let n = s.normal(t);
        let centre = (a + b + c) / 3.0;
        pts.extend([a, (a + b) * 0.5, centre, centre + n * eps, centre - n * eps]);
        // Points along rows through a vertex and along an edge's direction.
        pts.push(a + DVec3::X * (s.bbox.extent().x * 0.37));
        pts.push(a - (b - a) * 0.5);
        pts.push(a + (b - a) * 1.5);
    }
    pts
}

fn agree(name: &str, s: &Surface, pts: &[DVec3]) -> usize {
    let q = SurfaceQuery::new(&s.vertices, &s.triangles, true).unwrap();
    let cgal = q.side_of(pts).unwrap();
    let mut bad = Vec::new();
    for (p, c) in pts.iter().zip(cgal) {
        let want = match c {
            Side::Inside => NodeClass::Inside,
            Side::Outside => NodeClass::Outside,
            Side::Boundary => NodeClass::Boundary,
        };
        let got = classify_point(s, *p);
        if got != want {
            bad.push((*p, got, want));
        }
    }
    assert!(bad.is_empty(), "{name}: {} of {} disagree, first {:?}", bad.len(), pts.len(), &bad[..bad.len().min(3)]);
    pts.len()
}

#[test]
fn rust_and_cgal_agree_on_degenerate_and_random_points() {
    let mut rng = Rng(0x5EED);
    let mut total = 0;
    let mut solids: Vec<(String, Surface)> = ["unit_cube.stl", "box_rotated.stl", "cylinder.stl", "featuretype.stl"]
        .iter()
        .map(|n| (n.to_string(), build_surface(&soup(n)).unwrap()))
        .collect();
    let rotated = shapes::transform(
        &shapes::cuboid(-DVec3::ONE, DVec3::ONE),
        shapes::rotation(0.0, 0.0, 0.25 * std::f64::consts::PI),
        DVec3::ZERO,
    );
    solids.push(("cube rotated 45 degrees".into(), build_surface(&soup_of(rotated)).unwrap()));
    solids.push(("coarse torus".into(), build_surface(&soup_of(shapes::torus(2.0, 0.5, 24, 12))).unwrap()));
    for (name, s) in &solids {
        let pts = cases(s, &mut rng, 2000);
        total += agree(name, s, &pts);
    }
    eprintln!("Rust vs CGAL: {total} points, 0 disagreements");
    assert!(total > 30_000);
}
