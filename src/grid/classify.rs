//! Classification of grid nodes (inside / on the boundary / outside the solid) and of cells
//! (kept when they touch the solid: the sculpting rule).
//!
//! Nodes: one pass of exact ray parity along the grid rows in x. Each triangle finds the rows
//! it crosses ([`predicates::row_crosses`], symbolic perturbation for rows through edges and
//! vertices) and, with exact orientation tests, the first node past the crossing; each row then
//! toggles its parity at those nodes. A second pass marks the nodes that lie exactly on a
//! triangle (exact orientation tests along the triangle's dominant axis), which also covers faces
//! parallel to the rows. The result is exact: it agrees with CGAL's `Side_of_triangle_mesh` on
//! every node (tested).
//!
//! Cells: kept when a corner is inside, when a triangle passes through the open cell (a
//! separating-axis test on a cell shrunk by [`tolerance::Classify::touch_margin_rel_h`]), or, for the
//! rare cells with corners only on the boundary or outside and no triangle through them, when
//! CGAL finds the cell centre inside. A cell that meets the solid only on its faces is dropped.
//!
//! Slots: [`open_slots`] then drops the kept cells that lie in a gap of the solid narrower than the
//! cells along one axis, with their centre off the solid, which the rule above would fill.
use super::frame::{Circle, GridFrame};
use crate::cgal::{CgalError, Side, SurfaceQuery};
use crate::predicates::{self, across};
use crate::surface::Surface;
use crate::tolerance;
use glam::DVec3;
use rayon::prelude::*;

#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[repr(u8)]
pub enum NodeClass {
    Outside = 0,
    Inside = 1,
    Boundary = 2,
}

#[derive(Debug, Clone, Default, serde::Serialize)]
pub struct ClassifyStats {
    pub nodes: u64,
    pub nodes_inside: u64,
    pub nodes_on_boundary: u64,
    pub cells: u64,
    pub cells_kept: u64,
    /// Cells kept only because a triangle passes through them (no corner inside).
    pub cells_kept_by_overlap: u64,
    /// Cell centres that had to be asked of CGAL.
    pub centre_queries: u64,
    /// Kept cells dropped again because they lie in a slot narrower than the cells ([`open_slots`]).
    pub cells_opened: u64,
    pub row_crossings: u64,
    /// Sub-blocks of the grid, and those decided as a whole (no triangle near them).
    pub blocks: u64,
    pub blocks_skipped: u64,
    /// Point classifications made: nodes classified one by one, block centres and cell centres;
    /// and what one box without sub-blocks needs (every node).
    pub containment_queries: u64,
    pub containment_queries_one_box: u64,
}

pub struct CellClasses {
    pub nodes: Vec<NodeClass>,
    /// Per cell, x fastest: is it kept (it touches the solid, and fills no slot narrower than a cell)?
    pub keep: Vec<bool>,
    pub stats: ClassifyStats,
}

impl CellClasses {
    pub fn validate(&self, frame: &GridFrame) -> Result<(), String> {
        if self.nodes.len() as u64 != frame.node_count() || self.keep.len() as u64 != frame.cell_count() {
            return Err("class arrays do not match the grid".into());
        }
        // The padding layer is outside the solid's box, so the grid's outer faces are outside.
        let [nx, ny, nz] = frame.node_dims();
        for k in [0, nz - 1] {
            for j in 0..ny {
                for i in 0..nx {
                    if self.nodes[i + nx * (j + ny * k)] != NodeClass::Outside {
                        return Err(format!("padding node ({i}, {j}, {k}) is not outside"));
                    }
                }
            }
        }
        Ok(())
    }

    /// Rough hex count of the mesh these classes give: the kept cells plus a pillow layer on
    /// the faces between kept and dropped cells (the padding keeps no cell, so every kept cell
    /// has all six neighbours).
    pub fn hex_estimate(&self, frame: &GridFrame) -> u64 {
        let [cx, cy, _] = frame.cell_dims();
        let steps = [1, cx, cx * cy];
        let faces: u64 = (0..self.keep.len())
            .into_par_iter()
            .filter(|&c| self.keep[c])
            .map(|c| steps.iter().map(|&d| u64::from(!self.keep[c - d]) + u64::from(!self.keep[c + d])).sum::<u64>())
            .sum();
        self.stats.cells_kept + faces
    }
}

