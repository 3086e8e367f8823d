//! BASELINE boundary fit, to be replaced by feature-aware node movement: boundary nodes go to
//! their closest point on the surface (CGAL, one batched query), and with a pillow layer the
//! nodes under it are placed half a cell below the surface along the direction they came from.
//!
//! What this does not do: it knows nothing of sharp edges and corners (a node goes to the
//! closest point whatever CAD entity that is on), and it does not choose between ambiguous
//! moves. Sharp parts therefore come out with rounded edges and may have inverted hexes there.
use crate::cgal::{CgalError, SurfaceQuery};
use crate::features::FeatureModel;
use crate::grid::{CellClasses, NodeClass};
use crate::hex::boundary::pillow::{Anchor, Pillowed};
use crate::hex::project::{CornerPoints, Projector, Role};
use crate::hex::{colour_classes, HexMesh, AXIS_DIRECTIONS};
use crate::surface::Surface;
use crate::tolerance;
use glam::{DMat3, DVec3};
use rayon::prelude::*;

/// A mesh whose boundary nodes lie on the surface.
#[derive(Debug, Clone)]
pub struct Fitted {
    pub mesh: HexMesh,
    /// Where each node may move (free, on a patch, a curve or a corner).
    pub roles: Vec<Role>,
    /// For each node: the surface triangle it lies on, or `u32::MAX` for a free (interior) node.
    pub on_triangle: Vec<u32>,
    /// Cell size the mesh was made with.
    pub h: f64,
    /// Surface nodes that belong on a curve (the pair of its patches) but stay free on the
    /// surface until smoothing ends, then go onto it where their hexes allow.
    pub later_on_curve: Vec<(u32, [u32; 2])>,
}

impl Fitted {
    pub fn is_surface(&self, n: usize) -> bool {
        !self.roles[n].is_free()
    }
}

fn boundary_nodes(mesh: &HexMesh) -> Vec<u32> {
    let mut b: Vec<u32> = mesh.boundary_quads().into_iter().flatten().collect();
    b.sort_unstable();
    b.dedup();
    b
}

/// Does the sculpted boundary already lie on the surface? True when every boundary node is
/// exactly on it (grid class `Boundary`) and so is the centre of every boundary quad: then every
/// boundary quad lies on a planar face that the grid planes pass through (a box, an L or a
/// stepped block in an aligned grid), and the sculpted mesh is the final one.
pub fn boundary_captured(
    mesh: &HexMesh,
    quads: &[[u32; 4]],
    grid_node: &[u32],
    classes: &CellClasses,
    surface: &SurfaceQuery,
    h: f64,
) -> Result<bool, CgalError> {
    if quads.iter().flatten().any(|&n| classes.nodes[grid_node[n as usize] as usize] != NodeClass::Boundary) {
        return Ok(false);
    }
    let centres: Vec<DVec3> =
        quads.iter().map(|q| q.iter().map(|&n| mesh.nodes[n as usize]).sum::<DVec3>() * 0.25).collect();
    let tol = tolerance::FIT.on_surface_rel_h * h;
    Ok(surface.closest_points(&centres)?.iter().zip(&centres).all(|((p, _), c)| (*p - *c).length() <= tol))
}

/// Project the boundary nodes of `mesh` onto the surface (no pillow layer).
pub fn fit_direct(mesh: HexMesh, surface: &SurfaceQuery, h: f64) -> Result<Fitted, CgalError> {
    let mut mesh = mesh;
    let b = boundary_nodes(&mesh);
    let pts: Vec<DVec3> = b.iter().map(|&n| mesh.nodes[n as usize]).collect();
    let mut on_triangle = vec![u32::MAX; mesh.nodes.len()];
    let mut roles = vec![Role::Free; mesh.nodes.len()];
    for (&n, (p, t)) in b.iter().zip(surface.closest_points(&pts)?) {
        mesh.nodes[n as usize] = p;
        on_triangle[n as usize] = t;
        roles[n as usize] = Role::Surface;
    }
    Ok(Fitted { mesh, roles, on_triangle, h, later_on_curve: Vec::new() })
}

