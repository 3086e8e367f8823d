//! Smoothing and quality optimisation with the boundary held on the surface.
//!
//! 1. Laplacian sweeps of the free (interior) nodes within a band of the boundary; the
//!    grid's interior is already perfect and is left alone. Jacobi sweeps, so the result does not
//!    depend on the order or the thread count.
//! 2. Tangential sweeps of the surface nodes: each goes towards the mean of its surface
//!    neighbours and is projected back onto the surface (one batched CGAL query a sweep); a move is
//!    kept only if the worst incident hex does not get worse.
//! 3. Optimisation of the nodes of poor hexes: a pattern search (axis and tangent directions,
//!    shrinking steps) that maximises the smallest scaled Jacobian of the node's hexes; it never
//!    accepts a move that makes that minimum worse, so it untangles inverted hexes when it can and
//!    never tangles valid ones. Gauss-Seidel in node order: deterministic.
//!
//! Not guaranteed: that every hex ends with a positive scaled Jacobian (the quality stage counts
//! what is left), nor any particular minimum.
use crate::cgal::{CgalError, SurfaceQuery};
use crate::hex::fit::Fitted;
use crate::quality::scaled_jacobian_or;
use crate::surface::Surface;
use crate::tolerance;
use glam::DVec3;
use rayon::prelude::*;

/// What a degenerate hex counts for in the optimisation objective: worse than any inverted one.
const DEGENERATE_VALUE: f64 = -2.0;

/// Hops from the surface within which free nodes are smoothed.
const BAND_LAYERS: usize = 4;

#[derive(Debug, Clone, Default, serde::Serialize)]
pub struct SmoothStats {
    pub band_nodes: usize,
    pub surface_moves_kept: usize,
    pub optimised_nodes: usize,
    pub optimisation_moves: usize,
}

struct Topology {
    hex_off: Vec<u32>,
    hex_list: Vec<u32>,
    nb_off: Vec<u32>,
    nb_list: Vec<u32>,
}

impl Topology {
    fn hexes(&self, n: usize) -> &[u32] {
        &self.hex_list[self.hex_off[n] as usize..self.hex_off[n + 1] as usize]
    }
    fn neighbours(&self, n: usize) -> &[u32] {
        &self.nb_list[self.nb_off[n] as usize..self.nb_off[n + 1] as usize]
    }
}

/// Smallest scaled Jacobian of the hexes around node `n` if it stood at `p`.
fn local_min(f: &Fitted, topo: &Topology, n: usize, p: DVec3) -> f64 {
    let mut worst = f64::INFINITY;
    for &h in topo.hexes(n) {
        let hex = &f.mesh.hexes[h as usize];
        let pts = hex.map(|m| if m as usize == n { p } else { f.mesh.nodes[m as usize] });
        worst = worst.min(scaled_jacobian_or(&pts, DEGENERATE_VALUE));
    }
    worst
}

fn shortest_edge(f: &Fitted, topo: &Topology, n: usize) -> f64 {
    let p = f.mesh.nodes[n];
    topo.neighbours(n).iter().map(|&m| (f.mesh.nodes[m as usize] - p).length()).fold(f64::INFINITY, f64::min)
}

