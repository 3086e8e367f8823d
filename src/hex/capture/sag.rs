//! Boundary nodes set off the surface by half the sag of their quads, after the follow stage.
//!
//! A boundary quad with its corners on a curved patch cuts the patch's chord: on a convex patch it
//! lies inside the solid by its sag (about `s² κ / 8` over a span `s`), on a concave one (a hole's
//! wall) outside it, and the Hausdorff distance is the sag of the widest quads. Set off the surface
//! by half that sag, away from the chord, the quad crosses the surface: its corners and its middle
//! are each half the sag away. Each quad's offset is read at its samples (edge and diagonal
//! midpoints, `follow::samples`): their signed distances to the surface along its normal, the
//! offset half-way between the farthest in and the farthest out (its corners count as on it). A
//! patch node takes the largest offset of its quads, along the surface normal; a curve node half
//! the farthest sag of its chords, towards the curve (in the plane of a planar patch beside it),
//! and on a tight fold, where its two patches' normals differ by less than
//! [`tolerance::Sag::smooth_curve_deg`], its quads' offset along their mean normal as well. Quads
//! in a plane, their nodes, and corners do not move.
//!
//! The offsets are at most [`tolerance::Sag::offset_max_rel_h`] of a cell, and no hex may go below
//! where it was or the mesh's minimum, whichever is lower, nor lose more than
//! [`tolerance::Follow::max_sj_loss`]: nodes of hexes that would are set off by half as much, a
//! quarter, then not at all; a node held so tries once more with the node under it (the one
//! interior node all its hexes have) moved as far, which keeps the outer layer's shape. Last, a
//! node held or cut short tries its full offset, half and a quarter (down to the share it has),
//! with the other free nodes of its hexes and those inside a planar patch (in its plane) placed
//! anew round it by a compass search on their hexes' smallest scaled Jacobian (each within
//! [`tolerance::Sag::offset_max_rel_h`] of where it stood, no edge made thinner than
//! [`tolerance::Smooth::thin_edge_rel_h`], no quad of a planar node's but the node's farther off
//! the surface, and the node's quads no farther off at their farthest). Hexes near the mesh's
//! minimum hold their nodes: at a re-entrant curve on a pocket floor the layer under the floor is a
//! tenth of a cell thick, and a curve node's move of 0.03 h along the floor tilts its hexes' short
//! edges from 0.313 to 0.296; with the floor's nodes beside it placed anew they keep.
//!
//! On round parts at the default size the Hausdorff distance fell by 35-45 %, on parts whose
//! farthest point is at a sharp feature by 10-25 %; no minimum fell. Evidence: fixtures
//! (docs/tolerances.md).
//!
//! Not guaranteed: that a node lies on the surface (by design each is off it by the largest
//! half-sag of its quads, 0.1 h at most; with [`crate::pipeline::Params::on_surface`] the stage
//! does not run), nor that the farthest place comes in: where hexes hold its nodes it stays.
use crate::cgal::CgalError;
use crate::hex::capture::follow::{keeps_hex, samples, SAMPLES};
use crate::hex::fit::Fitted;
use crate::hex::project::{Projector, Role};
use crate::hex::smooth::{shortest_edge, SweepOrder, Topology};
use crate::quality::{hex_points, scaled_jacobian, scaled_jacobians_of};
use crate::tolerance;
use glam::DVec3;

#[derive(Debug, Clone, Default, serde::Serialize)]
pub struct SagStats {
    /// Boundary nodes set off the surface.
    pub nodes: usize,
    /// Of `nodes`, those whose node under them moved as far.
    pub with_under: usize,
    /// Of `nodes`, those set off (held, or cut short, before) with the free and planar nodes of
    /// their hexes placed anew.
    pub with_round: usize,
    /// Nodes that would have moved but that their hexes held on the surface.
    pub held: usize,
    /// Curve nodes where the surface does not turn sharply (tight folds), set off along its
    /// normal by their quads' offset as well as towards their curve.
    pub on_smooth_curves: usize,
    /// The largest offset, in cells.
    pub largest_rel_h: f64,
}

