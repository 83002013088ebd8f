//! The region-growing traversal on awkward connectivity: a permutation of the vertices,
//! stencils and coded-neighbour lists that only look back, gates that are real mesh
//! triangles, and one region per edge-connected component (computed independently).

mod common;

use std::collections::{BTreeSet, HashSet};

use common::{awkward_meshes, edge_components, fan, Mesh, Rng};
use dynmesh::traversal::Stencil;
use dynmesh::{Connectivity, Traversal};

fn non_degenerate(c: &Connectivity) -> Vec<[u32; 3]> {
    fan(c)
        .into_iter()
        .filter(|t| t[0] != t[1] && t[1] != t[2] && t[0] != t[2])
        .collect()
}

fn sorted(t: [u32; 3]) -> [u32; 3] {
    let mut s = t;
    s.sort_unstable();
    s
}

/// Position of every vertex in the coding order; panics unless it is a permutation.
fn positions(t: &Traversal, n: usize, what: &str) -> Vec<usize> {
    assert_eq!(t.order().len(), n, "{what}: order length");
    assert_eq!(t.stencils().len(), n, "{what}: stencil count");
    let mut pos = vec![usize::MAX; n];
    for (i, &v) in t.order().iter().enumerate() {
        assert!((v as usize) < n, "{what}: vertex {v} out of range");
        assert_eq!(
            pos[v as usize],
            usize::MAX,
            "{what}: vertex {v} visited twice"
        );
        pos[v as usize] = i;
    }
    pos
}

fn check_traversal(mesh: &Mesh) {
    let t = Traversal::new(&mesh.faces, mesh.vertices);
    check_properties(mesh, &t, mesh.name);
    assert_eq!(
        t.regions(),
        edge_components(&mesh.faces),
        "{}: regions vs edge-connected components",
        mesh.name
    );
}

/// What every traversal kind guarantees: a permutation, backward stencils on real
/// triangles, exact coded-neighbour lists, isolated vertices last.
fn check_properties(mesh: &Mesh, t: &Traversal, what: &str) {
    let n = mesh.vertices;
    let pos = positions(t, n, what);

    let tris = non_degenerate(&mesh.faces);
    let tri_set: HashSet<[u32; 3]> = tris.iter().map(|&t| sorted(t)).collect();
    let mut neighbours: Vec<BTreeSet<u32>> = vec![BTreeSet::new(); n];
    for tr in &tris {
        for k in 0..3 {
            let (a, b) = (tr[k], tr[(k + 1) % 3]);
            neighbours[a as usize].insert(b);
            neighbours[b as usize].insert(a);
        }
    }

    for (i, (&v, s)) in t.order().iter().zip(t.stencils()).enumerate() {
        let refs: Vec<u32> = match *s {
            Stencil::Start => vec![],
            Stencil::Edge { a } => vec![a],
            Stencil::Pair { a, b } => vec![a, b],
            Stencil::Gate { a, b, c } => vec![a, b, c],
        };
        for &r in &refs {
            assert!(
                pos[r as usize] < i,
                "{what}: step {i} (vertex {v}) stencil {s:?} uses {r}, coded at step {}",
                pos[r as usize]
            );
            assert_ne!(r, v, "{what}: vertex {v} predicts from itself");
        }
        match *s {
            Stencil::Gate { a, b, c } => {
                // (a, b, c) is a region triangle and (a, b, v) a triangle across its gate
                assert!(
                    tri_set.contains(&sorted([a, b, c])),
                    "{what}: {s:?} support"
                );
                assert!(
                    tri_set.contains(&sorted([a, b, v])),
                    "{what}: vertex {v} is not across gate ({a}, {b})"
                );
            }
            Stencil::Edge { a } => assert!(neighbours[v as usize].contains(&a), "{what}"),
            Stencil::Pair { a, b } => {
                assert!(tri_set.contains(&sorted([a, b, v])), "{what}: {s:?} of {v}");
            }
            Stencil::Start => {}
        }
        // the coded-neighbour list is exactly the neighbours coded before v
        let listed: Vec<u32> = t.coded_neighbours(i).to_vec();
        let listed_set: BTreeSet<u32> = listed.iter().copied().collect();
        assert_eq!(listed.len(), listed_set.len(), "{what}: repeated neighbour");
        let expected: BTreeSet<u32> = neighbours[v as usize]
            .iter()
            .copied()
            .filter(|&u| pos[u as usize] < i)
            .collect();
        assert_eq!(listed_set, expected, "{what}: coded neighbours of {v}");
        // a gate's ends are always among them (the averaging predictors rely on it)
        if let Stencil::Gate { a, b, .. } = *s {
            assert!(listed_set.contains(&a) && listed_set.contains(&b), "{what}");
        }
    }

    // vertices in no non-degenerate triangle: Start, after all the others, by index
    let isolated: Vec<u32> = (0..n as u32)
        .filter(|&v| neighbours[v as usize].is_empty())
        .collect();
    let tail = &t.order()[n - isolated.len()..];
    assert_eq!(tail, isolated.as_slice(), "{what}: isolated vertices last");
    for i in n - isolated.len()..n {
        assert_eq!(t.stencils()[i], Stencil::Start, "{what}: isolated stencil");
    }

    // a Start is only ever the first vertex of a region or an isolated vertex
    let starts = t
        .stencils()
        .iter()
        .filter(|s| **s == Stencil::Start)
        .count();
    assert!(
        starts <= t.regions() + isolated.len(),
        "{what}: {starts} starts"
    );
}

