//! OpenEXR inputs: small valid maps in every compression the exr crate
//! reads (scan lines and tiles, half and float), and mutations that know
//! the file's layout: header attributes (data window, compression, channel
//! list, tile description) set to extremes, attribute sizes, the chunk
//! offset table and chunk headers, as well as blind byte mutations.

use super::harness::{mutate_bytes, Rng, INTERESTING_U32};
use exr::prelude::*;

const W: usize = 16;
const H: usize = 8;

fn radiance(x: usize, y: usize) -> (f32, f32, f32) {
    (0.5 + x as f32, 1.0 + y as f32 * 0.25, 0.1 * (x + y) as f32)
}

fn encode(compression: Compression, blocks: Blocks, half: bool) -> Vec<u8> {
    let encoding = Encoding { compression, blocks, line_order: LineOrder::Increasing };
    let mut out = std::io::Cursor::new(Vec::new());
    let attributes = LayerAttributes::named("");
    if half {
        let channels = SpecificChannels::rgb(|Vec2(x, y): Vec2<usize>| {
            let (r, g, b) = radiance(x, y);
            (f16::from_f32(r), f16::from_f32(g), f16::from_f32(b))
        });
        Image::from_layer(Layer::new((W, H), attributes, encoding, channels))
            .write()
            .non_parallel()
            .to_buffered(&mut out)
    } else {
        let channels = SpecificChannels::rgba(|Vec2(x, y): Vec2<usize>| {
            let (r, g, b) = radiance(x, y);
            (r, g, b, 1.0f32)
        });
        Image::from_layer(Layer::new((W, H), attributes, encoding, channels))
            .write()
            .non_parallel()
            .to_buffered(&mut out)
    }
    .expect("the exr crate writes a small image");
    out.into_inner()
}

/// One valid file per compression, scan lines and tiles, half RGB and
/// float RGBA.
pub fn seeds() -> Vec<Vec<u8>> {
    let lines = Blocks::ScanLines;
    let tiles = |n| Blocks::Tiles(Vec2(n, n));
    vec![
        encode(Compression::Uncompressed, lines, true),
        encode(Compression::RLE, lines, true),
        encode(Compression::ZIP1, lines, true),
        encode(Compression::ZIP16, lines, true),
        encode(Compression::PIZ, lines, true),
        encode(Compression::PXR24, lines, false),
        encode(Compression::B44, lines, true),
        encode(Compression::B44A, lines, true),
        encode(Compression::RLE, tiles(4), true),
        encode(Compression::ZIP16, tiles(8), false),
        encode(Compression::Uncompressed, tiles(16), false),
    ]
}

/// One header attribute: where its size field and its value lie.
struct Attribute {
    kind: Vec<u8>,
    size_at: usize,
    value_at: usize,
    len: usize,
}

/// The attributes of a single-part header and the offset just past it
/// (the first byte of the chunk offset table); `None` once the header no
/// longer parses (then only blind mutations apply).
fn attributes(bytes: &[u8]) -> Option<(Vec<Attribute>, usize)> {
    let cstr = |at: usize| -> Option<(&[u8], usize)> {
        let len = bytes.get(at..)?.iter().position(|b| *b == 0)?;
        Some((&bytes[at..at + len], at + len + 1))
    };
    let mut at = 8;
    let mut out = Vec::new();
    loop {
        let (name, next) = cstr(at)?;
        if name.is_empty() {
            return Some((out, next));
        }
        let (kind, size_at) = cstr(next)?;
        let len = i32::from_le_bytes(bytes.get(size_at..size_at + 4)?.try_into().ok()?);
        let len = usize::try_from(len).ok()?;
        let value_at = size_at + 4;
        bytes.get(value_at..value_at + len)?;
        out.push(Attribute { kind: kind.to_vec(), size_at, value_at, len });
        at = value_at + len;
    }
}

const INTERESTING_I32: [i32; 14] =
    [0, 1, -1, 2, i32::MIN, i32::MAX, i32::MAX - 1, 1 << 20, 1 << 30, -(1 << 30), 16383, 16384, 65535, 1 << 15];

fn put_i32(bytes: &mut [u8], at: usize, v: i32) {
    if let Some(slot) = at.checked_add(4).and_then(|end| bytes.get_mut(at..end)) {
        slot.copy_from_slice(&v.to_le_bytes());
    }
}

/// Sets one field of one attribute to an extreme, by the attribute's type.
fn mutate_attribute(rng: &mut Rng, bytes: &mut [u8], a: &Attribute) {
    let v = *rng.pick(&INTERESTING_I32);
    match (a.kind.as_slice(), a.len) {
        (b"box2i", 16) => put_i32(bytes, a.value_at + 4 * rng.below(4), v),
        (b"compression" | b"lineOrder", 1) => bytes[a.value_at] = rng.below(12) as u8 | (0xf0 * rng.below(2) as u8),
        (b"tiledesc", 9) if rng.chance(3) => bytes[a.value_at + 8] = rng.next() as u8,
        (b"tiledesc", 9) => put_i32(bytes, a.value_at + 4 * rng.below(2), v),
        // A channel: name, NUL, pixel type, pLinear + 3 reserved, x and y
        // sampling; any i32 inside the list hits one of those.
        (b"chlist", len) if len >= 4 => put_i32(bytes, a.value_at + rng.below(len - 3), v),
        _ if a.len > 0 => bytes[a.value_at + rng.below(a.len)] = rng.next() as u8,
        _ => {}
    }
}

/// Sets an offset table entry, or the header of the chunk it points to
/// (its coordinates and data size), to an extreme.
fn mutate_chunks(rng: &mut Rng, bytes: &mut [u8], table_at: usize) {
    let entries = bytes.len().saturating_sub(table_at) / 8;
    if entries == 0 {
        return;
    }
    let entry = table_at + 8 * rng.below(entries.min(64));
    let len = bytes.len() as u64;
    if rng.chance(2) {
        let v = *rng.pick(&[0, u64::MAX, 1 << 62, len, len - 1, table_at as u64, i64::MAX as u64, 8]);
        bytes[entry..entry + 8].copy_from_slice(&v.to_le_bytes());
        return;
    }
    let chunk = u64::from_le_bytes(bytes[entry..entry + 8].try_into().unwrap());
    let field = (chunk as usize).saturating_add(4 * rng.below(5));
    put_i32(bytes, field, *rng.pick(&INTERESTING_I32));
}

/// One structured edit (falls back to a blind one when the header does not
/// parse any more).
pub fn mutate(rng: &mut Rng, bytes: &mut Vec<u8>) {
    let parsed = attributes(bytes);
    match (rng.below(8), parsed) {
        (0..=2, Some((attrs, _))) if !attrs.is_empty() => {
            let a = &attrs[rng.below(attrs.len())];
            // The data window matters most: it sizes every allocation.
            let a = attrs.iter().find(|a| rng.chance(2) && a.kind == b"box2i").unwrap_or(a);
            mutate_attribute(rng, bytes, a);
        }
        (3, Some((attrs, _))) if !attrs.is_empty() => {
            let a = &attrs[rng.below(attrs.len())];
            put_i32(bytes, a.size_at, *rng.pick(&INTERESTING_U32) as i32);
        }
        (4 | 5, Some((_, table_at))) => mutate_chunks(rng, bytes, table_at),
        (6, _) if bytes.len() > 5 => bytes[5] ^= 1 << rng.below(8), // version flags
        _ => mutate_bytes(rng, bytes),
    }
}
