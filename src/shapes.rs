//! Closed, outward-oriented test solids made in code: the generated fixtures, the tests and
//! the benchmark use them (`cargo run --example make_fixtures` writes them to `fixtures/`).
use glam::{DMat3, DVec3};

pub type Tri = [DVec3; 3];

/// An axis-aligned box, 12 triangles.
pub fn cuboid(min: DVec3, max: DVec3) -> Vec<Tri> {
    let c = |i: usize| {
        DVec3::new(
            if i & 1 == 0 { min.x } else { max.x },
            if i & 2 == 0 { min.y } else { max.y },
            if i & 4 == 0 { min.z } else { max.z },
        )
    };
    // Faces as corner bit patterns, counter-clockwise seen from outside.
    let quads = [[0, 2, 3, 1], [4, 5, 7, 6], [0, 1, 5, 4], [2, 6, 7, 3], [0, 4, 6, 2], [1, 3, 7, 5]];
    quads.iter().flat_map(|q| [[c(q[0]), c(q[1]), c(q[2])], [c(q[0]), c(q[2]), c(q[3])]]).collect()
}

/// Rotation by angles `(a, b, c)` radians about x, then y, then z.
pub fn rotation(a: f64, b: f64, c: f64) -> DMat3 {
    DMat3::from_rotation_z(c) * DMat3::from_rotation_y(b) * DMat3::from_rotation_x(a)
}

pub fn transform(tris: &[Tri], m: DMat3, t: DVec3) -> Vec<Tri> {
    tris.iter().map(|tri| tri.map(|p| m * p + t)).collect()
}

/// A sphere: an icosahedron subdivided `levels` times, vertices pushed to the sphere.
pub fn sphere(centre: DVec3, r: f64, levels: usize) -> Vec<Tri> {
    let g = (1.0 + 5f64.sqrt()) / 2.0;
    let v: Vec<DVec3> = [
        (-1.0, g, 0.0),
        (1.0, g, 0.0),
        (-1.0, -g, 0.0),
        (1.0, -g, 0.0),
        (0.0, -1.0, g),
        (0.0, 1.0, g),
        (0.0, -1.0, -g),
        (0.0, 1.0, -g),
        (g, 0.0, -1.0),
        (g, 0.0, 1.0),
        (-g, 0.0, -1.0),
        (-g, 0.0, 1.0),
    ]
    .iter()
    .map(|&(x, y, z)| DVec3::new(x, y, z).normalize())
    .collect();
    let f = [
        [0, 11, 5],
        [0, 5, 1],
        [0, 1, 7],
        [0, 7, 10],
        [0, 10, 11],
        [1, 5, 9],
        [5, 11, 4],
        [11, 10, 2],
        [10, 7, 6],
        [7, 1, 8],
        [3, 9, 4],
        [3, 4, 2],
        [3, 2, 6],
        [3, 6, 8],
        [3, 8, 9],
        [4, 9, 5],
        [2, 4, 11],
        [6, 2, 10],
        [8, 6, 7],
        [9, 8, 1],
    ];
    let mut tris: Vec<Tri> = f.iter().map(|t| t.map(|i| v[i])).collect();
    for _ in 0..levels {
        tris = tris
            .iter()
            .flat_map(|&[a, b, c]| {
                let (ab, bc, ca) = ((a + b).normalize(), (b + c).normalize(), (c + a).normalize());
                [[a, ab, ca], [b, bc, ab], [c, ca, bc], [ab, bc, ca]]
            })
            .collect();
    }
    tris.iter().map(|t| t.map(|p| centre + p * r)).collect()
}

/// A torus around the z axis: major radius `big`, minor radius `small`, `nu` x `nv` quads.
pub fn torus(big: f64, small: f64, nu: usize, nv: usize) -> Vec<Tri> {
    let p = |i: usize, j: usize| {
        let (u, v) =
            (std::f64::consts::TAU * (i % nu) as f64 / nu as f64, std::f64::consts::TAU * (j % nv) as f64 / nv as f64);
        DVec3::new((big + small * v.cos()) * u.cos(), (big + small * v.cos()) * u.sin(), small * v.sin())
    };
    let mut out = Vec::with_capacity(2 * nu * nv);
    for i in 0..nu {
        for j in 0..nv {
            let (a, b, c, d) = (p(i, j), p(i + 1, j), p(i + 1, j + 1), p(i, j + 1));
            out.push([a, b, c]);
            out.push([a, c, d]);
        }
    }
    out
}