/// The CAD patch of each boundary quad of `mesh` (in `boundary_quads` order): the patch of the
/// triangle closest to the quad's centre.
pub fn assign_quad_patches(
    mesh: &HexMesh,
    quads: &[[u32; 4]],
    query: &SurfaceQuery,
    features: &FeatureModel,
) -> Result<Vec<u32>, CgalError> {
    let centres: Vec<DVec3> =
        quads.iter().map(|q| q.iter().map(|&n| mesh.nodes[n as usize]).sum::<DVec3>() * 0.25).collect();
    Ok(query.closest_points(&centres)?.into_iter().map(|(_, t)| features.triangle_patch[t as usize]).collect())
}

/// Relax the boundary quad mesh on the surface before anything is placed under it: Jacobi sweeps
/// that move every boundary node to the mean of its boundary neighbours and project it back by its
/// role (a curve node averages its neighbours on the same curve only; corners stay). Projection to
/// the closest point piles the nodes of quads that lie across a curve from their patch onto the
/// curve; the sweeps spread them out over their patch and even out the spacing of chain nodes
/// along their curve.
fn relax_boundary(
    mesh: &mut HexMesh,
    roles: &[Role],
    on_triangle: &mut [u32],
    quads: &[[u32; 4]],
    projector: &Projector,
) -> Result<(), CgalError> {
    let mut nbrs: Vec<(u32, u32)> = Vec::with_capacity(quads.len() * 8);
    for q in quads {
        for i in 0..4 {
            let (a, b) = (q[i], q[(i + 1) % 4]);
            nbrs.push((a, b));
            nbrs.push((b, a));
        }
    }
    nbrs.sort_unstable();
    nbrs.dedup();
    for _ in 0..tolerance::FIT.relax_sweeps {
        let mut items: Vec<(Role, DVec3)> = Vec::new();
        let mut who: Vec<u32> = Vec::new();
        for run in nbrs.chunk_by(|a, b| a.0 == b.0) {
            let n = run[0].0;
            // A node free on the whole surface sits where the staircase meets a curve it does not
            // capture: averaging would round the CAD edge off, so it stays at its closest point.
            if matches!(roles[n as usize], Role::Corner(_) | Role::Free | Role::Surface) {
                continue;
            }
            let (sum, k) = run
                .iter()
                .filter(|&&(_, m)| roles[n as usize].follows(&roles[m as usize]))
                .fold((DVec3::ZERO, 0usize), |(s, k), &(_, m)| (s + mesh.nodes[m as usize], k + 1));
            if k > 0 {
                who.push(n);
                items.push((roles[n as usize], sum / k as f64));
            }
        }
        for (&n, (p, t)) in who.iter().zip(projector.project(&items)?) {
            mesh.nodes[n as usize] = p;
            on_triangle[n as usize] = t;
        }
    }
    Ok(())
}

/// Sine of the angle of quad corner `c` between its edges to `a` (next) and `b` (previous), about
/// the outward normal `n`: 1 for a right angle, negative where the quad folds over.
pub fn corner_sine(c: DVec3, a: DVec3, b: DVec3, n: DVec3) -> f64 {
    let (u, v) = (a - c, b - c);
    let l = u.length() * v.length();
    if l <= tolerance::MEASURE.degenerate_length_sq {
        return -1.0;
    }
    u.cross(v).dot(n) / l
}

/// For each node, the boundary quads it is a corner of: `(node, quad, position in the quad)`
/// entries sorted by node, indexed by `off`.
pub struct QuadIncidence {
    at: Vec<(u32, u32, u8)>,
    off: Vec<usize>,
}

impl QuadIncidence {
    pub fn of<'q>(quads: impl Iterator<Item = &'q [u32; 4]>, n_nodes: usize) -> Self {
        let mut at: Vec<(u32, u32, u8)> =
            quads.enumerate().flat_map(|(qi, q)| (0..4).map(move |i| (q[i], qi as u32, i as u8))).collect();
        at.sort_unstable();
        let mut off = vec![0usize; n_nodes + 1];
        at.iter().for_each(|&(n, _, _)| off[n as usize + 1] += 1);
        (0..n_nodes).for_each(|i| off[i + 1] += off[i]);
        QuadIncidence { at, off }
    }

    /// The `(node, quad, position)` entries of node `n`.
    pub fn of_node(&self, n: usize) -> &[(u32, u32, u8)] {
        &self.at[self.off[n]..self.off[n + 1]]
    }
}

