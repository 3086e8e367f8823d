//! `cargo bench`: per-stage throughput and peak memory of a whole run at about a million hexes,
//! and the node classification on one core. Prints numbers; asserts nothing.
//!
//! Targets it reports against: classification >= 50 M nodes/s on one core; a 1M-hex run under
//! 10 s on 2 cores; <= 500 bytes of peak memory per hex.
use hexsculpt::cgal::SurfaceQuery;
use hexsculpt::grid::{classify, GridFrame};
use hexsculpt::io::stl::{StlFormat, TriangleSoup};
use hexsculpt::pipeline::{run, Params, Size};
use hexsculpt::{shapes, surface};
use std::time::Instant;

fn main() {
    let target: usize = std::env::var("HEXSCULPT_BENCH_HEXES").ok().and_then(|s| s.parse().ok()).unwrap_or(1_000_000);
    let soup = TriangleSoup { triangles: shapes::torus(2.0, 0.7, 192, 96), lines: None, format: StlFormat::Binary };

    // Classification alone, one thread, on a fine grid.
    let solid = surface::build_surface(&soup).unwrap();
    let query = SurfaceQuery::new(&solid.vertices, &solid.triangles, true).unwrap();
    let frame = GridFrame::axis_aligned(&solid.bbox, solid.bbox.extent().max_element() / 250.0).unwrap();
    let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
    let t = Instant::now();
    let classes = pool.install(|| classify(&solid, &frame, &query, false).unwrap());
    let secs = t.elapsed().as_secs_f64();
    println!(
        "classify (1 thread): {} nodes, {} cells in {:.3} s = {:.1} M nodes/s (incl. cell flags and {} centre queries)",
        frame.node_count(),
        frame.cell_count(),
        secs,
        frame.node_count() as f64 / secs / 1e6,
        classes.stats.centre_queries
    );
    drop(classes);

    // The whole run.
    let params = Params { size: Size::Cells(target), ..Params::default() };
    let t = Instant::now();
    let out = run(&soup, &params, &|line| eprintln!("{line}")).unwrap();
    let total = t.elapsed().as_secs_f64();
    let q = &out.report.quality;
    println!(
        "whole run, torus, {} threads: {} hexes, {} nodes in {:.2} s",
        rayon::current_num_threads(),
        q.hexes,
        q.nodes,
        total
    );
    for s in &out.report.stages {
        println!(
            "  {:<9} {:7.3} s  {:8.2} k hexes/s  peak so far {:6.1} MB",
            s.stage,
            s.seconds,
            q.hexes as f64 / s.seconds.max(1e-9) / 1e3,
            s.peak_memory as f64 / 1e6
        );
    }
    let peak = hexsculpt::pipeline::peak_memory();
    println!("peak memory: {:.1} MB = {:.0} bytes per hex", peak as f64 / 1e6, peak as f64 / q.hexes as f64);
    println!(
        "quality: min SJ {:.3}, mean {:.3}, inverted {}; smoothing optimised {} nodes",
        q.min_scaled_jacobian, q.mean_scaled_jacobian, q.inverted, out.report.smoothing.optimiser.optimised_nodes
    );
}
