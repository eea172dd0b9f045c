//! The parsers and decoders that take a user's bytes, each with a small corpus of valid inputs
//! to mutate, the tokens of its format, and what must hold of what it accepts (beyond not
//! panicking): a property that can fail, not only "it returned".

use std::path::Path;

/// What a target did with one input.
pub type Verdict = std::result::Result<Accepted, String>;

/// Accepted or rejected with a typed error (the rejection's message, for the report).
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Accepted {
    /// Parsed, and what it gave passed the target's checks.
    Yes,
    /// Refused with a typed error.
    No(String),
}

/// One parser or decoder under fuzzing.
pub struct Target {
    /// Short name (`--target`).
    pub name: &'static str,
    /// What it is, for the report.
    pub what: &'static str,
    /// Valid inputs to start from.
    pub corpus: fn() -> Vec<Vec<u8>>,
    /// Tokens of the format, inserted by the mutator.
    pub tokens: &'static [&'static [u8]],
    /// The longest input made.
    pub max_input: usize,
    /// The most the target may hold allocated at once for one input (bytes): a bound an
    /// input of `max_input` bytes never needs; past it the run stops (the allocator refuses).
    pub memory_bound: usize,
    /// Run it on one input.
    pub run: fn(&[u8]) -> Verdict,
}

const MIB: usize = 1 << 20;