/// The positions of quad `q`'s corners, from its corner `i` (node `n`, standing at `p`) round.
pub fn quad_from(q: &[u32; 4], i: u8, n: usize, p: DVec3, nodes: &[DVec3]) -> [DVec3; 4] {
    std::array::from_fn(|k| {
        let m = q[(i as usize + k) % 4] as usize;
        if m == n {
            p
        } else {
            nodes[m]
        }
    })
}

/// Sines about `normal` of the three corners of a quad (positions from [`quad_from`]) that its
/// first node's position changes: its own and its two neighbours'.
pub fn sines_moved_by_first(pts: &[DVec3; 4], normal: DVec3) -> [f64; 3] {
    [3usize, 0, 1].map(|k| corner_sine(pts[k], pts[(k + 1) % 4], pts[(k + 3) % 4], normal))
}

/// The sum of the normals of the triangles under quad `q`'s nodes that `keep` takes (and that
/// lie on a triangle), normalised; zero if there are none.
fn normal_under(q: &[u32; 4], on_triangle: &[u32], projector: &Projector, keep: impl Fn(u32) -> bool) -> DVec3 {
    q.iter()
        .filter(|&&m| keep(m) && on_triangle[m as usize] != u32::MAX)
        .map(|&m| projector.normal(on_triangle[m as usize]))
        .sum::<DVec3>()
        .normalize_or_zero()
}

/// The surface's normal under quad `q`: the sum of the normals of the triangles its patch (or
/// whole-surface) nodes lie on, normalised; zero if it has none.
pub fn patch_normal(q: &[u32; 4], roles: &[Role], on_triangle: &[u32], projector: &Projector) -> DVec3 {
    normal_under(q, on_triangle, projector, |m| matches!(roles[m as usize], Role::Patch(_) | Role::Surface))
}

/// The worst corner of boundary quads, with their normals held fixed: how many corners fold
/// over, and the smallest sine.
#[derive(Clone, Copy)]
struct QuadCorners {
    folded: usize,
    min: f64,
}

impl QuadCorners {
    fn better_than(self, o: QuadCorners) -> bool {
        self.folded < o.folded || (self.folded == o.folded && self.min > o.min + tolerance::SMOOTH.optimise_min_gain)
    }
}

