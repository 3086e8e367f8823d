//! A self-contained HTML page beside the JSON report: the scaled-Jacobian histogram against the
//! 0.2 / 0.3 / 0.5 thresholds, the stage times, and a view of the boundary coloured by quality
//! with the worst hexes marked. Someone should see in five seconds whether the mesh is good.
use crate::hex::HexMesh;
use crate::pipeline::RunReport;
use glam::DVec3;
use std::fmt::Write as _;
use std::path::Path;

/// Colour of a scaled Jacobian: red below 0.2, orange below 0.3, yellow below 0.5, then green.
fn colour(sj: f64) -> &'static str {
    if sj <= 0.0 {
        "#7f0000"
    } else if sj < 0.2 {
        "#e31a1c"
    } else if sj < 0.3 {
        "#fd8d3c"
    } else if sj < 0.5 {
        "#fecc5c"
    } else if sj < 0.8 {
        "#a1d99b"
    } else {
        "#31a354"
    }
}

fn histogram(r: &RunReport) -> String {
    let q = &r.quality;
    let (w, h, pad) = (520.0, 200.0, 30.0);
    let max = q.histogram.iter().copied().max().unwrap_or(1).max(q.inverted).max(1) as f64;
    let mut s = format!(
        r#"<svg width="{}" height="{}" xmlns="http://www.w3.org/2000/svg" font-size="11">"#,
        w + 2.0 * pad,
        h + 2.0 * pad
    );
    let bw = w / 11.0;
    let bars = std::iter::once((q.inverted, "#7f0000", "≤0".to_string())).chain(
        q.histogram
            .iter()
            .enumerate()
            .map(|(i, &c)| (c, colour(i as f64 / 10.0 + 0.05), format!("{:.1}", i as f64 / 10.0))),
    );
    for (i, (count, c, label)) in bars.enumerate() {
        let bh = if count > 0 { (count as f64).ln_1p() / max.ln_1p() * h } else { 0.0 };
        let x = pad + i as f64 * bw;
        let _ = write!(
            s,
            r#"<rect x="{x:.1}" y="{:.1}" width="{:.1}" height="{bh:.1}" fill="{c}"><title>{count}</title></rect>"#,
            pad + h - bh,
            bw - 2.0
        );
        let _ = write!(
            s,
            r#"<text x="{:.1}" y="{:.1}">{label}</text><text x="{:.1}" y="{:.1}" font-size="9">{count}</text>"#,
            x + 2.0,
            pad + h + 14.0,
            x + 2.0,
            pad + h - bh - 3.0
        );
    }
    for t in [0.2, 0.3, 0.5] {
        let x = pad + (1.0 + t * 10.0) * bw;
        let _ = write!(
            s,
            r#"<line x1="{x:.1}" y1="{pad}" x2="{x:.1}" y2="{:.1}" stroke="black" stroke-dasharray="4 3"/><text x="{:.1}" y="{:.1}">{t}</text>"#,
            pad + h,
            x + 2.0,
            pad - 4.0
        );
    }
    s + "</svg>"
}

