//! Arbitrary bytes as a .mdd point cache: an error naming the file, or a cache; never a
//! panic and never an allocation the file's length does not justify.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let _ = dynmesh_io::mdd::parse_mdd(data, std::path::Path::new("fuzz.mdd"));
});