/// Untangle the pillowed boundary on the surface before anything is placed under it. Projection and
/// relaxation leave quads folded over where the staircase crosses a curve at a shallow angle or a
/// wall thinner than a few cells: a pillow hex on such a quad is inverted before it is made, and no
/// later move of its inner nodes can turn it back. Each pass takes the nodes of quads whose worst
/// corner (sine about the surface normal) is below `tolerance::FIT.untangle_below` and moves each
/// of their patch nodes, on its patch and within `tolerance::FIT.untangle_reach_rel_h` of where it
/// started, to the candidate that folds the fewest corners and then makes the worst one best: the
/// mean of its neighbours, the mean of the points that would make its quads parallelograms,
/// half-way to either, or a step along the frame's axes. Nodes that share a quad move in different
/// colour classes, in node order. Returns how many moves were made.
pub fn untangle_boundary(
    mesh: &mut HexMesh,
    roles: &[Role],
    on_triangle: &mut [u32],
    quads: &[[u32; 4]],
    projector: &Projector,
    h: f64,
) -> Result<usize, CgalError> {
    let n_nodes = mesh.nodes.len();
    let incidence = QuadIncidence::of(quads.iter(), n_nodes);
    let quads_of = |n: usize| incidence.of_node(n);
    let movable = |n: usize| matches!(roles[n], Role::Patch(_));
    let corners = CornerPoints::of(roles, h);
    let min_edge = tolerance::SMOOTH.min_edge_rel_h * h;
    let mut moved = 0;
    // Each node stays within `tolerance::FIT.untangle_reach_rel_h` of where relaxation left it:
    // over many passes the steps would otherwise carry it across a gap of the part (a tooth's), its
    // quads spanning the gap.
    let start = mesh.nodes.clone();
    let reach = tolerance::FIT.untangle_reach_rel_h * h;
    for _ in 0..tolerance::FIT.untangle_passes {
        let normals = quad_normals(mesh, roles, on_triangle, quads, projector);
        let quad_min = |nodes: &[DVec3], qi: usize| {
            let q = quads[qi];
            (0..4)
                .map(|i| {
                    let p = |k: usize| nodes[q[(i + k) % 4] as usize];
                    corner_sine(p(0), p(1), p(3), normals[qi])
                })
                .fold(f64::INFINITY, f64::min)
        };
        let mut flagged: Vec<usize> = (0..quads.len())
            .into_par_iter()
            .filter(|&qi| quad_min(&mesh.nodes, qi) < tolerance::FIT.untangle_below)
            .flat_map_iter(|qi| quads[qi].into_iter().map(|n| n as usize))
            .filter(|&n| movable(n))
            .collect();
        flagged.sort_unstable();
        flagged.dedup();
        if flagged.is_empty() {
            break;
        }
        // The corners that node `n` at `p` takes part in: its own and its two neighbours' in each
        // of its quads.
        let judge = |nodes: &[DVec3], n: usize, p: DVec3| {
            let mut r = QuadCorners { folded: 0, min: f64::INFINITY };
            for &(_, qi, i) in quads_of(n) {
                let pts = quad_from(&quads[qi as usize], i, n, p, nodes);
                for s in sines_moved_by_first(&pts, normals[qi as usize]) {
                    r.folded += usize::from(s <= 0.0);
                    r.min = r.min.min(s);
                }
            }
            r
        };
        let nodes = &mesh.nodes;
        let per_node = 4 + AXIS_DIRECTIONS.len() * BOUNDARY_STEPS.len();
        let cands: Vec<(Role, DVec3)> = flagged
            .par_iter()
            .flat_map_iter(|&n| {
                let p = nodes[n];
                let mut nb: Vec<u32> = quads_of(n)
                    .iter()
                    .flat_map(|&(_, qi, i)| {
                        let q = quads[qi as usize];
                        [q[(i as usize + 1) % 4], q[(i as usize + 3) % 4]]
                    })
                    .collect();
                nb.sort_unstable();
                nb.dedup();
                let l =
                    nb.iter().map(|&m| (nodes[m as usize] - p).length()).fold(f64::INFINITY, f64::min).max(min_edge);
                let (sum, k) = nb
                    .iter()
                    .filter(|&&m| roles[n].follows(&roles[m as usize]))
                    .fold((DVec3::ZERO, 0usize), |(s, k), &m| (s + nodes[m as usize], k + 1));
                let mean = if k == 0 { p } else { sum / k as f64 };
                // Where each quad would be a parallelogram, averaged: a + b - o for neighbours
                // a, b and the opposite corner o.
                let ideal = quads_of(n)
                    .iter()
                    .map(|&(_, qi, i)| {
                        let q = quads[qi as usize];
                        let at = |k: usize| nodes[q[(i as usize + k) % 4] as usize];
                        at(1) + at(3) - at(2)
                    })
                    .sum::<DVec3>()
                    / quads_of(n).len().max(1) as f64;
                let role = roles[n];
                [(role, mean), (role, p + (mean - p) * 0.5), (role, ideal), (role, p + (ideal - p) * 0.5)]
                    .into_iter()
                    .chain(
                        BOUNDARY_STEPS
                            .into_iter()
                            .flat_map(move |s| AXIS_DIRECTIONS.iter().map(move |d| (role, p + *d * (s * l)))),
                    )
            })
            .collect();
        let proj = projector.project(&cands)?;
        let slot = crate::hex::slots(&flagged, n_nodes);
        // Nodes that share a quad move in different classes.
        let classes =
            colour_classes(&flagged, n_nodes, |n| quads_of(n).iter().flat_map(|&(_, qi, _)| quads[qi as usize]));
        let mut pass_moves = 0;
        for class in &classes {
            let nodes = &mesh.nodes;
            let moves: Vec<(usize, (DVec3, u32))> = class
                .par_iter()
                .filter_map(|&n| {
                    let i = slot[n] as usize;
                    let mut best = judge(nodes, n, nodes[n]);
                    let mut pick = None;
                    for &(p, t) in &proj[i * per_node..(i + 1) * per_node] {
                        if corners.near(p) || (p - start[n]).length() > reach {
                            continue;
                        }
                        let v = judge(nodes, n, p);
                        if v.better_than(best) {
                            best = v;
                            pick = Some((p, t));
                        }
                    }
                    pick.map(|m| (n, m))
                })
                .collect();
            pass_moves += moves.len();
            for (n, (p, t)) in moves {
                mesh.nodes[n] = p;
                on_triangle[n] = t;
            }
        }
        moved += pass_moves;
        if pass_moves == 0 {
            break;
        }
    }
    Ok(moved)
}

