//! Arbitrary bytes as a .glb/.gltf file: summarised and one clip baked, or an error
//! naming the file; never a panic.
#![no_main]

use dynmesh_io::gltf::{bake, summary, BakeOptions, GltfFile};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let path = std::path::Path::new("fuzz.glb");
    let Ok(file) = GltfFile::from_bytes(data, path) else {
        return;
    };
    let _ = summary(&file);
    // three explicit frames keep each execution small (the frame count a clip's key
    // times ask for is bounded separately, by MAX_BAKED_FRAMES and an 8 GiB cap)
    let opts = BakeOptions {
        times: Some(vec![0.0, 0.37, 1.0]),
        threads: 1,
        ..BakeOptions::default()
    };
    let _ = bake(&file, &opts);
});