/// The boundary in an isometric view, faces drawn back to front, coloured by their hex.
fn boundary_view(mesh: &HexMesh, sj: &[f64], worst: &[usize]) -> String {
    let faces = mesh.boundary_faces();
    let (right, up) = (DVec3::new(1.0, -1.0, 0.0).normalize(), DVec3::new(-1.0, -1.0, 2.0).normalize());
    let view = right.cross(up);
    let mut polys: Vec<(f64, String)> = Vec::with_capacity(faces.len());
    let (mut lo, mut hi) = (glam::DVec2::splat(f64::INFINITY), glam::DVec2::splat(f64::NEG_INFINITY));
    let project = |p: DVec3| glam::DVec2::new(p.dot(right), -p.dot(up));
    for p in &mesh.nodes {
        let q = project(*p);
        lo = lo.min(q);
        hi = hi.max(q);
    }
    let size = 600.0;
    let scale = size / (hi - lo).max_element().max(f64::MIN_POSITIVE);
    let to_px = |p: DVec3| (project(p) - lo) * scale + glam::DVec2::splat(10.0);
    for &(h, f) in &faces {
        let q = mesh.face_nodes(h as usize, f as usize).map(|n| mesh.nodes[n as usize]);
        let n = (q[2] - q[0]).cross(q[3] - q[1]);
        if n.dot(view) >= 0.0 {
            continue; // facing away
        }
        let depth = (q[0] + q[1] + q[2] + q[3]).dot(view);
        let pts: Vec<String> = q
            .iter()
            .map(|p| {
                let v = to_px(*p);
                format!("{:.1},{:.1}", v.x, v.y)
            })
            .collect();
        polys.push((depth, format!(r#"<polygon points="{}" fill="{}"/>"#, pts.join(" "), colour(sj[h as usize]))));
    }
    polys.sort_by(|a, b| b.0.total_cmp(&a.0));
    let mut s = format!(
        r#"<svg width="{}" height="{}" xmlns="http://www.w3.org/2000/svg" stroke="gray" stroke-width="0.2">"#,
        size + 20.0,
        size + 20.0
    );
    for (_, p) in polys {
        s += &p;
    }
    for (k, &h) in worst.iter().enumerate() {
        let c = mesh.hexes[h].iter().map(|&n| mesh.nodes[n as usize]).sum::<DVec3>() / 8.0;
        let v = to_px(c);
        let _ = write!(
            s,
            r#"<circle cx="{:.1}" cy="{:.1}" r="7" fill="none" stroke="black" stroke-width="2"/><text x="{:.1}" y="{:.1}" font-size="11" stroke="none">{}</text>"#,
            v.x,
            v.y,
            v.x + 8.0,
            v.y - 8.0,
            k + 1
        );
    }
    s + "</svg>"
}

pub fn write_html(path: &Path, report: &RunReport, mesh: &HexMesh, sj: &[f64]) -> std::io::Result<()> {
    let q = &report.quality;
    let verdict = if report.valid() && q.min_scaled_jacobian >= crate::tolerance::MEASURE.bar_sj {
        ("#31a354", "valid mesh, minimum scaled Jacobian ≥ 0.3")
    } else if report.valid() {
        ("#fd8d3c", "valid mesh, but some hexes are below 0.3")
    } else {
        ("#e31a1c", "NOT a valid analysis mesh: inverted hexes, coincident or hanging nodes")
    };
    let mut stages = String::new();
    for t in &report.stages {
        let _ = write!(
            stages,
            "<tr><td>{}</td><td>{:.3} s</td><td>{:.0} MB</td></tr>",
            t.stage,
            t.seconds,
            t.peak_memory as f64 / 1e6
        );
    }
    let mut worst = String::new();
    for (k, w) in q.worst.iter().enumerate() {
        let _ = write!(
            worst,
            "<tr><td>{}</td><td>{}</td><td>{:.3}</td><td>({:.4}, {:.4}, {:.4})</td></tr>",
            k + 1,
            w.hex,
            w.scaled_jacobian,
            w.centre[0],
            w.centre[1],
            w.centre[2]
        );
    }
    let marked: Vec<usize> = q.worst.iter().take(5).map(|w| w.hex).collect();
    let page = format!(
        r#"<!DOCTYPE html><html><head><meta charset="utf-8"><title>hexsculpt quality report</title>
<style>body{{font-family:sans-serif;margin:2em}} td{{padding:2px 10px}} .v{{padding:8px;color:white;background:{vc}}}</style></head><body>
<h1>hexsculpt {ver}: quality report</h1>
<p class="v">{vt}</p>
<p>{hexes} hexes, {nodes} nodes; scaled Jacobian min {min:.3}, mean {mean:.3}; below 0.2: {b2}; below 0.3: {b3}; inverted: {inv}; coincident node pairs: {coin}; hanging nodes: {hang}; shortest edge {se:.3} h; slivers (an edge under {slh} h): {sl}.<br>
Volume {vol:.6} vs solid {svol:.6}; Hausdorff distance {hd:.4} ({hdr:.3} % of the diagonal); cell size {h:.6}; {total:.2} s.</p>
<h2>Scaled Jacobian (log scale; dashed: 0.2, 0.3, 0.5)</h2>{hist}
<h2>Boundary, coloured by the quality of its hex (the 5 worst circled)</h2>{view}
<h2>Worst hexes</h2><table><tr><th>#</th><th>hex</th><th>SJ</th><th>centre</th></tr>{worst}</table>
<h2>Stages</h2><table><tr><th>stage</th><th>time</th><th>peak memory</th></tr>{stages}</table>
</body></html>
"#,
        vc = verdict.0,
        vt = verdict.1,
        ver = report.hexsculpt_version,
        hexes = q.hexes,
        nodes = q.nodes,
        min = q.min_scaled_jacobian,
        mean = q.mean_scaled_jacobian,
        b2 = q.below_0_2,
        b3 = q.below_0_3,
        inv = q.inverted,
        coin = q.coincident_node_pairs,
        hang = q.hanging_nodes,
        se = q.shortest_edge_rel_h,
        sl = q.slivers,
        slh = crate::tolerance::MEASURE.sliver_edge_rel_h,
        vol = q.mesh_volume,
        svol = report.surface.volume,
        hd = report.fidelity.hausdorff,
        hdr = 100.0 * report.fidelity.hausdorff_rel,
        h = report.grid.cell_size,
        total = report.total_seconds,
        hist = histogram(report),
        view = boundary_view(mesh, sj, &marked),
    );
    crate::io::atomic::write_atomic(path, |w| w.write_all(page.as_bytes()))
}