/// Exact class of one point against the closed surface (brute force over all triangles: for
/// tests and single queries; the grid uses the row passes).
pub fn classify_point(surface: &Surface, p: DVec3) -> NodeClass {
    let tris = surface.triangle_points();
    if tris.iter().any(|t| predicates::on_triangle(t, p)) {
        NodeClass::Boundary
    } else if predicates::inside_by_parity(p, tris.iter()) {
        NodeClass::Inside
    } else {
        NodeClass::Outside
    }
}

/// Index range `[lo, hi)` of coordinates in `c` that lie in the closed interval `[a, b]`.
fn coord_range(c: &[f64], a: f64, b: f64) -> (usize, usize) {
    (c.partition_point(|&x| x < a), c.partition_point(|&x| x <= b))
}

/// Index range `[lo, hi)` of cells (between consecutive coordinates) that overlap `[a, b]`.
fn cell_range(c: &[f64], a: f64, b: f64) -> (usize, usize) {
    let lo = c.partition_point(|&x| x <= a).saturating_sub(1);
    let hi = c.partition_point(|&x| x < b).min(c.len() - 1);
    (lo, hi.max(lo))
}

fn tri_bbox(t: &[DVec3; 3]) -> (DVec3, DVec3) {
    (t[0].min(t[1]).min(t[2]), t[0].max(t[1]).max(t[2]))
}

/// What a block of the grid holds (see [`classify`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Block {
    /// No triangle near it and its centre is outside: nothing of it is classified.
    Outside,
    /// No triangle near it and its centre is inside: all its nodes are inside.
    Inside,
    /// A triangle's bounding box meets it: its nodes are classified by parity.
    Surface,
}

/// The grid cut into blocks of `size` cells a side (see [`classify`]), each classified as a whole
/// or marked as near the surface.
struct Blocks {
    block: Vec<Block>,
    /// Blocks along each axis.
    dims: [usize; 3],
    size: usize,
    /// Blocks decided by one containment query for their centre.
    queried: usize,
}

impl Blocks {
    fn id(&self, i: usize, j: usize, k: usize) -> usize {
        i + self.dims[0] * (j + self.dims[1] * k)
    }

    /// Which blocks a node belongs to along axis `a`: its block and, on a block face, the one
    /// before.
    fn owners(&self, n: usize, a: usize) -> (usize, usize) {
        let (bs, count) = (self.size, self.dims[a]);
        let b = (n / bs).min(count - 1);
        if n % bs == 0 && n > 0 && b > 0 {
            (b - 1, b)
        } else {
            (b, b)
        }
    }

    /// Blocks of `size` cells a side: those a triangle's bounding box meets are near the surface;
    /// the others are inside or outside as their centre is.
    fn of(tris: &[[DVec3; 3]], frame: &GridFrame, query: &SurfaceQuery, size: usize) -> Result<Blocks, CgalError> {
        let bs = size;
        let [cx, cy, cz] = frame.cell_dims();
        let [bx, by, bz] = [cx.div_ceil(bs), cy.div_ceil(bs), cz.div_ceil(bs)];
        let block_id = |i: usize, j: usize, k: usize| i + bx * (j + by * k);
        let mut block = vec![Block::Outside; bx * by * bz];
        for t in tris {
            let (lo, hi) = tri_bbox(t);
            let r: [(usize, usize); 3] = std::array::from_fn(|a| cell_range(&frame.coords[a], lo[a], hi[a]));
            // A triangle at the grid's far side starts at its last cell, not past it.
            let span = |a: usize, n: usize| {
                let first = (r[a].0 / bs).min(n - 1);
                first..=((r[a].1.max(r[a].0 + 1) - 1) / bs).clamp(first, n - 1)
            };
            for k in span(2, bz) {
                for j in span(1, by) {
                    for i in span(0, bx) {
                        block[block_id(i, j, k)] = Block::Surface;
                    }
                }
            }
        }
        let away: Vec<usize> = (0..block.len()).filter(|&b| block[b] != Block::Surface).collect();
        let centre = |b: usize| {
            let (i, j, k) = (b % bx, (b / bx) % by, b / (bx * by));
            let c = |a: usize, m: usize, n: usize| {
                let lo = frame.coords[a][(m * bs).min(n)];
                let hi = frame.coords[a][((m + 1) * bs).min(n)];
                0.5 * (lo + hi)
            };
            DVec3::new(c(0, i, cx), c(1, j, cy), c(2, k, cz))
        };
        let centres: Vec<DVec3> = away.iter().map(|&b| centre(b)).collect();
        for (&b, side) in away.iter().zip(query.side_of(&centres)?) {
            if side == Side::Inside {
                block[b] = Block::Inside;
            }
        }
        Ok(Blocks { block, dims: [bx, by, bz], size: bs, queried: centres.len() })
    }
}

