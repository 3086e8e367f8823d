//! The STL reader on arbitrary bytes: an error or a soup of finite triangles, never a panic.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(soup) = hexsculpt::io::stl::parse_stl(data) {
        assert!(soup.triangles.iter().flatten().all(|p| p.is_finite()));
    }
});