/// Every target, in the order `cargo xtask fuzz` runs them.
pub fn all() -> Vec<Target> {
    vec![
        Target {
            name: "obj",
            what: "OBJ mesh (geometry::parse_mesh, then Mesh::validate, as `--target x.obj` reads it)",
            corpus: obj_corpus,
            tokens: &[
                b"v ",
                b"vt ",
                b"vn ",
                b"f ",
                b"o ",
                b"g ",
                b"s off",
                b"usemtl m",
                b"mtllib a.mtl",
                b"/",
                b"//",
                b"\n",
                b" -1",
                b"\\\n",
            ],
            max_input: 4096,
            memory_bound: 64 * MIB,
            run: |b| mesh(b, "fuzz.obj"),
        },
        Target {
            name: "stl",
            what: "STL mesh, ASCII and binary (geometry::parse_mesh, then Mesh::validate)",
            corpus: stl_corpus,
            tokens: &[
                b"solid ",
                b"facet normal ",
                b"outer loop",
                b"vertex ",
                b"endloop",
                b"endfacet",
                b"endsolid",
                b"\xff\xff\xff\xff",
                b"\x00\x00\x00\x00",
            ],
            max_input: 4096,
            memory_bound: 64 * MIB,
            run: |b| mesh(b, "fuzz.stl"),
        },
        Target {
            name: "rig",
            what: "rig TOML (rig::Rig::parse)",
            corpus: || fixtures::RIGS.iter().map(|(_, t)| t.as_bytes().to_vec()).collect(),
            tokens: &[
                b"[plate]",
                b"[target]",
                b"[projector]",
                b"[devices]",
                b"[checks]",
                b"[optics]",
                b"[ir_camera]",
                b" = ",
                b"\"",
                b"[",
                b"]",
                b",",
                b"\n",
                b"builtin = \"bunny\"",
                b"mesh = \"x.obj\"",
                b"size_mm = [",
                b"rotation_deg = [",
            ],
            max_input: 8192,
            memory_bound: 64 * MIB,
            run: |b| {
                let text = String::from_utf8_lossy(b);
                Ok(match rig::Rig::parse(&text, "<fuzz>", None) {
                    Ok(r) => {
                        let [w, h] = r.plate.size_mm;
                        if !(w.is_finite() && h.is_finite() && w > 0.0 && h > 0.0) {
                            return Err(format!("accepted a plate of {w} x {h} mm"));
                        }
                        Accepted::Yes
                    }
                    Err(e) => Accepted::No(e.to_string()),
                })
            },
        },
        Target {
            name: "detector",
            what: "touch detector TOML (touch::DetectorConfig::from_toml)",
            corpus: || {
                vec![
                    include_bytes!("../../../fixtures/detectors/bunny-ears.toml").to_vec(),
                    b"edge_threshold = 12.0\nmin_area_px = 4\n".to_vec(),
                ]
            },
            tokens: &[b" = ", b"\n", b"[", b"]", b"true", b"false", b"\"", b"#"],
            max_input: 4096,
            memory_bound: 16 * MIB,
            run: |b| {
                let text = String::from_utf8_lossy(b);
                Ok(match touch::DetectorConfig::from_toml(&text, "<fuzz>") {
                    // `from_toml` validates; a second validation must agree.
                    Ok(c) => match c.validate() {
                        Ok(()) => Accepted::Yes,
                        Err(e) => return Err(format!("accepted, then refused by its own check: {e}")),
                    },
                    Err(e) => Accepted::No(e.to_string()),
                })
            },
        },
        Target {
            name: "segments",
            what: "segment map JSON (geometry::SegmentMap::parse, for a mesh of 6 faces)",
            corpus: || {
                vec![
                    br#"{"faces": 6, "segments": ["body", "head", "ears"], "labels": [0, 0, 1, 1, 2, 2]}"#.to_vec(),
                    br#"{"faces":6,"segments":["a"],"labels":[0,0,0,0,0,0]}"#.to_vec(),
                ]
            },
            tokens: &[
                b"\"faces\"",
                b"\"segments\"",
                b"\"labels\"",
                b":",
                b",",
                b"[",
                b"]",
                b"{",
                b"}",
                b"\"\\u0000\"",
                b"null",
            ],
            max_input: 2048,
            memory_bound: 16 * MIB,
            run: |b| {
                let text = String::from_utf8_lossy(b);
                Ok(match geometry::SegmentMap::parse(&text, Path::new("fuzz.json"), 6) {
                    Ok(m) => {
                        for face in 0..6 {
                            if m.label_of(face).is_none() {
                                return Err(format!("accepted, but face {face} has no segment"));
                            }
                        }
                        Accepted::Yes
                    }
                    Err(e) => Accepted::No(e.to_string()),
                })
            },
        },
        Target {
            name: "image",
            what: "PNG and JPEG content and frames (render::Texture::decode, the limits of `--content`)",
            corpus: image_corpus,
            tokens: &[
                b"IHDR",
                b"IDAT",
                b"IEND",
                b"PLTE",
                b"tRNS",
                b"\x00\x00\x40\x00",
                b"\x7f\xff\xff\xff",
                b"\xff\xd8",
                b"\xff\xc0",
                b"\xff\xda",
            ],
            max_input: 8192,
            memory_bound: 640 * MIB,
            run: |b| {
                Ok(match render::Texture::decode(b, Path::new("fuzz.png")) {
                    Ok(t) => {
                        if t.width() == 0 || t.height() == 0 || t.texel(t.width() - 1, t.height() - 1).is_none() {
                            return Err(format!("a {} x {} texture without its last texel", t.width(), t.height()));
                        }
                        Accepted::Yes
                    }
                    Err(e) => Accepted::No(e.to_string()),
                })
            },
        },
        Target {
            name: "serial",
            what: "the host's IR LED link decoder (devices::serial::frame::Decoder), fed in chunks",
            corpus: serial_corpus,
            tokens: &[b"\xa5", b"\xa5\x02", b"\xa5\x03\x01\x02", b"\x00"],
            max_input: 1024,
            memory_bound: 4 * MIB,
            run: |b| {
                use devices::serial::frame::{Decoder, Frame, crc8};
                let mut d = Decoder::new();
                let mut frames = 0usize;
                // Fed in the chunk sizes a port read gives (from the input itself).
                let mut rest = b;
                while !rest.is_empty() {
                    let n = (rest[0] as usize % 17 + 1).min(rest.len());
                    d.push(&rest[..n]);
                    rest = &rest[n..];
                    while let Some(Frame { seq, cmd, args }) = d.next_frame() {
                        frames += 1;
                        // Every frame it takes must be one the wire could carry: re-encoded, it
                        // checks.
                        let back = Frame { seq, cmd, args }.encode().ok_or("decoded a frame too long to encode")?;
                        if crc8(&back[1..back.len() - 1]) != back[back.len() - 1] {
                            return Err("re-encoded frame fails its CRC".into());
                        }
                    }
                }
                Ok(if frames > 0 { Accepted::Yes } else { Accepted::No("no frame".into()) })
            },
        },
        Target {
            name: "firmware",
            what: "the LED board firmware's C protocol core (firmware/ir-leds/core, via the emulator), byte by byte",
            corpus: serial_corpus,
            tokens: &[b"\xa5", b"\xa5\x02", b"\xa5\x03\x01\x02", b"\x00"],
            max_input: 1024,
            memory_bound: 4 * MIB,
            run: |b| {
                use devices::serial::frame::Decoder;
                let mut core = ir_leds_emulator::Core::new(4, 0, 0);
                let mut replies = 0usize;
                for (t, &byte) in b.iter().enumerate() {
                    if let Some(reply) = core.rx(byte, t as u32) {
                        // Whatever it was sent, what it answers is one whole valid frame.
                        let mut d = Decoder::new();
                        d.push(&reply);
                        if d.next_frame().is_none() || d.skipped() > 0 {
                            return Err(format!(
                                "the firmware replied with a frame the host cannot read: {reply:02x?}"
                            ));
                        }
                        replies += 1;
                    }
                }
                if core.levels().len() != 4 {
                    return Err("the firmware lost its bars".into());
                }
                Ok(if replies > 0 { Accepted::Yes } else { Accepted::No("no reply".into()) })
            },
        },
    ]
}

