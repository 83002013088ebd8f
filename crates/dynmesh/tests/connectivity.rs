//! The compressed connectivity coding (`conn_coding = 1`, the loop machine with degree
//! contexts): exact round trips of everything the foundation accepts, with and without
//! `reorder`.

mod common;

use common::{awkward_meshes, Rng};
use dynmesh::{
    decode, reorder_vertices, Connectivity, ConnectivityCoding, DecodeOptions, EncodeOptions,
    Encoder, Order, Quantisation, Sequence,
};

fn check(name: &str, vertices: usize, faces: Connectivity, rest: Vec<f32>) {
    let seq = Sequence::new(vertices, faces, rest).unwrap();
    for order in Order::ALL {
        let reorder = order == Order::Free;
        let options = EncodeOptions {
            quantisation: Quantisation::Lossless,
            order,
            ..EncodeOptions::default()
        };
        let (bytes, stats) = Encoder::new(&options).encode(&seq).unwrap();
        assert_eq!(
            stats.connectivity,
            ConnectivityCoding::Degree,
            "{name}: fell back to the simple coding"
        );
        assert_eq!(u16::from_le_bytes([bytes[8], bytes[9]]), 0x0100, "{name}");
        let back = decode(&bytes, &DecodeOptions::default()).unwrap();
        if reorder {
            let expect =
                reorder_vertices(&seq, &stats.vertex_map, back.connectivity().clone()).unwrap();
            assert_eq!(back.positions(), expect.positions(), "{name} reorder");
            // same faces up to the renumbering, order and first corner
            let mut a: Vec<Vec<u32>> = seq
                .connectivity()
                .faces()
                .map(|f| canonical(f.iter().map(|&v| stats.vertex_map[v as usize])))
                .collect();
            let mut b: Vec<Vec<u32>> = back
                .connectivity()
                .faces()
                .map(|f| canonical(f.iter().copied()))
                .collect();
            a.sort();
            b.sort();
            assert_eq!(a, b, "{name} reorder faces");
        } else if order == Order::Vertices {
            // the same vertices in the same order; the same faces in another order, each
            // from another corner
            assert_eq!(back.positions(), seq.positions(), "{name} vertices");
            let sorted = |c: &Connectivity| {
                let mut f: Vec<Vec<u32>> =
                    c.faces().map(|f| canonical(f.iter().copied())).collect();
                f.sort();
                f
            };
            assert_eq!(
                sorted(back.connectivity()),
                sorted(seq.connectivity()),
                "{name} vertices faces"
            );
            assert!(stats.vertex_map.is_empty());
        } else {
            assert_eq!(back.connectivity(), seq.connectivity(), "{name}");
            assert_eq!(back.positions(), seq.positions(), "{name}");
        }
    }
}

/// A face rotated to start at its smallest index (winding kept).
fn canonical(f: impl Iterator<Item = u32>) -> Vec<u32> {
    let f: Vec<u32> = f.collect();
    let i = (0..f.len()).min_by_key(|&i| (f[i], i)).unwrap();
    (0..f.len()).map(|k| f[(i + k) % f.len()]).collect()
}

#[test]
fn awkward_meshes_round_trip_exactly() {
    for m in awkward_meshes() {
        check(m.name, m.vertices, m.faces.clone(), m.rest.clone());
    }
}

#[test]
fn closed_and_open_grids_round_trip() {
    // a torus (genus 1: merge symbols) and a grid with a hole
    let (w, h) = (12u32, 9u32);
    let mut tris = Vec::new();
    for y in 0..h {
        for x in 0..w {
            let v = |x: u32, y: u32| (y % h) * w + (x % w);
            tris.push([v(x, y), v(x + 1, y), v(x + 1, y + 1)]);
            tris.push([v(x, y), v(x + 1, y + 1), v(x, y + 1)]);
        }
    }
    let n = (w * h) as usize;
    check(
        "torus",
        n,
        Connectivity::from_triangles(&tris),
        vec![0.5; 3 * n],
    );
    let holed: Vec<[u32; 3]> = tris
        .iter()
        .enumerate()
        .filter(|(i, _)| !(40..46).contains(i) && !(100..104).contains(i))
        .map(|(_, t)| *t)
        .collect();
    check(
        "torus_holes",
        n,
        Connectivity::from_triangles(&holed),
        vec![0.5; 3 * n],
    );
    // a double torus made of two tori sharing one vertex (non-manifold vertex)
    let mut two = tris.clone();
    two.extend(
        tris.iter()
            .map(|t| t.map(|v| if v == 0 { 0 } else { v + n as u32 })),
    );
    check(
        "two_tori",
        2 * n,
        Connectivity::from_triangles(&two),
        vec![0.5; 6 * n],
    );
    // quads on a grid, and one triangle flipped
    let mut quads = Vec::new();
    for y in 0..h - 1 {
        for x in 0..w - 1 {
            let v = y * w + x;
            quads.push(vec![v, v + 1, v + w + 1, v + w]);
        }
    }
    check(
        "quads",
        n,
        Connectivity::from_polygons(&quads),
        vec![0.5; 3 * n],
    );
    let mut flipped = tris.clone();
    flipped[17] = [flipped[17][0], flipped[17][2], flipped[17][1]];
    check(
        "flipped",
        n,
        Connectivity::from_triangles(&flipped),
        vec![0.5; 3 * n],
    );
}

