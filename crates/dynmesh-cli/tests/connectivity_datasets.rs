//! Connectivity bits per triangle on every per-frame shared sequence (bitstream v3's
//! `conn_coding = 2` and v2's `conn_coding = 1` against v1's varints), and the issue 7
//! targets on cow, dance and chicken, Draco's included. Heavy: runs in release builds
//! (`cargo test --release`). Prints the table of `docs/results/connectivity.md` with
//! `-- --nocapture`.

mod common;

use dynmesh::{
    decode, encode_with_stats, ConnectivityCoding, DecodeOptions, EncodeOptions, Quantisation,
    Sequence, TopologyReport,
};
use dynmesh_io::{read_sequence, ReadOptions};

struct Row {
    name: &'static str,
    triangles: usize,
    v1: usize,
    order: usize,
    structure: usize,
    reorder: usize,
    fallback: usize,
    order3: usize,
    structure3: usize,
    reorder3: usize,
}

fn first_frame(seq: &Sequence) -> Sequence {
    Sequence::new(
        seq.vertex_count(),
        seq.connectivity().clone(),
        seq.frame(0).to_vec(),
    )
    .unwrap()
}

fn measure(name: &'static str, seq: &Sequence) -> Row {
    let one = first_frame(seq);
    let conn = |connectivity, reorder| {
        let options = EncodeOptions {
            quantisation: Quantisation::Bits(12),
            connectivity,
            reorder,
            ..EncodeOptions::default()
        };
        let (bytes, stats) = encode_with_stats(&one, &options).unwrap();
        let back = decode(&bytes, &DecodeOptions::default()).unwrap();
        if !reorder {
            assert_eq!(back.connectivity(), seq.connectivity(), "{name}");
        }
        stats
    };
    let v1 = conn(ConnectivityCoding::Simple, false);
    let v2 = conn(ConnectivityCoding::Compressed, false);
    let re = conn(ConnectivityCoding::Compressed, true);
    assert_eq!(v2.connectivity, ConnectivityCoding::Compressed, "{name}");
    let v3 = conn(ConnectivityCoding::Degree, false);
    let re3 = conn(ConnectivityCoding::Degree, true);
    assert_eq!(v3.connectivity, ConnectivityCoding::Degree, "{name}");
    Row {
        name,
        triangles: seq.connectivity().triangle_count(),
        v1: v1.bytes_connectivity,
        order: v2.bytes_connectivity_order,
        structure: v2.bytes_connectivity - v2.bytes_connectivity_order,
        reorder: re.bytes_connectivity,
        fallback: v2.connectivity_fallback_faces,
        order3: v3.bytes_connectivity_order,
        structure3: v3.bytes_connectivity - v3.bytes_connectivity_order,
        reorder3: re3.bytes_connectivity,
    }
}

/// Draco's edgebreaker (DracoPy 2.2.0, `bench/draco_connectivity.py`, bits per
/// triangle): frame 0 coded as a mesh with 1-bit positions at compression level 7, and
/// that figure minus the same points coded as a point cloud (the estimate of its
/// connectivity alone). From `docs/results/connectivity.md`.
const DRACO: &[(&str, f64, f64)] = &[
    ("chicken_crossing", 1.90, 1.62),
    ("cow_elastic_cowheavy", 1.25, 0.98),
    ("dance_briceno", 0.42, 0.31),
];

fn bpt(bytes: usize, tris: usize) -> f64 {
    bytes as f64 * 8.0 / tris.max(1) as f64
}

#[test]
fn connectivity_bits_per_triangle() {
    if !common::heavy_tests_enabled("connectivity_bits_per_triangle") {
        return;
    }
    println!("| mesh | V | triangles | components | boundary edges | fallback faces | v1 varints | v2, order restored | v2 without the order section | v2 `--reorder` | v3, order restored | v3 without the order section | v3 `--reorder` |");
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    for &(name, rel) in common::SEQUENCES {
        let Some(path) = common::dataset(rel) else {
            continue;
        };
        let seq = read_sequence(&path, &ReadOptions::default()).unwrap();
        let r = measure(name, &seq);
        let topo = TopologyReport::compute(seq.connectivity(), seq.vertex_count());
        println!(
            "| {} | {} | {} | {} | {} | {} | {:.2} | {:.2} | {:.3} | {:.3} | {:.2} | {:.3} | {:.3} |",
            r.name,
            seq.vertex_count(),
            r.triangles,
            topo.components,
            topo.boundary_edges,
            r.fallback,
            bpt(r.v1, r.triangles),
            bpt(r.structure + r.order, r.triangles),
            bpt(r.structure, r.triangles),
            bpt(r.reorder, r.triangles),
            bpt(r.structure3 + r.order3, r.triangles),
            bpt(r.structure3, r.triangles),
            bpt(r.reorder3, r.triangles),
        );
        let target = match name {
            "cow_elastic_cowheavy" | "dance_briceno" => Some(2.0),
            "chicken_crossing" => Some(2.5),
            _ => None,
        };
        if let Some(t) = target {
            let got = bpt(r.structure, r.triangles);
            assert!(got <= t, "{name}: {got:.3} bits per triangle > {t}");
            let got = bpt(r.reorder, r.triangles);
            assert!(got <= t, "{name} reorder: {got:.3} bits per triangle > {t}");
        }
        // conn_coding 2 is at least as small as conn_coding 1 everywhere
        assert!(r.structure3 <= r.structure, "{name}: v3 larger than v2");
        assert!(r.reorder3 <= r.reorder, "{name} reorder: v3 larger than v2");
        assert!(
            r.structure3 + r.order3 <= r.structure + r.order,
            "{name} order restored: v3 larger than v2"
        );
        if let Some(&(_, mesh, _)) = DRACO.iter().find(|d| d.0 == name) {
            // below Draco's mesh figure by at least 10%, with the order restored or not
            let got = bpt(r.reorder3, r.triangles);
            assert!(
                got <= 0.9 * mesh,
                "{name} reorder: {got:.3} bits per triangle, Draco {mesh}"
            );
            let got = bpt(r.structure3, r.triangles);
            assert!(
                got <= 0.9 * mesh,
                "{name}: {got:.3} bits per triangle without the order section, Draco {mesh}"
            );
        }
    }
}