pub fn smooth(mut f: Fitted, solid: &Surface, query: &SurfaceQuery) -> Result<(Fitted, SmoothStats), CgalError> {
    let mut stats = SmoothStats::default();
    let (hex_off, hex_list) = f.mesh.node_hexes();
    let (nb_off, nb_list) = f.mesh.node_neighbours();
    let topo = Topology { hex_off, hex_list, nb_off, nb_list };
    let n_nodes = f.mesh.nodes.len();

    // Band of free nodes near the surface, by breadth-first hops.
    let mut hops = vec![usize::MAX; n_nodes];
    let mut front: Vec<usize> = (0..n_nodes).filter(|&n| f.is_surface(n)).collect();
    front.iter().for_each(|&n| hops[n] = 0);
    for layer in 1..=BAND_LAYERS {
        let mut next = Vec::new();
        for &n in &front {
            for &m in topo.neighbours(n) {
                if hops[m as usize] == usize::MAX {
                    hops[m as usize] = layer;
                    next.push(m as usize);
                }
            }
        }
        next.sort_unstable();
        front = next;
    }
    let band: Vec<usize> = (0..n_nodes).filter(|&n| hops[n] != usize::MAX && hops[n] > 0).collect();
    stats.band_nodes = band.len();

    // 1. Laplacian (Jacobi) on the band.
    for _ in 0..tolerance::LAPLACE_SWEEPS {
        let moved: Vec<DVec3> = band
            .par_iter()
            .map(|&n| {
                let nb = topo.neighbours(n);
                nb.iter().map(|&m| f.mesh.nodes[m as usize]).sum::<DVec3>() / nb.len() as f64
            })
            .collect();
        for (&n, p) in band.iter().zip(moved) {
            f.mesh.nodes[n] = p;
        }
    }

    // 2. Tangential smoothing of the surface nodes.
    let coincident = tolerance::ON_SURFACE_REL_H * f.h;
    let surface_nodes: Vec<usize> = (0..n_nodes).filter(|&n| f.is_surface(n)).collect();
    for _ in 0..tolerance::SURFACE_SWEEPS {
        let targets: Vec<DVec3> = surface_nodes
            .par_iter()
            .map(|&n| {
                let nb: Vec<DVec3> = topo
                    .neighbours(n)
                    .iter()
                    .filter(|&&m| f.is_surface(m as usize))
                    .map(|&m| f.mesh.nodes[m as usize])
                    .collect();
                if nb.is_empty() {
                    f.mesh.nodes[n]
                } else {
                    nb.iter().sum::<DVec3>() / nb.len() as f64
                }
            })
            .collect();
        let projected = query.closest_points(&targets)?;
        for (&n, &(p, t)) in surface_nodes.iter().zip(&projected) {
            let here = f.mesh.nodes[n];
            // A node on top of a neighbour (several nodes projected to one point of a sharp edge)
            // makes a degenerate hex: it moves whatever the quality says.
            let collapsed = topo.hexes(n).iter().any(|&h| {
                f.mesh.hexes[h as usize]
                    .iter()
                    .any(|&m| m as usize != n && (f.mesh.nodes[m as usize] - here).length() <= coincident)
            });
            if collapsed || local_min(&f, &topo, n, p) >= local_min(&f, &topo, n, here) {
                f.mesh.nodes[n] = p;
                f.on_triangle[n] = t;
                stats.surface_moves_kept += 1;
            }
        }
    }

    // 3. Optimisation of the nodes of poor hexes.
    let mut optimised = vec![false; n_nodes];
    for _ in 0..tolerance::OPTIMISE_PASSES {
        let sj: Vec<f64> = crate::quality::scaled_jacobians(&f.mesh);
        let mut flagged: Vec<usize> = sj
            .iter()
            .enumerate()
            .filter(|(_, &s)| s < tolerance::OPTIMISE_BELOW_SJ)
            .flat_map(|(h, _)| f.mesh.hexes[h].map(|n| n as usize))
            .collect();
        flagged.sort_unstable();
        flagged.dedup();
        if flagged.is_empty() {
            break;
        }
        let mut moves = 0;
        // Surface nodes: candidates along the tangent plane, projected in one batch.
        let surf: Vec<usize> = flagged.iter().copied().filter(|&n| f.is_surface(n)).collect();
        const DIRS: usize = 8;
        let cands: Vec<DVec3> = surf
            .par_iter()
            .flat_map_iter(|&n| {
                let p = f.mesh.nodes[n];
                let normal = solid.normal(f.on_triangle[n] as usize);
                let t1 = normal.any_orthonormal_vector();
                let t2 = normal.cross(t1);
                let l = shortest_edge(&f, &topo, n);
                let mut out = Vec::with_capacity(DIRS * 2);
                for s in [0.2, 0.05] {
                    for k in 0..DIRS {
                        let a = k as f64 * std::f64::consts::TAU / DIRS as f64;
                        out.push(p + (t1 * a.cos() + t2 * a.sin()) * (s * l));
                    }
                }
                out
            })
            .collect();
        let proj = query.closest_points(&cands)?;
        for (i, &n) in surf.iter().enumerate() {
            let mut best = local_min(&f, &topo, n, f.mesh.nodes[n]);
            let mut pick = None;
            for (p, t) in &proj[i * 2 * DIRS..(i + 1) * 2 * DIRS] {
                let v = local_min(&f, &topo, n, *p);
                if v > best {
                    best = v;
                    pick = Some((*p, *t));
                }
            }
            if let Some((p, t)) = pick {
                f.mesh.nodes[n] = p;
                f.on_triangle[n] = t;
                optimised[n] = true;
                moves += 1;
            }
        }
        // Free nodes: pattern search in space.
        let free: Vec<usize> = flagged.iter().copied().filter(|&n| !f.is_surface(n)).collect();
        for n in free {
            let mut p = f.mesh.nodes[n];
            let mut best = local_min(&f, &topo, n, p);
            let l = shortest_edge(&f, &topo, n);
            let nb = topo.neighbours(n);
            let centroid = nb.iter().map(|&m| f.mesh.nodes[m as usize]).sum::<DVec3>() / nb.len() as f64;
            let mut moved = false;
            for s in tolerance::OPTIMISE_STEPS {
                let step = s * l;
                for _ in 0..3 {
                    let dirs = [DVec3::X, -DVec3::X, DVec3::Y, -DVec3::Y, DVec3::Z, -DVec3::Z];
                    let mut pick = None;
                    let lap = centroid - p;
                    let lap_try = if lap.length() > 0.0 { Some(p + lap * (s * 2.0).min(1.0)) } else { None };
                    for q in dirs.iter().map(|d| p + *d * step).chain(lap_try) {
                        let v = local_min(&f, &topo, n, q);
                        if v > best {
                            best = v;
                            pick = Some(q);
                        }
                    }
                    match pick {
                        Some(q) => {
                            p = q;
                            moved = true;
                        }
                        None => break,
                    }
                }
            }
            if moved {
                f.mesh.nodes[n] = p;
                optimised[n] = true;
                moves += 1;
            }
        }
        stats.optimisation_moves += moves;
        if moves == 0 {
            break;
        }
    }
    stats.optimised_nodes = optimised.iter().filter(|&&o| o).count();
    Ok((f, stats))
}