/// A mesh parsed the way `load_mesh` reads a file (the extension of `name` picks the format),
/// and what it accepted checked: every index in range, every coordinate finite.
fn mesh(bytes: &[u8], name: &str) -> Verdict {
    let path = Path::new(name);
    let m = match geometry::io::parse_mesh(bytes, path).and_then(|m| m.validate(name).map(|()| m)) {
        Ok(m) => m,
        Err(e) => return Ok(Accepted::No(e.to_string())),
    };
    let n = m.positions.len();
    if let Some(t) = m.triangles.iter().find(|t| t.iter().any(|&i| i as usize >= n)) {
        return Err(format!("accepted triangle {t:?} of a mesh with {n} vertices"));
    }
    if let Some(p) = m.positions.iter().find(|p| !p.is_finite()) {
        return Err(format!("accepted the vertex {p}"));
    }
    Ok(Accepted::Yes)
}

fn obj_corpus() -> Vec<Vec<u8>> {
    let cube = "# a 10 mm cube\nv 0 0 0\nv 10 0 0\nv 10 10 0\nv 0 10 0\nv 0 0 10\nv 10 0 10\nv 10 10 10\nv 0 10 10\n\
vt 0 0\nvt 1 0\nvt 1 1\nvn 0 0 -1\n\
f 1 3 2\nf 1 4 3\nf 5 6 7\nf 5 7 8\nf 1/1/1 2/2/1 6/3/1\nf 1 6 5\nf 2 3 7\nf 2 7 6\nf 3 4 8\nf 3 8 7\nf 4 1 5 8\n";
    let tetra = "o t\nv 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf -4 -2 -3\nf -4 -3 -1\nf -4 -1 -2\nf -3 -2 -1\n";
    vec![cube.as_bytes().to_vec(), tetra.as_bytes().to_vec()]
}

fn stl_corpus() -> Vec<Vec<u8>> {
    let tri = |n: [f32; 3], v: [[f32; 3]; 3]| (n, v);
    let faces = [
        tri([0.0, 0.0, -1.0], [[0.0, 0.0, 0.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]]),
        tri([0.0, -1.0, 0.0], [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]),
        tri([-1.0, 0.0, 0.0], [[0.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, 1.0, 0.0]]),
        tri([0.577, 0.577, 0.577], [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]),
    ];
    let mut binary = vec![0u8; 80];
    binary.extend_from_slice(&(faces.len() as u32).to_le_bytes());
    let mut ascii = String::from("solid t\n");
    for (n, v) in &faces {
        for x in n.iter().chain(v.iter().flatten()) {
            binary.extend_from_slice(&x.to_le_bytes());
        }
        binary.extend_from_slice(&[0, 0]);
        ascii += &format!("facet normal {} {} {}\nouter loop\n", n[0], n[1], n[2]);
        for p in v {
            ascii += &format!("vertex {} {} {}\n", p[0], p[1], p[2]);
        }
        ascii += "endloop\nendfacet\n";
    }
    ascii += "endsolid t\n";
    vec![binary, ascii.into_bytes()]
}