#[test]
fn traversal_is_a_permutation_with_backward_stencils_on_awkward_meshes() {
    for mesh in awkward_meshes() {
        check_traversal(&mesh);
    }
}

#[test]
fn traversal_is_deterministic() {
    for mesh in awkward_meshes() {
        let a = Traversal::new(&mesh.faces, mesh.vertices);
        let b = Traversal::new(&mesh.faces, mesh.vertices);
        assert_eq!(a.order(), b.order(), "{}", mesh.name);
        assert_eq!(a.stencils(), b.stencils(), "{}", mesh.name);
    }
}

#[test]
fn traversal_regions_count_edge_connected_components() {
    let mut rng = Rng::new(1);
    // bowtie: two components touching at one vertex are two regions
    assert_eq!(
        Traversal::new(&common::bowtie(&mut rng).faces, 7).regions(),
        2
    );
    // fin: triangles on one non-manifold edge are one region
    assert_eq!(Traversal::new(&common::fin(&mut rng).faces, 7).regions(), 1);
    assert_eq!(
        Traversal::new(&common::many_components(&mut rng).faces, 75).regions(),
        25
    );
    assert_eq!(Traversal::new(&Connectivity::new(), 5).regions(), 0);
    // a face whose corners are all one vertex contributes no region
    let c = Connectivity::from_polygons(&[vec![0u32, 0, 0], vec![1, 1, 2]]);
    assert_eq!(Traversal::new(&c, 3).regions(), 0);
}

#[test]
fn traversal_of_closed_surfaces_has_one_start() {
    for mesh in [common::tetrahedron(), common::octahedron()] {
        let t = Traversal::new(&mesh.faces, mesh.vertices);
        assert_eq!(t.regions(), 1);
        assert_eq!(t.stencils()[0], Stencil::Start);
        assert!(matches!(t.stencils()[1], Stencil::Edge { .. }));
        assert!(matches!(t.stencils()[2], Stencil::Pair { .. }));
        assert!(t.stencils()[3..]
            .iter()
            .all(|s| matches!(s, Stencil::Gate { .. })));
    }
}

/// Random faces of 3 to 6 corners over 3 to 32 vertices (up to 39 faces).
fn soup(rng: &mut Rng) -> (Vec<Vec<u32>>, Mesh) {
    let (n, faces) = common::random_soup(rng, 30, 40);
    let mesh = Mesh {
        name: "soup",
        vertices: n,
        faces: Connectivity::from_polygons(&faces),
        rest: vec![0.0; n * 3],
    };
    (faces, mesh)
}

#[test]
fn traversal_of_random_soups() {
    // random triangles over few vertices: lots of non-manifold edges, duplicates,
    // degenerate triangles and touching components
    let mut rng = Rng::new(0x50_u64);
    for round in 0..200 {
        let (faces, mesh) = soup(&mut rng);
        let n = mesh.vertices;
        let r = std::panic::catch_unwind(|| check_traversal(&mesh));
        assert!(
            r.is_ok(),
            "round {round}: faces {faces:?} over {n} vertices"
        );
    }
}