/// The surface's normal under each of `quads`: at its patch nodes; where all four are on curves or
/// corners, at the triangles they lie on, whichever side; else the quad's own.
fn quad_normals(
    mesh: &HexMesh,
    roles: &[Role],
    on_triangle: &[u32],
    quads: &[[u32; 4]],
    projector: &Projector,
) -> Vec<DVec3> {
    quads
        .par_iter()
        .map(|q| {
            let n = patch_normal(q, roles, on_triangle, projector);
            if n != DVec3::ZERO {
                return n;
            }
            let n = normal_under(q, on_triangle, projector, |_| true);
            if n != DVec3::ZERO {
                return n;
            }
            let p = q.map(|c| mesh.nodes[c as usize]);
            (p[2] - p[0]).cross(p[3] - p[1]).normalize_or_zero()
        })
        .collect()
}

/// Lengths of the boundary untangling's steps, in units of the node's shortest quad edge.
const BOUNDARY_STEPS: [f64; 2] = [0.3, 0.1];

/// Least-squares offset direction `m` with `m . n_i` as close to 1 as possible for the unit
/// normals whose sums are `(sum n n^T, sum n)`: the normal on a flat face, the sum of the two
/// normals on an edge between perpendicular faces, about the mean normal on a curved surface.
fn offset_direction(m: DMat3, r: DVec3) -> Option<DVec3> {
    let k = r.length().max(1.0);
    // Regularised: directions no quad constrains get no component.
    let mut dir = (m + DMat3::from_diagonal(DVec3::splat(tolerance::BOUNDARY.lsq_regularisation * k))).inverse() * r;
    // Normals that (nearly) cancel, as on both sides of a wall thinner than a cell, give no
    // direction to tuck along.
    if !dir.is_finite() || dir.length() < 0.25 {
        return None;
    }
    if dir.length() > tolerance::BOUNDARY.pillow_max_offset {
        dir = dir.normalize() * tolerance::BOUNDARY.pillow_max_offset;
    }
    Some(dir)
}