#[test]
fn random_polygon_soups_round_trip() {
    let mut rng = Rng::new(77);
    for case in 0..200 {
        let vertices = 1 + rng.below(30) as usize;
        let faces = rng.below(40) as usize;
        let mut polys = Vec::new();
        for _ in 0..faces {
            let size = 3 + if rng.below(3) == 0 { rng.below(4) } else { 0 } as usize;
            polys.push(
                (0..size)
                    .map(|_| rng.below(vertices as u64) as u32)
                    .collect::<Vec<u32>>(),
            );
        }
        let rest = (0..vertices * 3).map(|i| i as f32).collect();
        check(
            &format!("soup {case}"),
            vertices,
            Connectivity::from_polygons(&polys),
            rest,
        );
    }
}

#[test]
fn random_surfaces_with_shuffled_orders_round_trip() {
    // a sphere-like closed surface (octahedron subdivided) with vertices and faces
    // shuffled and corners rotated
    let mut rng = Rng::new(5);
    let (w, h) = (10u32, 8u32);
    let mut tris = Vec::new();
    for y in 0..h - 1 {
        for x in 0..w - 1 {
            let v = y * w + x;
            tris.push([v, v + 1, v + w + 1]);
            tris.push([v, v + w + 1, v + w]);
        }
    }
    let n = (w * h) as usize;
    let mut perm: Vec<u32> = (0..n as u32).collect();
    for i in (1..n).rev() {
        perm.swap(i, rng.below(i as u64 + 1) as usize);
    }
    for i in (1..tris.len()).rev() {
        tris.swap(i, rng.below(i as u64 + 1) as usize);
    }
    let faces: Vec<[u32; 3]> = tris
        .iter()
        .map(|t| {
            let r = rng.below(3) as usize;
            [0, 1, 2].map(|k| perm[t[(k + r) % 3] as usize])
        })
        .collect();
    check(
        "shuffled",
        n,
        Connectivity::from_triangles(&faces),
        vec![1.0; 3 * n],
    );
}

#[test]
fn the_paper_setup_uses_the_compressed_coding_too() {
    let seq = Sequence::new(
        4,
        Connectivity::from_triangles(&[[0, 1, 2], [0, 2, 3]]),
        vec![0.0; 12],
    )
    .unwrap();
    let (bytes, stats) = Encoder::new(&EncodeOptions::paper()).encode(&seq).unwrap();
    assert_eq!(u16::from_le_bytes([bytes[8], bytes[9]]), 0x0100);
    assert_eq!(stats.connectivity, ConnectivityCoding::Degree);
    // HEAD byte 18: conn_coding 1
    assert_eq!(bytes[18 + 18], 1);
    assert_eq!(
        decode(&bytes, &DecodeOptions::default())
            .unwrap()
            .connectivity(),
        seq.connectivity()
    );
}

#[test]
fn corrupt_compressed_payloads_never_panic() {
    use dynmesh::internals::compressed as conn_coder;
    let mesh = common::kitchen_sink(&mut Rng::new(3));
    let (f, c, v) = (
        mesh.faces.face_count() as u32,
        mesh.faces.corner_count() as u32,
        mesh.vertices as u32,
    );
    {
        let enc = conn_coder::write(&mesh.faces, mesh.vertices, Order::Full).unwrap();
        let read = |b: &[u8]| conn_coder::read(b, 0, f, c, v);
        assert_eq!(read(&enc.payload).unwrap(), mesh.faces);
        let mut rng = Rng::new(11);
        for n in 0..enc.payload.len() {
            let _ = read(&enc.payload[..n]);
        }
        for _ in 0..3000 {
            let mut b = enc.payload.clone();
            let i = rng.below(b.len() as u64) as usize;
            b[i] ^= 1 << rng.below(8);
            let _ = read(&b);
        }
    }
}