/// A closed cylinder along z: radius `r`, from z = 0 to `height`, `n` sides.
pub fn cylinder(r: f64, height: f64, n: usize) -> Vec<Tri> {
    let p = |i: usize, z: f64| {
        let a = std::f64::consts::TAU * (i % n) as f64 / n as f64;
        DVec3::new(r * a.cos(), r * a.sin(), z)
    };
    let (bot, top) = (DVec3::ZERO, DVec3::new(0.0, 0.0, height));
    let mut out = Vec::with_capacity(4 * n);
    for i in 0..n {
        out.push([p(i, 0.0), p(i + 1, 0.0), p(i + 1, height)]);
        out.push([p(i, 0.0), p(i + 1, height), p(i, height)]);
        out.push([bot, p(i + 1, 0.0), p(i, 0.0)]);
        out.push([top, p(i, height), p(i + 1, height)]);
    }
    out
}

/// Signed volume of a closed triangle set (positive when outward).
pub fn volume(tris: &[Tri]) -> f64 {
    tris.iter().map(|[a, b, c]| a.dot(b.cross(*c)) / 6.0).sum()
}

/// A prism: the simple polygon `poly` (counter-clockwise, in the xy plane) extruded from z = 0 to
/// `height`. Caps are triangulated by ear clipping.
pub fn extrude(poly: &[(f64, f64)], height: f64) -> Vec<Tri> {
    let n = poly.len();
    let p = |i: usize, z: f64| DVec3::new(poly[i % n].0, poly[i % n].1, z);
    let mut out = Vec::new();
    for i in 0..n {
        out.push([p(i, 0.0), p(i + 1, 0.0), p(i + 1, height)]);
        out.push([p(i, 0.0), p(i + 1, height), p(i, height)]);
    }
    for [a, b, c] in ear_clip(poly) {
        out.push([p(a, height), p(b, height), p(c, height)]);
        out.push([p(a, 0.0), p(c, 0.0), p(b, 0.0)]);
    }
    out
}

/// Triangles (as index triples, counter-clockwise) of a simple counter-clockwise polygon.
fn ear_clip(poly: &[(f64, f64)]) -> Vec<[usize; 3]> {
    let cross = |o: (f64, f64), a: (f64, f64), b: (f64, f64)| (a.0 - o.0) * (b.1 - o.1) - (a.1 - o.1) * (b.0 - o.0);
    let mut idx: Vec<usize> = (0..poly.len()).collect();
    let mut out = Vec::new();
    while idx.len() > 3 {
        let m = idx.len();
        let ear = (0..m).find(|&i| {
            let (a, b, c) = (idx[(i + m - 1) % m], idx[i], idx[(i + 1) % m]);
            if cross(poly[a], poly[b], poly[c]) <= 0.0 {
                return false;
            }
            idx.iter().all(|&q| {
                q == a
                    || q == b
                    || q == c
                    || !(cross(poly[a], poly[b], poly[q]) >= 0.0
                        && cross(poly[b], poly[c], poly[q]) >= 0.0
                        && cross(poly[c], poly[a], poly[q]) >= 0.0)
            })
        });
        let i = ear.expect("polygon is simple and counter-clockwise");
        out.push([idx[(i + m - 1) % m], idx[i], idx[(i + 1) % m]]);
        idx.remove(i);
    }
    out.push([idx[0], idx[1], idx[2]]);
    out
}

/// An L-shaped block: a 3 x 2 profile with a 1.8 x 1.1 notch, 1.3 deep.
pub fn l_block() -> Vec<Tri> {
    extrude(&[(0.0, 0.0), (3.0, 0.0), (3.0, 0.9), (1.2, 0.9), (1.2, 2.0), (0.0, 2.0)], 1.3)
}

/// A block with three steps on top (x from 0 to 3, heights 1.5, 1.0, 0.6), 1.7 wide.
pub fn stepped_block() -> Vec<Tri> {
    let profile = [(0.0, 0.0), (3.0, 0.0), (3.0, 0.6), (2.1, 0.6), (2.1, 1.0), (1.05, 1.0), (1.05, 1.5), (0.0, 1.5)];
    // Extrude in y: build in (x, z) and swap axes so the profile stands upright.
    extrude(&profile, 1.7)
        .into_iter()
        .map(|t| t.map(|p| DVec3::new(p.x, p.z, p.y)))
        .map(|[a, b, c]| [a, c, b])
        .collect()
}