fn image_corpus() -> Vec<Vec<u8>> {
    let mut out = Vec::new();
    let mut encode = |img: image::DynamicImage, format: image::ImageFormat| {
        let mut bytes = std::io::Cursor::new(Vec::new());
        if img.write_to(&mut bytes, format).is_ok() {
            out.push(bytes.into_inner());
        }
    };
    let gray = image::GrayImage::from_fn(8, 6, |x, y| image::Luma([(x * 30 + y * 7) as u8]));
    let rgb = image::RgbImage::from_fn(12, 9, |x, y| image::Rgb([(x * 20) as u8, (y * 25) as u8, 128]));
    let rgba = image::RgbaImage::from_fn(5, 7, |x, y| image::Rgba([(x * 40) as u8, (y * 30) as u8, 9, 200]));
    let wide =
        image::ImageBuffer::<image::Luma<u16>, Vec<u16>>::from_fn(4, 4, |x, y| image::Luma([(x * 9000 + y) as u16]));
    encode(image::DynamicImage::ImageLuma8(gray), image::ImageFormat::Png);
    encode(image::DynamicImage::ImageRgb8(rgb.clone()), image::ImageFormat::Png);
    encode(image::DynamicImage::ImageRgba8(rgba), image::ImageFormat::Png);
    encode(image::DynamicImage::ImageLuma16(wide), image::ImageFormat::Png);
    encode(image::DynamicImage::ImageRgb8(rgb), image::ImageFormat::Jpeg);
    out.push(huge_png());
    out
}
/// A PNG whose header claims 16384 x 16384 RGBA (1 GiB decoded) with almost no data: the
/// small hostile file of a decoder that allocates from the header. In the image corpus.
pub fn huge_png() -> Vec<u8> {
    let mut png = b"\x89PNG\r\n\x1a\n".to_vec();
    let chunk = |png: &mut Vec<u8>, kind: &[u8], data: &[u8]| {
        png.extend_from_slice(&(data.len() as u32).to_be_bytes());
        let mut body = kind.to_vec();
        body.extend_from_slice(data);
        png.extend_from_slice(&body);
        png.extend_from_slice(&crc32(&body).to_be_bytes());
    };
    let mut ihdr = Vec::new();
    ihdr.extend_from_slice(&16384u32.to_be_bytes());
    ihdr.extend_from_slice(&16384u32.to_be_bytes());
    ihdr.extend_from_slice(&[8, 6, 0, 0, 0]);
    chunk(&mut png, b"IHDR", &ihdr);
    chunk(&mut png, b"IDAT", &[0x78, 0x9c, 0x03, 0x00]);
    chunk(&mut png, b"IEND", &[]);
    png
}

fn crc32(b: &[u8]) -> u32 {
    let mut c = 0xffff_ffffu32;
    for &x in b {
        c ^= x as u32;
        for _ in 0..8 {
            c = if c & 1 != 0 { 0xedb8_8320 ^ (c >> 1) } else { c >> 1 };
        }
    }
    !c
}

fn serial_corpus() -> Vec<Vec<u8>> {
    use devices::serial::frame::Frame;
    let frames = [
        Frame { seq: 1, cmd: 0x01, args: vec![] },
        Frame { seq: 2, cmd: 0x02, args: vec![0, 255] },
        Frame { seq: 3, cmd: 0x03, args: vec![10, 20, 30, 40] },
        Frame { seq: 4, cmd: 0x04, args: vec![] },
        Frame { seq: 5, cmd: 0x05, args: vec![1] },
    ];
    let mut stream = Vec::new();
    let mut out = Vec::new();
    for f in &frames {
        if let Some(b) = f.encode() {
            out.push(b.clone());
            stream.extend_from_slice(&b);
            stream.extend_from_slice(&[0x00, 0xa5]);
        }
    }
    out.push(stream);
    out
}
