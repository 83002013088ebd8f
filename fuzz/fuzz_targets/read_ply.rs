//! Arbitrary bytes as a .ply file: an error naming the file, or a mesh; never a panic.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let _ = dynmesh_io::ply::parse_ply(data, std::path::Path::new("fuzz.ply"));
});