/// Classify the grid's nodes and cells. With `blocks`, the grid is cut into blocks of
/// [`tolerance::Classify::block_cells`] cells a side that fuse into the one lattice: blocks away from the
/// surface are decided as a whole (one CGAL query for their centre), and only the nodes of blocks
/// near the surface are classified one by one.
pub fn classify(
    surface: &Surface,
    frame: &GridFrame,
    query: &SurfaceQuery,
    blocks: bool,
) -> Result<CellClasses, CgalError> {
    let tris: Vec<[DVec3; 3]> = surface.triangle_points();
    let [nx, ny, nz] = frame.node_dims();
    let [cx, cy, cz] = frame.cell_dims();
    let bs = if blocks { tolerance::CLASSIFY.block_cells } else { cx.max(cy).max(cz) };
    let blocks = Blocks::of(&tris, frame, query, bs)?;
    let (crossings, row_start) = row_crossings(&tris, frame);
    let (mut nodes, queried) = nodes_by_parity(frame, &blocks, &crossings, &row_start);
    // Pass 2: nodes exactly on a triangle.
    let on_surface = nodes_on_triangles(&tris, frame);
    for &n in &on_surface {
        nodes[n as usize] = NodeClass::Boundary;
    }
    let mut stats = ClassifyStats::default();
    let keep = kept_cells(&tris, frame, query, &nodes, &mut stats)?;
    stats.blocks = blocks.block.len() as u64;
    stats.blocks_skipped = blocks.block.iter().filter(|&&b| b != Block::Surface).count() as u64;
    stats.containment_queries = queried + blocks.queried as u64 + stats.centre_queries;
    stats.containment_queries_one_box = (nx * ny * nz) as u64 + stats.centre_queries;
    stats.nodes = nodes.len() as u64;
    stats.nodes_inside = nodes.iter().filter(|&&n| n == NodeClass::Inside).count() as u64;
    stats.nodes_on_boundary = on_surface.len() as u64;
    stats.cells = keep.len() as u64;
    stats.cells_kept = keep.iter().filter(|&&k| k).count() as u64;
    stats.row_crossings = crossings.len() as u64;
    Ok(CellClasses { nodes, keep, stats })
}

/// Pass 1: the crossings of the grid's x rows by the triangles, as (row, first node past the
/// crossing), sorted, and where each row's crossings start.
fn row_crossings(tris: &[[DVec3; 3]], frame: &GridFrame) -> (Vec<(u32, u32)>, Vec<usize>) {
    let [nx, ny, nz] = frame.node_dims();
    let xs = &frame.coords[0];
    let mut crossings: Vec<(u32, u32)> = tris
        .par_iter()
        .flat_map_iter(|t| {
            let (lo, hi) = tri_bbox(t);
            let (j0, j1) = coord_range(&frame.coords[1], lo.y, hi.y);
            let (k0, k1) = coord_range(&frame.coords[2], lo.z, hi.z);
            let n = (t[1] - t[0]).cross(t[2] - t[0]);
            let mut out = Vec::new();
            for k in k0..k1 {
                for j in j0..j1 {
                    let (y, z) = (frame.coords[1][j], frame.coords[2][k]);
                    if !predicates::row_crosses(t, 0, [y, z]) {
                        continue;
                    }
                    let x = t[0].x - (n.y * (y - t[0].y) + n.z * (z - t[0].z)) / n.x;
                    let x = if x.is_finite() { x } else { t[0].x };
                    let past = |i: usize| predicates::past_crossing(t, 0, DVec3::new(xs[i], y, z));
                    let mut i = xs.partition_point(|&c| c <= x);
                    while i > 0 && past(i - 1) {
                        i -= 1;
                    }
                    while i < nx && !past(i) {
                        i += 1;
                    }
                    out.push(((j + ny * k) as u32, i as u32));
                }
            }
            out
        })
        .collect();
    crossings.par_sort_unstable();
    let n_rows = ny * nz;
    let mut row_start = vec![0usize; n_rows + 1];
    for &(r, _) in &crossings {
        row_start[r as usize + 1] += 1;
    }
    for r in 0..n_rows {
        row_start[r + 1] += row_start[r];
    }
    (crossings, row_start)
}