/// A square plate `[-a, a]^2 x [0, t]` whose top face has a circular opening of radius `r` (`n`
/// points, `n` a multiple of 8 so that the square's corners are among the ring's outer points).
/// With `boss = Some(height)` a cylinder stands on the opening (the sculpting paper's Figure 11);
/// with `None` the opening is a hole through the plate.
pub fn plate_with_circle(a: f64, t: f64, r: f64, n: usize, boss: Option<f64>) -> Vec<Tri> {
    assert!(n % 8 == 0 && r < a);
    let ang = |i: usize| std::f64::consts::TAU * (i % n) as f64 / n as f64;
    let circle = |i: usize, z: f64| DVec3::new(r * ang(i).cos(), r * ang(i).sin(), z);
    let square = |i: usize, z: f64| {
        let (c, s) = (ang(i).cos(), ang(i).sin());
        let m = c.abs().max(s.abs());
        DVec3::new(a * c / m, a * s / m, z)
    };
    let mut out = Vec::new();
    for i in 0..n {
        // Top ring (outward up) and the plate's side wall.
        out.push([circle(i, t), square(i, t), square(i + 1, t)]);
        out.push([circle(i, t), square(i + 1, t), circle(i + 1, t)]);
        out.push([square(i, 0.0), square(i + 1, 0.0), square(i + 1, t)]);
        out.push([square(i, 0.0), square(i + 1, t), square(i, t)]);
        match boss {
            Some(hgt) => {
                // Bottom: ring and centre fan (outward down); the boss's wall and top.
                out.push([circle(i, 0.0), square(i + 1, 0.0), square(i, 0.0)]);
                out.push([circle(i, 0.0), circle(i + 1, 0.0), square(i + 1, 0.0)]);
                out.push([DVec3::ZERO, circle(i + 1, 0.0), circle(i, 0.0)]);
                out.push([circle(i, t), circle(i + 1, t), circle(i + 1, t + hgt)]);
                out.push([circle(i, t), circle(i + 1, t + hgt), circle(i, t + hgt)]);
                out.push([DVec3::new(0.0, 0.0, t + hgt), circle(i, t + hgt), circle(i + 1, t + hgt)]);
            }
            None => {
                out.push([circle(i, 0.0), square(i + 1, 0.0), square(i, 0.0)]);
                out.push([circle(i, 0.0), circle(i + 1, 0.0), square(i + 1, 0.0)]);
                // The hole's wall faces the axis.
                out.push([circle(i, 0.0), circle(i + 1, t), circle(i + 1, 0.0)]);
                out.push([circle(i, 0.0), circle(i, t), circle(i + 1, t)]);
            }
        }
    }
    out
}

/// A spur gear: `teeth` trapezoidal teeth between radii `root` and `tip` around a bore of radius
/// `bore`, `height` thick (axis z). Each tooth pitch has five profile points (root, root, tip,
/// tip, root at 0, 0.15, 0.3, 0.55 and 0.7 of the pitch); the faces are rings of quads between
/// the profile and the bore, two triangles each.
pub fn gear(teeth: usize, root: f64, tip: f64, bore: f64, height: f64) -> Vec<Tri> {
    let pitch = std::f64::consts::TAU / teeth as f64;
    let profile: Vec<(f64, f64)> = (0..teeth)
        .flat_map(|i| {
            [(0.0, root), (0.15, root), (0.3, tip), (0.55, tip), (0.7, root)].map(|(f, r)| ((i as f64 + f) * pitch, r))
        })
        .collect();
    let m = profile.len();
    let outer = |i: usize, z: f64| {
        let (a, r) = profile[i % m];
        DVec3::new(r * a.cos(), r * a.sin(), z)
    };
    let inner = |i: usize, z: f64| {
        let a = profile[i % m].0;
        DVec3::new(bore * a.cos(), bore * a.sin(), z)
    };
    let mut out = Vec::with_capacity(8 * m);
    for i in 0..m {
        let (j, h) = (i + 1, height);
        out.push([inner(i, h), outer(i, h), outer(j, h)]);
        out.push([inner(i, h), outer(j, h), inner(j, h)]);
        out.push([inner(i, 0.0), outer(j, 0.0), outer(i, 0.0)]);
        out.push([inner(i, 0.0), inner(j, 0.0), outer(j, 0.0)]);
        out.push([outer(i, 0.0), outer(j, 0.0), outer(j, h)]);
        out.push([outer(i, 0.0), outer(j, h), outer(i, h)]);
        out.push([inner(i, 0.0), inner(j, h), inner(j, 0.0)]);
        out.push([inner(i, 0.0), inner(i, h), inner(j, h)]);
    }
    out
}
