//! Property tests over the whole pipeline below the default size (fixed seed, stated case counts).

use crate::common::*;
use glam::DVec3;
use hexsculpt::io::vtu::{write_vtu, VtuFields};
use hexsculpt::pipeline::{run, Params, RunOutput, Size};
use hexsculpt::shapes::{self, Tri};
use proptest::prelude::*;
use proptest::test_runner::{Config, RngAlgorithm, TestRng, TestRunner};

fn mesh_with(tris: Vec<Tri>, cells: usize, smooth: bool) -> RunOutput {
    run(&soup_of(tris), &Params { size: Size::Cells(cells), smooth, ..Params::default() }, &|_| {}).unwrap()
}

fn mesh(tris: Vec<Tri>, cells: usize) -> RunOutput {
    mesh_with(tris, cells, true)
}

/// The mesh as fitted, not smoothed: where only the grid and the hexes are asserted.
fn fitted(tris: Vec<Tri>, cells: usize) -> RunOutput {
    mesh_with(tris, cells, false)
}

fn runner(cases: u32) -> TestRunner {
    TestRunner::new_with_rng(
        Config { cases, failure_persistence: None, ..Config::default() },
        TestRng::from_seed(RngAlgorithm::ChaCha, &[7; 32]),
    )
}

fn motion() -> impl Strategy<Value = (f64, f64, f64, f64, [f64; 3])> {
    (-3.2f64..3.2, -3.2f64..3.2, -3.2f64..3.2, -4.0f64..4.0, prop::array::uniform3(-100.0f64..100.0))
}

/// 12 cases per part: rigid motion and a scale from 1e-4 to 1e4. Parts whose faces the grid can
/// all capture give the same hex count and the same (perfect) quality every time.
#[test]
fn rigid_motions_and_scales_change_nothing_on_capturable_parts() {
    for (name, part) in [("L-block", shapes::l_block()), ("stepped block", shapes::stepped_block())] {
        let base = mesh(part.clone(), 3000);
        runner(12)
            .run(&motion(), |(a, b, c, log_s, t)| {
                let s = 10f64.powf(log_s);
                let moved = shapes::transform(&part, shapes::rotation(a, b, c) * s, DVec3::from_array(t) * s);
                let out = mesh(moved, 3000);
                prop_assert_eq!(out.report.quality.hexes, base.report.quality.hexes, "{}", name);
                prop_assert!(
                    (out.report.quality.min_scaled_jacobian - base.report.quality.min_scaled_jacobian).abs() < 1e-9
                );
                prop_assert!(
                    (out.report.quality.mean_scaled_jacobian - base.report.quality.mean_scaled_jacobian).abs() < 1e-9
                );
                prop_assert!((out.report.volume_ratio - 1.0).abs() < 1e-6);
                Ok(())
            })
            .unwrap();
    }
}

/// 8 cases: on a CAD part with curved and slanted faces, the grid is the same after any rigid
/// motion (same planes, same dimensions). Grid nodes that lie on a curved or slanted face only to
/// round-off may fall either side of it, so the kept cells and the pillow layer may differ by a
/// few boundary cells (asserted within 2 %); the smoothing of the poor hexes is not stable under
/// round-off either, so quality is not asserted and the meshes are not smoothed.
#[test]
fn rigid_motions_keep_the_grid_of_a_cad_part() {
    let part = soup("featuretype.stl").triangles;
    let base = fitted(part.clone(), 3000);
    runner(8)
        .run(&motion(), |(a, b, c, _, t)| {
            let out = fitted(shapes::transform(&part, shapes::rotation(a, b, c), DVec3::from_array(t)), 3000);
            prop_assert_eq!(out.report.grid.cells, base.report.grid.cells);
            prop_assert_eq!(out.report.frame.planes, base.report.frame.planes);
            let (a, b) = (out.report.quality.hexes as f64, base.report.quality.hexes as f64);
            prop_assert!((a - b).abs() <= 0.02 * b, "{} vs {} hexes", a, b);
            Ok(())
        })
        .unwrap();
}

fn vtu_bytes(out: &RunOutput, path: &std::path::Path) -> Vec<u8> {
    let f = VtuFields {
        scaled_jacobian: &out.scaled_jacobian,
        region: &out.region,
        side_sets: &out.side_sets,
        node_sets: &out.node_sets,
    };
    write_vtu(path, &out.fitted.mesh, &f, &out.fitted.on_triangle).unwrap();
    std::fs::read(path).unwrap()
}

/// A part meshed at `cells` on one thread, as written: the file the thread, order and winding
/// cases must give. featuretype at 35,000 cells (at a few thousand its features are not resolved
/// and its smoothing takes longer) for threads; the bracket at 10,000 cells, where every step of
/// smoothing moves nodes, for the many cases of order and winding.
fn reference(name: &'static str, cells: usize) -> (Vec<Tri>, std::path::PathBuf, Vec<u8>) {
    let part = soup(name).triangles;
    let dir = std::env::temp_dir().join(format!("hexsculpt-prop-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let bytes = vtu_bytes(&with_threads(1, || mesh(part.clone(), cells)), &dir.join("ref.vtu"));
    (part, dir, bytes)
}

/// Two threads: the same file as on one.
#[test]
fn two_threads_give_a_byte_identical_file() {
    let cells = 35_000;
    let (part, dir, reference) = reference("featuretype.stl", cells);
    let two = vtu_bytes(&with_threads(2, || mesh(part.clone(), cells)), &dir.join("two.vtu"));
    assert!(two == reference, "two threads: different file");
}

/// 5 cases of any order of the triangles, any whole-shell winding, 1 or 2 threads: the same file
/// as on one thread.
#[test]
fn order_winding_and_threads_give_byte_identical_files() {
    let cells = 10_000;
    let (part, dir, reference) = reference("bracket_holes_fillet.stl", cells);
    runner(5)
        .run(&(any::<u64>(), any::<bool>(), 1usize..=2), |(seed, flip, threads)| {
            let mut tris = part.clone();
            let mut s = seed | 1;
            for i in (1..tris.len()).rev() {
                s ^= s << 13;
                s ^= s >> 7;
                s ^= s << 17;
                tris.swap(i, (s % (i as u64 + 1)) as usize);
            }
            if flip {
                tris.iter_mut().for_each(|t| t.swap(1, 2));
            }
            let out = with_threads(threads, || mesh(tris, cells));
            let bytes = vtu_bytes(&out, &dir.join(format!("case{seed}.vtu")));
            prop_assert!(bytes == reference, "seed {}, flip {}, {} threads: different file", seed, flip, threads);
            Ok(())
        })
        .unwrap();
}