/// Place the pillow layer on the surface and tuck the layer below it inside.
///
/// Copies first go where their role says (closest point of their patch, curve or corner to the
/// old node). Each old node then goes `depth` inside along the least-squares offset of the new
/// boundary quads around its copies, measured from its single copy, its curve copy or its corner
/// copy; on a split node the side copies (and at a corner the curve copies) are then placed again,
/// as the projections of the tucked node, so that the edge and corner hexes come out square.
pub fn fit_pillowed(
    p: Pillowed,
    projector: &Projector,
    solid: &Surface,
    h: f64,
    relax: bool,
    fine: Option<&[bool]>,
) -> Result<Fitted, CgalError> {
    let Pillowed { mut mesh, roles, anchors, later_on_curve, .. } = p;
    let items: Vec<(Role, DVec3)> = roles.iter().zip(&mesh.nodes).map(|(r, p)| (*r, *p)).collect();
    let mut on_triangle = vec![u32::MAX; mesh.nodes.len()];
    for (n, (p, t)) in projector.project(&items)?.into_iter().enumerate() {
        if !roles[n].is_free() {
            mesh.nodes[n] = p;
            on_triangle[n] = t;
        }
    }
    let quads = mesh.boundary_quads();
    if relax {
        relax_boundary(&mut mesh, &roles, &mut on_triangle, &quads, projector)?;
        untangle_boundary(&mut mesh, &roles, &mut on_triangle, &quads, projector, h)?;
    }
    let mut sums = vec![(DMat3::ZERO, DVec3::ZERO); mesh.nodes.len()];
    for q in &quads {
        let p = q.map(|n| mesh.nodes[n as usize]);
        let n = (p[2] - p[0]).cross(p[3] - p[1]).normalize_or_zero();
        for &c in q {
            let e = &mut sums[c as usize];
            e.0 += DMat3::from_cols(n * n.x, n * n.y, n * n.z);
            e.1 += n;
        }
    }
    let depth = tolerance::BOUNDARY.pillow_depth_rel_h * h;
    let mut again = Vec::new();
    let mut tucks: Vec<(u32, DVec3, DVec3, f64)> = Vec::with_capacity(anchors.len());
    for (v, anchor) in &anchors {
        let (base, copies): (u32, Vec<u32>) = match anchor {
            Anchor::Single { copy } => (*copy, vec![*copy]),
            Anchor::Edge { curve, sides } => {
                again.extend(sides.iter().map(|&s| (s, *v)));
                (*curve, std::iter::once(*curve).chain(sides.iter().copied()).collect())
            }
            Anchor::Corner { corner, curves, sides } => {
                again.extend(curves.iter().chain(sides).map(|&s| (s, *v)));
                (*corner, std::iter::once(*corner).chain(curves.iter().copied()).chain(sides.iter().copied()).collect())
            }
        };
        let (m, r) = copies
            .iter()
            .fold((DMat3::ZERO, DVec3::ZERO), |acc, &c| (acc.0 + sums[c as usize].0, acc.1 + sums[c as usize].1));
        let dir = offset_direction(m, r).unwrap_or_else(|| solid.normal(on_triangle[base as usize] as usize));
        // Among refined hexes the cells, and the tuck with them, are a third as deep.
        let depth = match fine {
            Some(fine) if fine.get(*v as usize).copied().unwrap_or(false) => depth / crate::hex::refine::PARTS as f64,
            _ => depth,
        };
        mesh.nodes[*v as usize] = mesh.nodes[base as usize] - dir * depth;
        tucks.push((*v, mesh.nodes[base as usize], dir, depth));
    }
    // A tucked node nearer another part of the surface than `tolerance::BOUNDARY.tuck_clearance` of
    // its depth has gone through a feature thinner than the layer (a boss or rib narrower than a
    // cell): its depth is halved, up to `tolerance::BOUNDARY.tuck_halvings` times.
    for _ in 0..tolerance::BOUNDARY.tuck_halvings {
        let items: Vec<(Role, DVec3)> = tucks.iter().map(|t| (Role::Surface, mesh.nodes[t.0 as usize])).collect();
        let mut changed = false;
        for (t, (p, _)) in tucks.iter_mut().zip(projector.project(&items)?) {
            if (p - mesh.nodes[t.0 as usize]).length() < tolerance::BOUNDARY.tuck_clearance * t.3 {
                t.3 *= 0.5;
                mesh.nodes[t.0 as usize] = t.1 - t.2 * t.3;
                changed = true;
            }
        }
        if !changed {
            break;
        }
    }
    let items: Vec<(Role, DVec3)> = again.iter().map(|&(c, v)| (roles[c as usize], mesh.nodes[v as usize])).collect();
    // A copy that its projection would clamp onto a CAD corner (a side copy next to a corner that
    // its chain does not pass through) keeps its first place: two nodes at one point make a
    // degenerate hex that no smoothing can open, since the projection clamps it back.
    let corners = CornerPoints::of(&roles, h);
    for (&(c, _), (p, t)) in again.iter().zip(projector.project(&items)?) {
        if !matches!(roles[c as usize], Role::Corner(_)) && corners.near(p) {
            continue;
        }
        mesh.nodes[c as usize] = p;
        on_triangle[c as usize] = t;
    }
    Ok(Fitted { mesh, roles, on_triangle, h, later_on_curve })
}