/// Each node by the parity of the crossings before it on its row where a block near the surface
/// holds it, by its block otherwise; and how many nodes parity decided.
fn nodes_by_parity(
    frame: &GridFrame,
    blocks: &Blocks,
    crossings: &[(u32, u32)],
    row_start: &[usize],
) -> (Vec<NodeClass>, u64) {
    let [nx, ny, nz] = frame.node_dims();
    let bx = blocks.dims[0];
    // Per node row (j, k): does any Surface block reach it, and is it in an Inside block?
    let row_blocks: Vec<(Vec<bool>, Vec<bool>)> = (0..ny * nz)
        .into_par_iter()
        .map(|r| {
            let (j, k) = (r % ny, r / ny);
            let (j0, j1) = blocks.owners(j, 1);
            let (k0, k1) = blocks.owners(k, 2);
            let mut surf = vec![false; bx];
            let mut inside = vec![false; bx];
            for kb in k0..=k1 {
                for jb in j0..=j1 {
                    for ib in 0..bx {
                        match blocks.block[blocks.id(ib, jb, kb)] {
                            Block::Surface => surf[ib] = true,
                            Block::Inside => inside[ib] = true,
                            Block::Outside => {}
                        }
                    }
                }
            }
            (surf, inside)
        })
        .collect();
    let mut nodes = vec![NodeClass::Outside; nx * ny * nz];
    let queried: u64 = nodes
        .par_chunks_mut(nx)
        .enumerate()
        .map(|(r, row)| {
            let (surf, in_block) = &row_blocks[r];
            let mut inside = false;
            let mut next = row_start[r];
            let mut queried = 0u64;
            for (i, slot) in row.iter_mut().enumerate() {
                while next < row_start[r + 1] && crossings[next].1 as usize <= i {
                    inside = !inside;
                    next += 1;
                }
                let (b0, b1) = blocks.owners(i, 0);
                if surf[b0] || surf[b1] {
                    queried += 1;
                    if inside {
                        *slot = NodeClass::Inside;
                    }
                } else if in_block[b0] || in_block[b1] {
                    *slot = NodeClass::Inside;
                }
            }
            queried
        })
        .sum();
    (nodes, queried)
}

/// Pass 2: the nodes exactly on a triangle (exact orientation tests).
fn nodes_on_triangles(tris: &[[DVec3; 3]], frame: &GridFrame) -> Vec<u32> {
    let [nx, ny, _] = frame.node_dims();
    let on_surface: Vec<u32> = tris
        .par_iter()
        .flat_map_iter(|t| {
            let n = (t[1] - t[0]).cross(t[2] - t[0]);
            let mut axes = [0usize, 1, 2];
            axes.sort_by(|&a, &b| n[b].abs().total_cmp(&n[a].abs()));
            let proj = |a: usize, p: DVec3| {
                let (u, v) = across(a);
                [p[u], p[v]]
            };
            let axis =
                axes.into_iter().find(|&a| predicates::orient2d(proj(a, t[0]), proj(a, t[1]), proj(a, t[2])) != 0);
            let mut out = Vec::new();
            let Some(a) = axis else { return out };
            let (u, v) = across(a);
            let (lo, hi) = tri_bbox(t);
            let (ju0, ju1) = coord_range(&frame.coords[u], lo[u], hi[u]);
            let (jv0, jv1) = coord_range(&frame.coords[v], lo[v], hi[v]);
            let (ia0, ia1) = coord_range(&frame.coords[a], lo[a], hi[a]);
            let (p0, p1, p2) = (proj(a, t[0]), proj(a, t[1]), proj(a, t[2]));
            for jv in jv0..jv1 {
                for ju in ju0..ju1 {
                    let q = [frame.coords[u][ju], frame.coords[v][jv]];
                    let s = [
                        predicates::orient2d(p0, p1, q),
                        predicates::orient2d(p1, p2, q),
                        predicates::orient2d(p2, p0, q),
                    ];
                    if s.contains(&1) && s.contains(&-1) {
                        continue;
                    }
                    let x = t[0][a] - (n[u] * (q[0] - t[0][u]) + n[v] * (q[1] - t[0][v])) / n[a];
                    let guess = frame.coords[a].partition_point(|&c| c < x);
                    let from = guess.saturating_sub(1).max(ia0);
                    let to = (guess + 1).min(ia1);
                    for ia in from..to {
                        let mut ijk = [0usize; 3];
                        ijk[a] = ia;
                        ijk[u] = ju;
                        ijk[v] = jv;
                        let p = frame.node(ijk[0], ijk[1], ijk[2]);
                        if predicates::orient3d(t[0], t[1], t[2], p) == 0 {
                            out.push((ijk[0] + nx * (ijk[1] + ny * ijk[2])) as u32);
                        }
                    }
                }
            }
            out
        })
        .collect();
    on_surface
}