/// The offset that halves a quad's sag, from the signed distances `d` of its samples to the
/// surface (positive where the surface lies outwards of them): half-way between the farthest in
/// and the farthest out, its corners (on the surface) counted.
fn halving(d: &[f64]) -> f64 {
    let (hi, lo) = d.iter().fold((0.0f64, 0.0f64), |(hi, lo), &x| (hi.max(x), lo.min(x)));
    0.5 * (hi + lo)
}

/// Does a quad lie in a plane: every corner on one planar patch, its curves or its corners?
fn in_plane(f: &Fitted, q: &[u32; 4], planar: &[bool]) -> bool {
    let on = |r: Role, k: u32| match r {
        Role::Patch(p) => p == k,
        Role::Curve(pair) => pair.contains(&k),
        Role::Corner(_) => true,
        _ => false,
    };
    let patch = q.iter().find_map(|&n| if let Role::Patch(p) = f.roles[n as usize] { Some(p) } else { None });
    patch.is_some_and(|k| planar[k as usize] && q.iter().all(|&n| on(f.roles[n as usize], k)))
}

/// Each boundary node's offset (see the module), or zero; and how many curve nodes, where the
/// surface does not turn sharply, take their quads' offset along its normal.
fn offsets(
    f: &Fitted,
    skin: &Skin,
    projector: &Projector,
    planar: &[bool],
    plane_normals: &[DVec3],
) -> Result<(Vec<DVec3>, usize), CgalError> {
    let quads = &skin.quads;
    let curved: Vec<usize> = (0..quads.len()).filter(|&k| !in_plane(f, &quads[k], planar)).collect();
    let (pts, hits) = skin.sampled(f, projector, &curved)?;
    let d: Vec<f64> = hits.iter().zip(&pts).map(|(&(c, t), &p)| (c - p).dot(projector.normal(t))).collect();
    // Patch nodes: the largest of their quads' offsets.
    let mut along_normal = vec![0.0f64; f.mesh.nodes.len()];
    for (&k, d) in curved.iter().zip(d.chunks(SAMPLES)) {
        let o = halving(d);
        for &n in quads[k].iter() {
            if o.abs() > along_normal[n as usize].abs() {
                along_normal[n as usize] = o;
            }
        }
    }
    // Curve nodes: their chords along the curve (each boundary edge once, from the quad that has
    // it in increasing order), the farthest from it.
    let mut chords: Vec<(usize, usize, [u32; 2])> = Vec::new();
    for q in quads {
        for k in 0..4 {
            let (a, b) = (q[k] as usize, q[(k + 1) % 4] as usize);
            let pair = match (f.roles[a], f.roles[b]) {
                (Role::Curve(p), Role::Curve(r)) if p == r => p,
                (Role::Curve(p), Role::Corner(_)) | (Role::Corner(_), Role::Curve(p)) => p,
                _ => continue,
            };
            if a < b {
                chords.push((a, b, pair));
            }
        }
    }
    let mids: Vec<(Role, DVec3)> =
        chords.iter().map(|&(a, b, pair)| (Role::Curve(pair), (f.mesh.nodes[a] + f.mesh.nodes[b]) * 0.5)).collect();
    let mut towards = vec![DVec3::ZERO; f.mesh.nodes.len()];
    for (&(a, b, _), ((c, _), (_, m))) in chords.iter().zip(projector.project(&mids)?.into_iter().zip(&mids)) {
        let v = (c - *m) * 0.5;
        for n in [a, b] {
            if v.length() > towards[n].length() {
                towards[n] = v;
            }
        }
    }
    // Curve nodes where the surface does not turn sharply (a tight fold's), with the mean normal
    // of their two patches there.
    let cos_max = tolerance::SAG.smooth_curve_deg.to_radians().cos();
    let curve_nodes: Vec<(usize, [u32; 2])> = (0..f.mesh.nodes.len())
        .filter_map(|n| if let Role::Curve(pair) = f.roles[n] { Some((n, pair)) } else { None })
        .filter(|&(_, pair)| pair[0] != pair[1] && pair.iter().all(|&k| !planar[k as usize]))
        .collect();
    let sides: Vec<(Role, DVec3)> =
        curve_nodes.iter().flat_map(|&(n, pair)| pair.map(|k| (Role::Patch(k), f.mesh.nodes[n]))).collect();
    let mut smooth_normal = vec![DVec3::ZERO; f.mesh.nodes.len()];
    for (&(n, _), hits) in curve_nodes.iter().zip(projector.project(&sides)?.chunks(2)) {
        if hits.iter().all(|&(_, t)| t != u32::MAX) {
            let (a, b) = (projector.normal(hits[0].1), projector.normal(hits[1].1));
            if a.dot(b) >= cos_max {
                smooth_normal[n] = (a + b).normalize_or_zero();
            }
        }
    }
    let on_smooth =
        (0..f.mesh.nodes.len()).filter(|&n| smooth_normal[n] != DVec3::ZERO && along_normal[n] != 0.0).count();
    let cap = tolerance::SAG.offset_max_rel_h * f.h;
    let v = (0..f.mesh.nodes.len())
        .map(|n| {
            let v = match f.roles[n] {
                Role::Patch(k) if planar[k as usize] => DVec3::ZERO,
                Role::Patch(_) | Role::Surface if f.on_triangle[n] != u32::MAX => {
                    projector.normal(f.on_triangle[n]) * along_normal[n]
                }
                Role::Curve(_) if smooth_normal[n] != DVec3::ZERO => towards[n] + smooth_normal[n] * along_normal[n],
                Role::Curve(pair) => pair.iter().filter(|&&k| planar[k as usize]).fold(towards[n], |v, &k| {
                    let m = plane_normals[k as usize];
                    v - m * v.dot(m)
                }),
                _ => DVec3::ZERO,
            };
            if v.length() > cap {
                v * (cap / v.length())
            } else {
                v
            }
        })
        .collect();
    Ok((v, on_smooth))
}

