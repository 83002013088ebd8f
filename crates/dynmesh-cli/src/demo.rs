//! `dynmesh demo`: bakes the clips of the embedded glTF Fox (the Khronos sample model;
//! see `assets/fox/LICENSE.md`), compresses each at a few precisions, decodes, prints
//! what it costs, and writes one decoded clip as glTF beside the player page (one
//! self-contained HTML file with the clip's stream inlined). Needs no input file.

use std::path::{Path, PathBuf};
use std::time::Instant;

use dynmesh::{Connectivity, DecodeOptions, EncodeOptions, Quantisation, Sequence};
use dynmesh_io::gltf::{BakeOptions, GltfFile};

use crate::input::write_output_with;
use crate::FormatArgs;

/// The Fox of the Khronos glTF sample models: model CC0 1.0 by PixelMannen, rigging and
/// animation CC-BY 4.0 by @tomkranis (notice in `assets/fox/LICENSE.md`).
pub const FOX_GLB: &[u8] = include_bytes!("../../../assets/fox/Fox.glb");

/// The player page, built by `scripts/build-web.sh` (wasm, worker, page and three.js
/// inlined; `tests/web_page.rs` fails when it is older than its sources).
pub const PLAYER_HTML: &str = include_str!("../../../web/dist/dynmesh-player.html");

/// The element of [`PLAYER_HTML`] that takes a stream to open at start (base64).
const PLAYER_DATA: &str =
    r#"<script id="dynmesh-data" type="application/octet-stream" data-name=""></script>"#;

/// The player page opening `stream` (a .dmc) at start, named `name` (HTML-escaped here).
pub fn player_page(stream: &[u8], name: &str) -> String {
    let name: String = name
        .chars()
        .map(|c| match c {
            '&' => "&amp;".to_string(),
            '"' => "&quot;".to_string(),
            '<' => "&lt;".to_string(),
            '>' => "&gt;".to_string(),
            c => c.to_string(),
        })
        .collect();
    let filled = format!(
        r#"<script id="dynmesh-data" type="application/octet-stream" data-name="{name}">{}</script>"#,
        base64(stream)
    );
    PLAYER_HTML.replacen(PLAYER_DATA, &filled, 1)
}

/// Standard base64 with padding.
fn base64(bytes: &[u8]) -> String {
    const ABC: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut out = String::with_capacity(bytes.len().div_ceil(3) * 4);
    for chunk in bytes.chunks(3) {
        let b = [
            chunk[0],
            *chunk.get(1).unwrap_or(&0),
            *chunk.get(2).unwrap_or(&0),
        ];
        let n = (b[0] as u32) << 16 | (b[1] as u32) << 8 | b[2] as u32;
        for k in 0..4 {
            if k <= chunk.len() {
                out.push(ABC[(n >> (18 - 6 * k) & 63) as usize] as char);
            } else {
                out.push('=');
            }
        }
    }
    out
}

/// The precisions the demo compresses at (`--bits`).
pub const DEMO_BITS: [u32; 4] = [8, 10, 12, 14];

/// A tube of `rings x segments` vertices that bends, twists and travels over `frames`
/// (the demo's animation before the Fox; kept as a generated test sequence).
#[allow(dead_code)]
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

