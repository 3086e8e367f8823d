//! Compiles the CGAL bridge (`cpp/` and `src/cgal/bridge.rs`) with cxx-build.
//!
//! CGAL is header-only in Debian (libcgal-dev 5.5); its exact-arithmetic fallback links GMP, and
//! the oriented bounding box needs Eigen (libeigen3-dev). The C++ is always compiled with `-O2`
//! and without debug info: CGAL at `-O0` is 20x slower and compiles with twice the memory.
//! Only `cpp/` and the bridge file trigger a rebuild, so editing other Rust never recompiles CGAL.
use std::path::Path;

const CPP_FILES: &[&str] = &["cpp/surface_query.cc", "cpp/obb.cc", "cpp/self_intersect.cc"];
const HEADERS: &[&str] = &["cpp/surface_query.h", "cpp/cgal_kernel.h"];
const BRIDGE: &str = "src/cgal/bridge.rs";

fn find_include(rel: &str, dirs: &[&str]) -> Option<String> {
    dirs.iter().find(|d| Path::new(d).join(rel).exists()).map(|d| d.to_string())
}

fn main() {
    for f in CPP_FILES.iter().chain(HEADERS) {
        println!("cargo:rerun-if-changed={f}");
    }
    println!("cargo:rerun-if-changed={BRIDGE}");

    if find_include("CGAL/version.h", &["/usr/include", "/usr/local/include"]).is_none() {
        eprintln!(
            "error: CGAL headers not found (CGAL/version.h); install them with: apt-get install -y libcgal-dev libeigen3-dev"
        );
        std::process::exit(1);
    }
    let Some(eigen) = find_include("Eigen/Dense", &["/usr/include/eigen3", "/usr/local/include/eigen3"]) else {
        eprintln!(
            "error: Eigen headers not found (eigen3/Eigen/Dense); install them with: apt-get install -y libeigen3-dev"
        );
        std::process::exit(1);
    };

    cxx_build::bridge(BRIDGE)
        .files(CPP_FILES)
        .std("c++17")
        .opt_level(2)
        .debug(false)
        .include(eigen)
        .define("CGAL_EIGEN3_ENABLED", None)
        .flag("-frounding-math")
        .flag_if_supported("-Wno-unused-parameter")
        .warnings(false)
        .compile("hexsculpt_cgal");

    println!("cargo:rustc-link-lib=gmp");
    println!("cargo:rustc-link-lib=mpfr");
}