/// Set the boundary nodes off the surface by half the sag of their quads (see the module);
/// `planar` and `plane_normals` per patch (normals in the mesh's frame).
pub fn offset(
    mut f: Fitted,
    projector: &Projector,
    planar: &[bool],
    plane_normals: &[DVec3],
) -> Result<(Fitted, SagStats), CgalError> {
    let mut stats = SagStats::default();
    let skin = Skin::of(&f);
    let (wanted, on_smooth) = offsets(&f, &skin, projector, planar, plane_normals)?;
    stats.on_smooth_curves = on_smooth;
    // Offsets below the length at which two corners count as one are not worth a move.
    let moved: Vec<(usize, DVec3)> = wanted
        .iter()
        .enumerate()
        .filter(|(_, v)| v.length() > tolerance::SMOOTH.min_edge_rel_h * f.h)
        .map(|(n, &v)| (n, v))
        .collect();
    if moved.is_empty() {
        return Ok((f, stats));
    }
    let before: Vec<f64> = (0..f.mesh.hexes.len()).map(|h| scaled_jacobian(&hex_points(&f.mesh, h))).collect();
    let floor = before.iter().copied().fold(f64::INFINITY, f64::min);
    let topo = Topology::of(&f, SweepOrder::Forward, vec![true; f.mesh.nodes.len()]);
    let origin = f.mesh.nodes.clone();
    let keep = Keep { topo: &topo, origin: &origin, before: &before, floor };
    let start: Vec<DVec3> = moved.iter().map(|&(n, _)| f.mesh.nodes[n]).collect();
    // All at once, then those of failing hexes by less, until none fail: each round looks at the
    // mesh as the last one left it, in node order.
    let mut scale = vec![1.0f64; moved.len()];
    for &cut in tolerance::SAG.offset_cuts.iter().chain(std::iter::once(&0.0)) {
        for (i, &(n, v)) in moved.iter().enumerate() {
            f.mesh.nodes[n] = start[i] + v * scale[i];
        }
        let failing: Vec<usize> = (0..moved.len()).filter(|&i| scale[i] > 0.0 && keep.fails(&f, moved[i].0)).collect();
        if failing.is_empty() {
            break;
        }
        failing.into_iter().for_each(|i| scale[i] *= cut);
    }
    for (i, &(n, v)) in moved.iter().enumerate() {
        f.mesh.nodes[n] = start[i] + v * scale[i];
    }
    // Scaling others down may leave a hex failing still: its nodes go back, until none is left.
    loop {
        let back: Vec<usize> = (0..moved.len()).filter(|&i| scale[i] > 0.0 && keep.fails(&f, moved[i].0)).collect();
        if back.is_empty() {
            break;
        }
        for i in back {
            scale[i] = 0.0;
            f.mesh.nodes[moved[i].0] = start[i];
        }
    }
    // Held nodes try once more with the node under them moved as far.
    for (i, &(n, v)) in moved.iter().enumerate() {
        if scale[i] > 0.0 {
            continue;
        }
        let Some(u) = under(&f, topo.hexes(n), n) else { continue };
        let (at_n, at_u) = (f.mesh.nodes[n], f.mesh.nodes[u]);
        f.mesh.nodes[n] = at_n + v;
        f.mesh.nodes[u] = at_u + v;
        if keep.fails(&f, n) || keep.fails(&f, u) {
            f.mesh.nodes[n] = at_n;
            f.mesh.nodes[u] = at_u;
        } else {
            scale[i] = 1.0;
            stats.with_under += 1;
        }
    }
    // Nodes held or cut short try last with the other nodes of their hexes placed anew round
    // them: at their full offset, then by the same shares as before, down to the one they have.
    for (i, &(n, v)) in moved.iter().enumerate() {
        let mut share = 1.0;
        for cut in std::iter::once(1.0).chain(tolerance::SAG.offset_cuts) {
            share *= cut;
            if share <= scale[i] {
                break;
            }
            if placed_round(&mut f, &keep, &skin, projector, (planar, plane_normals), n, start[i] + v * share)? {
                scale[i] = share;
                stats.with_round += 1;
                break;
            }
        }
    }
    for (i, &(_, v)) in moved.iter().enumerate() {
        if scale[i] > 0.0 {
            stats.nodes += 1;
            stats.largest_rel_h = stats.largest_rel_h.max(v.length() * scale[i] / f.h);
        } else {
            stats.held += 1;
        }
    }
    Ok((f, stats))
}

