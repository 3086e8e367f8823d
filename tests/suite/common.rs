#![allow(dead_code)]
use hexsculpt::io::stl::{parse_stl, TriangleSoup};
use std::path::PathBuf;

pub fn fixture(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("fixtures").join(name)
}

pub fn soup(name: &str) -> TriangleSoup {
    parse_stl(&std::fs::read(fixture(name)).unwrap()).unwrap()
}

pub fn soup_of(tris: Vec<[glam::DVec3; 3]>) -> TriangleSoup {
    TriangleSoup { triangles: tris, lines: None, format: hexsculpt::io::stl::StlFormat::Binary }
}

/// Coordinates as an STL file holds them (single precision), as a user's file would give them.
pub fn as_stored(tris: Vec<[glam::DVec3; 3]>) -> TriangleSoup {
    soup_of(tris.into_iter().map(|t| t.map(|p| p.as_vec3().as_dvec3())).collect())
}

/// The generated gear (`cargo run --example shape_stl gear`), stored in single precision.
pub fn gear() -> TriangleSoup {
    as_stored(hexsculpt::shapes::gear(24, 44.0, 50.0, 12.0, 15.0))
}

/// Run `f` on a rayon pool of `n` threads.
pub fn with_threads<T: Send>(n: usize, f: impl FnOnce() -> T + Send) -> T {
    rayon::ThreadPoolBuilder::new().num_threads(n).build().unwrap().install(f)
}

/// Fixture `name` meshed at the default size (`Params::default()`), once per test run: several
/// subjects read featuretype's default-size mesh, each run of it costs seconds, and
/// `Params::default()` meshes the same whatever asks for it (validation changes no mesh).
pub fn default_mesh(name: &str) -> &'static hexsculpt::pipeline::RunOutput {
    use std::collections::BTreeMap;
    use std::sync::{Mutex, OnceLock};
    type Cell = &'static OnceLock<hexsculpt::pipeline::RunOutput>;
    static MESHES: Mutex<BTreeMap<String, Cell>> = Mutex::new(BTreeMap::new());
    let cell: Cell = *MESHES.lock().unwrap().entry(name.to_string()).or_insert_with(|| Box::leak(Box::default()));
    cell.get_or_init(|| {
        hexsculpt::pipeline::run(&soup(name), &hexsculpt::pipeline::Params::default(), &|_| {})
            .unwrap_or_else(|e| panic!("{name}: {e}"))
    })
}
