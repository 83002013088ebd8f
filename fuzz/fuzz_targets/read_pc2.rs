//! Arbitrary bytes as a .pc2 point cache: an error naming the file, or a cache; never a
//! panic and never an allocation the file's length does not justify.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let _ = dynmesh_io::pc2::parse_pc2(data, std::path::Path::new("fuzz.pc2"));
});