/// What a move must keep: no hex below [`keeps_hex`] against its value before the offsets.
struct Keep<'a> {
    topo: &'a Topology,
    /// Where each node stood before the offsets.
    origin: &'a [DVec3],
    before: &'a [f64],
    floor: f64,
}

impl Keep<'_> {
    /// Does a hex of node `n` fail to keep?
    fn fails(&self, f: &Fitted, n: usize) -> bool {
        self.topo.hexes(n).iter().any(|&h| !self.keeps(h as usize, scaled_jacobian(&hex_points(&f.mesh, h as usize))))
    }

    fn keeps(&self, h: usize, now: f64) -> bool {
        keeps_hex(self.before[h], now, self.floor)
    }
}

/// Sample points, and their nearest points on the surface with the triangles they lie on.
type Sampled = (Vec<DVec3>, Vec<(DVec3, u32)>);

/// The boundary quads, and each node's.
struct Skin {
    quads: Vec<[u32; 4]>,
    of: Vec<Vec<usize>>,
}

impl Skin {
    fn of(f: &Fitted) -> Skin {
        let quads = f.mesh.boundary_quads();
        let mut of = vec![Vec::new(); f.mesh.nodes.len()];
        for (k, q) in quads.iter().enumerate() {
            q.iter().for_each(|&m| of[m as usize].push(k));
        }
        Skin { quads, of }
    }

    /// The samples of quads `qs` (`follow::samples`, [`SAMPLES`] each in turn), and their nearest
    /// points on the surface with the triangles they lie on.
    fn sampled(&self, f: &Fitted, projector: &Projector, qs: &[usize]) -> Result<Sampled, CgalError> {
        let pts: Vec<DVec3> =
            qs.iter().flat_map(|&k| samples(&self.quads[k].map(|m| f.mesh.nodes[m as usize]))).collect();
        let asked: Vec<(Role, DVec3)> = pts.iter().map(|&p| (Role::Surface, p)).collect();
        let hits = projector.project(&asked)?;
        Ok((pts, hits))
    }