/// Runs the demo; writes the 12-bit decoding of the first clip to `write` (default: a
/// file in the system temp dir) and prints the path.
pub fn run(write: Option<&Path>) -> Result<(), String> {
    let file = GltfFile::from_bytes(FOX_GLB, Path::new("Fox.glb (embedded)"))
        .map_err(|e| e.to_string())?;
    let clips = dynmesh_io::gltf::summary(&file)
        .map_err(|e| e.to_string())?
        .clips;
    outln!(
        "dynmesh demo: the glTF sample Fox (model CC0 by PixelMannen, rigging and animation CC-BY 4.0 by tomkranis),"
    );
    outln!(
        "{} clips baked at their key rate (skinned, 24 joints); vertices on UV seams welded for coding",
        clips.len()
    );
    outln!(
        "{:<8} {:>4} {:>6} {:>8} {:>9} {:>8} {:>7} {:>7} {:>7} {:>9} {:>10} {:>9} {:>9}",
        "clip",
        "bits",
        "frames",
        "vertices",
        "raw bytes",
        "bytes",
        "ratio",
        "bpvf",
        "kg",
        "max error",
        "bound",
        "encode ms",
        "decode ms"
    );
    let mut decoded = None;
    let mut keep = None;
    for (i, info) in clips.iter().enumerate() {
        let clip = dynmesh_io::gltf::bake(
            &file,
            &BakeOptions {
                clip: Some(i.to_string()),
                ..BakeOptions::default()
            },
        )
        .map_err(|e| e.to_string())?;
        let seq = &clip.sequence;
        let raw = seq.vertex_count() * seq.frame_count() * 12;
        for bits in DEMO_BITS {
            let options = EncodeOptions {
                quantisation: Quantisation::Bits(bits),
                ..EncodeOptions::default()
            };
            let t = Instant::now();
            let (bytes, stats) = dynmesh::Encoder::new(&options)
                .encode(seq)
                .map_err(|e| e.to_string())?;
            let te = t.elapsed().as_secs_f64() * 1e3;
            let t = Instant::now();
            let back =
                dynmesh::decode(&bytes, &DecodeOptions::default()).map_err(|e| e.to_string())?;
            let td = t.elapsed().as_secs_f64() * 1e3;
            let d = dynmesh::distortion(seq, &back).ok_or("decoded counts differ")?;
            outln!(
                "{:<8} {:>4} {:>6} {:>8} {:>9} {:>8} {:>6.1}x {:>7.3} {:>7.4} {:>9.3e} {:>10.3e} {:>9.2} {:>9.2}",
                info.name.as_deref().unwrap_or("?"),
                bits,
                seq.frame_count(),
                seq.vertex_count(),
                raw,
                bytes.len(),
                raw as f64 / bytes.len() as f64,
                dynmesh::bpvf(bytes.len(), seq.vertex_count(), seq.frame_count()),
                d.kg,
                d.max_error,
                stats.error_bound,
                te,
                td
            );
            if i == 0 && bits == 12 {
                decoded = Some(back);
            }
        }
        if i == 0 {
            keep = decoded.take().map(|b| (b, clip));
        }
    }
    let Some((back, clip)) = keep else {
        return Ok(());
    };
    let path: PathBuf = match write {
        Some(p) => p.to_path_buf(),
        None => std::env::temp_dir().join("dynmesh-demo-fox.glb"),
    };
    write_output_with(&back, Some(&clip), &path, &FormatArgs { format: None })?;
    outln!(
        "wrote the 12-bit decoding of clip '{}' ({} vertices split again from {}, UVs and material kept) to {}",
        clip.clip_name,
        clip.unwelded_vertex_count(),
        back.vertex_count(),
        path.display()
    );
    let page = path.with_extension("html");
    if page != path {
        let (glb, stream_bytes) = compressed_glb(&clip)?;
        let name = format!("Fox, clip {} (12 bits).glb", clip.clip_name);
        std::fs::write(&page, player_page(&glb, &name))
            .map_err(|e| format!("{}: {e}", page.display()))?;
        outln!(
            "wrote the player page playing it from a compressed glTF ({} bytes, {} of them the stream, the rest mostly the texture; open it in a browser) to {}",
            glb.len(),
            stream_bytes,
            page.display()
        );
    }
    Ok(())
}

/// The clip as a compressed glTF (`DYNMESH_vertex_animation`) at 12 bits, as `dynmesh
/// encode Fox.glb -o out.glb` writes it, and the bytes of its streams.
fn compressed_glb(clip: &dynmesh_io::gltf::BakedClip) -> Result<(Vec<u8>, usize), String> {
    use dynmesh_io::gltf::compressed;
    let path = Path::new("Fox.glb (embedded)");
    let streams =
        compressed::primitive_streams(clip, &clip.sequence, path).map_err(|e| e.to_string())?;
    let base = EncodeOptions {
        quantisation: Quantisation::Bits(12),
        ..EncodeOptions::default()
    };
    let options = compressed::stream_options(&base, &clip.sequence);
    let encoded = streams
        .iter()
        .map(|s| {
            dynmesh::Encoder::new(&options)
                .encode(&s.sequence)
                .map(|(bytes, _)| bytes)
                .map_err(|e| e.to_string())
        })
        .collect::<Result<Vec<_>, _>>()?;
    let glb = compressed::compressed_gltf_bytes(clip, &streams, &encoded, true, path)
        .map_err(|e| e.to_string())?;
    Ok((glb, encoded.iter().map(Vec::len).sum()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn base64_pads_as_the_standard_says() {
        for (input, want) in [
            (&b""[..], ""),
            (b"f", "Zg=="),
            (b"fo", "Zm8="),
            (b"foo", "Zm9v"),
            (b"foob", "Zm9vYg=="),
            (b"fooba", "Zm9vYmE="),
            (b"foobar", "Zm9vYmFy"),
            (&[0xff, 0xfe, 0x00], "//4A"),
        ] {
            assert_eq!(base64(input), want);
        }
    }

    #[test]
    fn the_player_page_takes_the_stream_once() {
        assert_eq!(
            PLAYER_HTML.matches(PLAYER_DATA).count(),
            1,
            "the page's data element"
        );
        let page = player_page(b"foo", "a \"<b>\"");
        assert!(page.contains(r#"data-name="a &quot;&lt;b&gt;&quot;">Zm9v</script>"#));
        assert!(!page.contains(PLAYER_DATA));
    }
}
