//! Connectivity bits per triangle on every per-frame shared sequence (the compressed
//! coding with degree-driven contexts, with the input order restored and with
//! `--reorder`, against the simple varint listing), and the issue 7 targets on cow,
//! dance and chicken, Draco's included. Heavy: runs in release builds (`cargo test
//! --release`). Prints the table of `docs/results/connectivity.md` with `-- --nocapture`.

mod common;

use dynmesh::{
    decode, Connectivity, ConnectivityCoding, DecodeOptions, EncodeOptions, Encoder, Quantisation,
    Sequence, TopologyReport,
};
use dynmesh_io::{read_sequence, ReadOptions};

struct Row {
    name: &'static str,
    triangles: usize,
    simple: usize,
    fallback: usize,
    order: usize,
    structure: usize,
    reorder: usize,
}

fn first_frame(seq: &Sequence) -> Sequence {
    Sequence::new(
        seq.vertex_count(),
        seq.connectivity().clone(),
        seq.frame(0).to_vec(),
    )
    .unwrap()
}

/// Bytes of a LEB128 varint.
fn varint_len(v: u64) -> usize {
    (64 - (v | 1).leading_zeros()).div_ceil(7) as usize
}

/// Bytes of the simple coding (spec section 4.1) of `c`, with its chunk framing.
fn simple_bytes(c: &Connectivity) -> usize {
    let sizes: usize = c.face_sizes().map(|s| varint_len(s as u64 - 3)).sum();
    let mut prev = 0i64;
    let mut corners = 0;
    for &i in c.corners() {
        let d = i64::from(i) - prev;
        corners += varint_len(((d << 1) ^ (d >> 63)) as u64);
        prev = i64::from(i);
    }
    12 + sizes + corners
}

fn measure(name: &'static str, seq: &Sequence) -> Row {
    let one = first_frame(seq);
    let conn = |reorder: bool| {
        let options = EncodeOptions {
            quantisation: Quantisation::Bits(12),
            order: if reorder {
                dynmesh::Order::Free
            } else {
                dynmesh::Order::Full
            },
            ..EncodeOptions::default()
        };
        let (bytes, stats) = Encoder::new(&options).encode(&one).unwrap();
        let back = decode(&bytes, &DecodeOptions::default()).unwrap();
        if !reorder {
            assert_eq!(back.connectivity(), seq.connectivity(), "{name}");
        }
        assert_eq!(stats.connectivity, ConnectivityCoding::Degree, "{name}");
        stats
    };
    let kept = conn(false);
    let re = conn(true);
    Row {
        name,
        triangles: seq.connectivity().triangle_count(),
        simple: simple_bytes(seq.connectivity()),
        fallback: kept.connectivity_fallback_faces,
        order: kept.bytes_connectivity_order,
        structure: kept.bytes_connectivity - kept.bytes_connectivity_order,
        reorder: re.bytes_connectivity,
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
    println!("| mesh | V | triangles | components | boundary edges | fallback faces | simple varints | order restored | without the order section | `--reorder` |");
    println!("|---|---|---|---|---|---|---|---|---|---|");
    for &(name, rel) in common::SEQUENCES {
        let Some(path) = common::dataset(rel) else {
            continue;
        };
        let seq = read_sequence(&path, &ReadOptions::default()).unwrap();
        let r = measure(name, &seq);
        let topo = TopologyReport::compute(seq.connectivity(), seq.vertex_count());
        println!(
            "| {} | {} | {} | {} | {} | {} | {:.2} | {:.2} | {:.3} | {:.3} |",
            r.name,
            seq.vertex_count(),
            r.triangles,
            topo.components,
            topo.boundary_edges,
            r.fallback,
            bpt(r.simple, r.triangles),
            bpt(r.structure + r.order, r.triangles),
            bpt(r.structure, r.triangles),
            bpt(r.reorder, r.triangles),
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
        // the compressed coding is smaller than the simple listing everywhere
        assert!(
            r.structure + r.order < r.simple,
            "{name}: larger than varints"
        );
        if let Some(&(_, mesh, _)) = DRACO.iter().find(|d| d.0 == name) {
            // below Draco's mesh figure by at least 10%, with the order restored or not
            let got = bpt(r.reorder, r.triangles);
            assert!(
                got <= 0.9 * mesh,
                "{name} reorder: {got:.3} bits per triangle, Draco {mesh}"
            );
            let got = bpt(r.structure, r.triangles);
            assert!(
                got <= 0.9 * mesh,
                "{name}: {got:.3} bits per triangle without the order section, Draco {mesh}"
            );
        }
    }
}