    /// The farthest of each of quads `qs`' samples from the surface.
    fn farthest(&self, f: &Fitted, projector: &Projector, qs: &[usize]) -> Result<Vec<f64>, CgalError> {
        let (pts, hits) = self.sampled(f, projector, qs)?;
        let d: Vec<f64> = hits.iter().zip(&pts).map(|(&(c, _), &p)| (c - p).length()).collect();
        Ok(d.chunks(SAMPLES).map(|d| d.iter().copied().fold(0.0, f64::max)).collect())
    }
}

/// Node `n` moved to `to`, the free nodes of its hexes and those inside a planar patch (in their
/// plane) placed anew round it by [`place_anew`]: kept if every hex of theirs keeps, no quad of
/// the planar nodes but `n`'s comes farther off the surface (a node slid over its patch's rim)
/// and `n`'s quads are no farther off at their farthest; otherwise all go back. `planes`: which
/// patches are planar, and their normals.
fn placed_round(
    f: &mut Fitted,
    keep: &Keep,
    skin: &Skin,
    projector: &Projector,
    planes: (&[bool], &[DVec3]),
    n: usize,
    to: DVec3,
) -> Result<bool, CgalError> {
    let mut round: Vec<usize> =
        keep.topo.hexes(n).iter().flat_map(|&h| f.mesh.hexes[h as usize]).map(|m| m as usize).collect();
    round.sort_unstable();
    round.dedup();
    let round: Vec<(usize, Vec<DVec3>)> =
        round.into_iter().filter(|&m| m != n).filter_map(|m| Some((m, directions(f, m, planes)?))).collect();
    let mut beside: Vec<usize> = round
        .iter()
        .filter(|&&(m, _)| !f.roles[m].is_free())
        .flat_map(|&(m, _)| skin.of[m].iter().copied())
        .filter(|&q| !skin.quads[q].contains(&(n as u32)))
        .collect();
    beside.sort_unstable();
    beside.dedup();
    let off = skin.farthest(f, projector, &beside)?;
    let own = &skin.of[n];
    let farthest_own = |f: &Fitted| -> Result<f64, CgalError> {
        Ok(skin.farthest(f, projector, own)?.into_iter().fold(0.0, f64::max))
    };
    let own_before = farthest_own(f)?;
    let at: Vec<DVec3> = std::iter::once(n).chain(round.iter().map(|&(m, _)| m)).map(|m| f.mesh.nodes[m]).collect();
    f.mesh.nodes[n] = to;
    for _ in 0..tolerance::SAG.place_passes {
        for (m, dirs) in &round {
            place_anew(f, keep, *m, dirs);
        }
    }
    // Nearer or farther by less than the length at which two corners count as one is no change.
    let slack = tolerance::SMOOTH.min_edge_rel_h * f.h;
    let kept = !keep.fails(f, n)
        && !round.iter().any(|&(m, _)| keep.fails(f, m))
        && skin.farthest(f, projector, &beside)?.iter().zip(&off).all(|(&now, &was)| now <= was + slack)
        && farthest_own(f)? <= own_before + slack;
    if !kept {
        std::iter::once(n).chain(round.iter().map(|&(m, _)| m)).zip(at).for_each(|(m, p)| f.mesh.nodes[m] = p);
    }
    Ok(kept)
}

/// The directions node `m` may be placed anew along: any for a free node, in its plane for a
/// node inside a planar patch; none for others.
fn directions(f: &Fitted, m: usize, (planar, normals): (&[bool], &[DVec3])) -> Option<Vec<DVec3>> {
    match f.roles[m] {
        Role::Free => Some(vec![DVec3::X, DVec3::NEG_X, DVec3::Y, DVec3::NEG_Y, DVec3::Z, DVec3::NEG_Z]),
        Role::Patch(k) if planar[k as usize] => {
            let (a, b) = normals[k as usize].any_orthonormal_pair();
            Some(vec![a, -a, b, -b])
        }
        _ => None,
    }
}

