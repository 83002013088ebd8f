//! `dynmesh demo`: compresses an animation generated in code (a twisting, waving tube)
//! at a few precisions and prints what it costs. Needs no input file.

use std::path::Path;
use std::time::Instant;

use dynmesh::{Connectivity, DecodeOptions, EncodeOptions, Quantisation, Sequence};

/// A tube of `rings x segments` vertices that bends, twists and travels over `frames`.
pub fn tube(rings: u32, segments: u32, frames: u32) -> Sequence {
    let mut faces = Vec::new();
    for r in 0..rings - 1 {
        for s in 0..segments {
            let a = r * segments + s;
            let b = r * segments + (s + 1) % segments;
            let c = a + segments;
            let d = b + segments;
            faces.push([a, b, d]);
            faces.push([a, d, c]);
        }
    }
    let mut positions = Vec::with_capacity((rings * segments * frames * 3) as usize);
    for f in 0..frames {
        let t = f as f32 / frames as f32 * std::f32::consts::TAU;
        for r in 0..rings {
            let u = r as f32 / (rings - 1) as f32;
            let bend = 0.6 * (t + 3.0 * u).sin() * u;
            let twist = 1.5 * u * t.sin();
            let radius = 0.25 + 0.05 * (8.0 * u + 2.0 * t).sin();
            for s in 0..segments {
                let a = s as f32 / segments as f32 * std::f32::consts::TAU + twist;
                let (x, y) = (radius * a.cos(), radius * a.sin());
                positions.push(x + bend + 0.3 * t.cos());
                positions.push(y + 0.2 * (2.0 * t).sin());
                positions.push(4.0 * u);
            }
        }
    }
    Sequence::new(
        (rings * segments) as usize,
        Connectivity::from_triangles(&faces),
        positions,
    )
    .expect("the generated tube is valid")
}

/// Runs the demo; writes the 12-bit decoding to `write` when given.
pub fn run(write: Option<&Path>) -> Result<(), String> {
    let seq = tube(64, 32, 120);
    let raw = seq.vertex_count() * seq.frame_count() * 12;
    println!(
        "dynmesh demo: a twisting tube, {} vertices, {} triangles, {} frames ({} bytes as float32)",
        seq.vertex_count(),
        seq.connectivity().triangle_count(),
        seq.frame_count(),
        raw
    );
    println!(
        "{:>6} {:>10} {:>8} {:>7} {:>9} {:>10} {:>11} {:>10} {:>10}",
        "bits", "bytes", "ratio", "bpvf", "kg", "max error", "step/2", "encode ms", "decode ms"
    );
    let mut written = None;
    for bits in [8u32, 10, 12, 14, 16] {
        let options = EncodeOptions {
            quantisation: Quantisation::Bits(bits),
            ..EncodeOptions::default()
        };
        let t = Instant::now();
        let (bytes, stats) =
            dynmesh::encode_with_stats(&seq, &options).map_err(|e| e.to_string())?;
        let te = t.elapsed().as_secs_f64() * 1e3;
        let t = Instant::now();
        let back = dynmesh::decode(&bytes, &DecodeOptions::default()).map_err(|e| e.to_string())?;
        let td = t.elapsed().as_secs_f64() * 1e3;
        let d = dynmesh::distortion(&seq, &back).ok_or("decoded counts differ")?;
        println!(
            "{:>6} {:>10} {:>7.1}x {:>7.3} {:>9.4} {:>10.3e} {:>11.3e} {:>10.1} {:>10.1}",
            bits,
            bytes.len(),
            raw as f64 / bytes.len() as f64,
            dynmesh::bpvf(bytes.len(), seq.vertex_count(), seq.frame_count()),
            d.kg,
            d.max_error,
            stats.step / 2.0,
            te,
            td
        );
        if bits == 12 {
            written = Some(back);
        }
    }
    if let (Some(path), Some(back)) = (write, written) {
        dynmesh_io::write_sequence(path, &back, dynmesh_io::OutputFormat::Pc2)
            .map_err(|e| e.to_string())?;
        println!("wrote the 12-bit decoding to {}", path.display());
    }
    Ok(())
}