/// The cells kept: a corner inside, a triangle through the open cell, or (corners only on the
/// boundary or outside) the centre inside.
fn kept_cells(
    tris: &[[DVec3; 3]],
    frame: &GridFrame,
    query: &SurfaceQuery,
    nodes: &[NodeClass],
    stats: &mut ClassifyStats,
) -> Result<Vec<bool>, CgalError> {
    let [nx, ny, _] = frame.node_dims();
    let [cx, cy, cz] = frame.cell_dims();
    // Cells: a corner inside.
    let node_id = |i: usize, j: usize, k: usize| i + nx * (j + ny * k);
    let corner_ids = |c: usize| {
        let (i, j, k) = (c % cx, (c / cx) % cy, c / (cx * cy));
        [(0, 0, 0), (1, 0, 0), (0, 1, 0), (1, 1, 0), (0, 0, 1), (1, 0, 1), (0, 1, 1), (1, 1, 1)]
            .map(|(a, b, d)| node_id(i + a, j + b, k + d))
    };
    let mut keep: Vec<bool> = (0..cx * cy * cz)
        .into_par_iter()
        .map(|c| corner_ids(c).iter().any(|&n| nodes[n] == NodeClass::Inside))
        .collect();

    // Cells: a triangle through the open cell.
    let margin = tolerance::CLASSIFY.touch_margin_rel_h * frame.h;
    let by_overlap: Vec<u32> = tris
        .par_iter()
        .flat_map_iter(|t| {
            let (lo, hi) = tri_bbox(t);
            let r: [(usize, usize); 3] = std::array::from_fn(|a| cell_range(&frame.coords[a], lo[a], hi[a]));
            let mut out = Vec::new();
            for k in r[2].0..r[2].1 {
                for j in r[1].0..r[1].1 {
                    for i in r[0].0..r[0].1 {
                        let c = i + cx * (j + cy * k);
                        if keep[c] {
                            continue;
                        }
                        let bmin = frame.node(i, j, k) + DVec3::splat(margin);
                        let bmax = frame.node(i + 1, j + 1, k + 1) - DVec3::splat(margin);
                        if triangle_overlaps_box(t, bmin, bmax) {
                            out.push(c as u32);
                        }
                    }
                }
            }
            out
        })
        .collect();
    for &c in &by_overlap {
        if !keep[c as usize] {
            keep[c as usize] = true;
            stats.cells_kept_by_overlap += 1;
        }
    }

    // Cells: corners only on the boundary or outside, nothing through them; ask for the centre.
    let doubtful: Vec<usize> = (0..keep.len())
        .filter(|&c| !keep[c] && corner_ids(c).iter().any(|&n| nodes[n] == NodeClass::Boundary))
        .collect();
    if !doubtful.is_empty() {
        let centres: Vec<DVec3> = doubtful.iter().map(|&c| frame.cell_centre(frame.cell_ijk(c))).collect();
        for (c, side) in doubtful.iter().zip(query.side_of(&centres)?) {
            if side == Side::Inside {
                keep[*c] = true;
            }
        }
    }
    stats.centre_queries = doubtful.len() as u64;
    Ok(keep)
}