/// Compass search for node `m` along `dirs`, at steps of [`tolerance::Smooth::optimise_steps`] of
/// [`tolerance::Sag::place_step_rel_h`] `h`, for the largest smallest scaled Jacobian of its hexes:
/// no hex of its that keeps may come to fail `keep`, and no edge of its come shorter than
/// [`tolerance::Smooth::thin_edge_rel_h`] `h` (or than it was, if shorter); nor may the node go
/// farther than [`tolerance::Sag::offset_max_rel_h`] `h` from where it stood before the offsets.
fn place_anew(f: &mut Fitted, keep: &Keep, m: usize, dirs: &[DVec3]) {
    let from = keep.origin[m];
    let hexes = keep.topo.hexes(m);
    let values = |f: &Fitted| scaled_jacobians_of(&f.mesh, hexes);
    let mut now = values(f);
    let mut best = now.iter().copied().fold(f64::INFINITY, f64::min);
    let shortest = shortest_edge(f, keep.topo, m).min(tolerance::SMOOTH.thin_edge_rel_h * f.h);
    let reach = tolerance::SAG.offset_max_rel_h * f.h;
    for s in tolerance::SMOOTH.optimise_steps {
        let step = s * tolerance::SAG.place_step_rel_h * f.h;
        loop {
            let p = f.mesh.nodes[m];
            let mut pick = None;
            for d in dirs {
                f.mesh.nodes[m] = p + *d * step;
                if (f.mesh.nodes[m] - from).length() > reach {
                    continue;
                }
                let v = values(f);
                let w = v.iter().copied().fold(f64::INFINITY, f64::min);
                let kept =
                    hexes.iter().zip(v.iter().zip(&now)).all(|(&h, (&v, &was))| v >= was || keep.keeps(h as usize, v));
                if w > best + tolerance::SMOOTH.optimise_min_gain && kept && shortest_edge(f, keep.topo, m) >= shortest
                {
                    best = w;
                    pick = Some((f.mesh.nodes[m], v));
                }
            }
            match pick {
                Some((q, v)) => {
                    f.mesh.nodes[m] = q;
                    now = v;
                }
                None => {
                    f.mesh.nodes[m] = p;
                    break;
                }
            }
        }
    }
}

/// The one free node all of `hexes` (node `n`'s) have besides `n`, if there is one. Unlike
/// `follow::under` it is read from the hexes alone, edge or no edge to `n`; the two pick a
/// different node, or one of them none, at a few nodes (4 of 40,000 on one part).
fn under(f: &Fitted, hexes: &[u32], n: usize) -> Option<usize> {
    let (first, rest) = hexes.split_first()?;
    let mut common: Vec<u32> = f.mesh.hexes[*first as usize].to_vec();
    for &h in rest {
        common.retain(|m| f.mesh.hexes[h as usize].contains(m));
    }
    let mut free = common.into_iter().map(|m| m as usize).filter(|&m| m != n && f.roles[m].is_free());
    match (free.next(), free.next()) {
        (Some(u), None) => Some(u),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_quads_offset_halves_its_sag_either_way() {
        let near = |a: f64, b: f64| (a - b).abs() < 1e-15;
        // Samples 0.02 inside a convex patch (the surface outwards of them): out by 0.01.
        assert!(near(halving(&[0.02, 0.0, 0.02, 0.0, 0.02, 0.02]), 0.01));
        // Outside a concave one: in by as much.
        assert!(near(halving(&[-0.02, 0.0, -0.01, 0.0, -0.02, -0.02]), -0.01));
        // Samples either side of the surface: half-way between the farthest of each side.
        assert!(near(halving(&[0.03, -0.01, 0.0, 0.0, 0.0, 0.0]), 0.01));
        // On the surface: no offset.
        assert_eq!(halving(&[0.0; 6]), 0.0);
    }
}