/// Drop the kept cells that fill a slot narrower than the cells: a cell whose centre CGAL finds
/// outside the solid, and across which, along exactly one axis, a grid line through one of its
/// edges runs from the solid (inside or on it) to a node off it and back within
/// [`tolerance::Classify::slot_reach_nodes`] nodes beyond the cell on either side. Such a cell is kept by
/// "touches the solid" only because both walls of the slot pass through it or its neighbours; once
/// dropped, the nodes round it move out onto the walls. Gaps narrow along two axes (a small hole)
/// are left, and so are cells near a round hole ([`tolerance::Classify::slot_circle_margin_rel_h`]), where
/// a line near the wall crosses the hole along a short chord, and which a column of cells keeps
/// open its own way when it is small. Cells are dropped from the kept set as it was, so the
/// result does not depend on their order.
pub fn open_slots(
    classes: &mut CellClasses,
    frame: &GridFrame,
    query: &SurfaceQuery,
    circles: &[Circle],
) -> Result<(), CgalError> {
    let [nx, ny, nz] = frame.node_dims();
    let dims = [nx, ny, nz];
    let nodes = &classes.nodes;
    let solid = |n: [usize; 3]| nodes[n[0] + nx * (n[1] + ny * n[2])] != NodeClass::Outside;
    let margin = tolerance::CLASSIFY.slot_circle_margin_rel_h * frame.h;
    let reach = tolerance::CLASSIFY.slot_reach_nodes;
    // Along axis `a`: does a line through an edge of the cell leave the solid and come back?
    let thin = |ijk: [usize; 3], a: usize| {
        let (u, v) = ((a + 1) % 3, (a + 2) % 3);
        let at = |ia: usize, du: usize, dv: usize| {
            let mut n = [0usize; 3];
            n[a] = ia;
            n[u] = ijk[u] + du;
            n[v] = ijk[v] + dv;
            solid(n)
        };
        (0..4).any(|e| {
            let (du, dv) = (e & 1, e >> 1);
            // Nearest solid node at or below the cell's low face, and at or above its high face.
            let below = (0..=reach).take_while(|&d| d <= ijk[a]).find(|&d| at(ijk[a] - d, du, dv));
            let above = (0..=reach).take_while(|&d| ijk[a] + 1 + d < dims[a]).find(|&d| at(ijk[a] + 1 + d, du, dv));
            matches!((below, above), (Some(b), Some(t)) if b + t >= 1)
        })
    };
    let (candidates, points): (Vec<usize>, Vec<DVec3>) = (0..classes.keep.len())
        .into_par_iter()
        .filter_map(|c| {
            if !classes.keep[c] {
                return None;
            }
            let ijk = frame.cell_ijk(c);
            let p = frame.cell_centre(ijk);
            if circles.iter().any(|k| k.off_axis(p) <= k.radius + margin) {
                return None;
            }
            ((0..3).filter(|&a| thin(ijk, a)).count() == 1).then_some((c, p))
        })
        .unzip();
    let sides = query.side_of(&points)?;
    let mut opened = 0;
    for (&c, side) in candidates.iter().zip(sides) {
        if side == Side::Outside {
            classes.keep[c] = false;
            opened += 1;
        }
    }
    classes.stats.cells_opened = opened;
    classes.stats.cells_kept -= opened;
    Ok(())
}

/// Separating-axis test (Akenine-Möller) of a triangle against an axis-aligned box. Touching
/// counts as overlap; callers shrink the box to ask about its interior.
pub fn triangle_overlaps_box(t: &[DVec3; 3], bmin: DVec3, bmax: DVec3) -> bool {
    let c = (bmin + bmax) * 0.5;
    let e = (bmax - bmin) * 0.5;
    if e.min_element() < 0.0 {
        return false;
    }
    let v = [t[0] - c, t[1] - c, t[2] - c];
    for a in 0..3 {
        let lo = v[0][a].min(v[1][a]).min(v[2][a]);
        let hi = v[0][a].max(v[1][a]).max(v[2][a]);
        if lo > e[a] || hi < -e[a] {
            return false;
        }
    }
    let edges = [v[1] - v[0], v[2] - v[1], v[0] - v[2]];
    let n = edges[0].cross(edges[1]);
    let r = e.dot(n.abs());
    let s = n.dot(v[0]);
    if s > r || s < -r {
        return false;
    }
    for f in edges {
        for a in [DVec3::X, DVec3::Y, DVec3::Z] {
            let axis = a.cross(f);
            if axis == DVec3::ZERO {
                continue;
            }
            let p = [axis.dot(v[0]), axis.dot(v[1]), axis.dot(v[2])];
            let lo = p[0].min(p[1]).min(p[2]);
            let hi = p[0].max(p[1]).max(p[2]);
            let r = e.dot(axis.abs());
            if lo > r || hi < -r {
                return false;
            }
        }
    }
    true
}
