//! `.npy` inputs: (M, 3) float32 arrays as `prefilter --at` reads them, in
//! format versions 1 and 2, and mutations of the header dictionary (shape
//! entries huge, negative, mismatched with the data, dtypes, order), of the
//! header length field, and of the bytes.

use super::harness::{mutate_bytes, Rng};

fn rows(m: usize) -> Vec<u8> {
    (0..m * 3).flat_map(|i| (i as f32 * 0.25 - 1.0).to_le_bytes()).collect()
}

/// A version-2 file (4-byte header length), which numpy writes for headers
/// over 64 KiB and the reader accepts.
fn version2(m: usize) -> Vec<u8> {
    let header = format!("{{'descr': '<f4', 'fortran_order': False, 'shape': ({m}, 3), }}\n");
    let mut out = b"\x93NUMPY\x02\x00".to_vec();
    out.extend((header.len() as u32).to_le_bytes());
    out.extend(header.as_bytes());
    out.extend(rows(m));
    out
}

pub fn seeds() -> Vec<Vec<u8>> {
    let v1 = |m| dirocc::npy::npy_bytes("<f4", &[m, 3], &rows(m));
    vec![v1(0), v1(1), v1(5), version2(2)]
}

/// Where the header text lies: (start, length) from the version and
/// length field, clamped to the file.
fn header_span(bytes: &[u8]) -> Option<(usize, usize)> {
    let (start, len) = match *bytes.get(6)? {
        1 => (10, u16::from_le_bytes(bytes.get(8..10)?.try_into().ok()?) as usize),
        _ => (12, u32::from_le_bytes(bytes.get(8..12)?.try_into().ok()?) as usize),
    };
    Some((start, len.min(bytes.len().saturating_sub(start))))
}

/// Shape texts: huge, negative, overflowing, mismatched and malformed.
fn shape(rng: &mut Rng) -> String {
    let m = rng
        .pick(&[
            "0".to_string(),
            "1".to_string(),
            "4".to_string(),
            "6".to_string(),
            "-1".to_string(),
            "-5".to_string(),
            (u32::MAX as u64).to_string(),
            (usize::MAX / 12 + 1).to_string(),
            (usize::MAX / 12 + 2).to_string(),
            ((1u64 << 62) + 2).to_string(),
            usize::MAX.to_string(),
            "18446744073709551616".to_string(),
            "1e9".to_string(),
            "".to_string(),
        ])
        .clone();
    let n = rng.pick(&["3", "4", "0", "-3", "1"]);
    match rng.below(6) {
        0 => format!("({m},)"),
        1 => "()".to_string(),
        2 => format!("({m}, {n}, 3)"),
        3 => format!("({m}, {n}"),
        4 => format!("({m} {n})"),
        _ => format!("({m}, {n})"),
    }
}

/// Rewrites the header dictionary with one field changed, keeping the
/// length field consistent (so the edit reaches the parser) unless the
/// edit is of the length itself.
fn edit_header(rng: &mut Rng, bytes: &mut Vec<u8>) {
    let Some((start, len)) = header_span(bytes) else { return mutate_bytes(rng, bytes) };
    let header = String::from_utf8_lossy(&bytes[start..start + len]).into_owned();
    let data = bytes[start + len..].to_vec();
    let edited = match rng.below(5) {
        0 | 1 => match header.split_once("'shape':") {
            Some((head, _)) => format!("{head}'shape': {}, }}\n", shape(rng)),
            None => header,
        },
        2 => header.replace("'<f4'", rng.pick::<&str>(&["'<f8'", "'>f4'", "'|u1'", "'<f4", "''", "'<f4' '<f4'"])),
        3 => header.replace("False", rng.pick::<&str>(&["True", "1", "", "None"])),
        _ => header.replacen(*rng.pick(&["'descr'", "'shape'", "'fortran_order'", "{", "}", ":"]), "", 1),
    };
    let mut out = bytes[..start].to_vec();
    match bytes[6] {
        1 => out[8..10].copy_from_slice(&(edited.len() as u16).to_le_bytes()),
        _ => out[8..12].copy_from_slice(&(edited.len() as u32).to_le_bytes()),
    }
    out.extend(edited.as_bytes());
    out.extend(data);
    *bytes = out;
}

pub fn mutate(rng: &mut Rng, bytes: &mut Vec<u8>) {
    match rng.below(6) {
        0..=2 => edit_header(rng, bytes),
        3 if bytes.len() >= 12 => {
            // The length field at its extremes, and the version byte.
            let v = *rng.pick(&[0u32, 1, 0xffff, 0xffff_ffff, 0x8000_0000, bytes.len() as u32]);
            bytes[8..12].copy_from_slice(&v.to_le_bytes());
            if rng.chance(2) {
                bytes[6] = *rng.pick(&[0u8, 1, 2, 3, 4, 0xff]);
            }
        }
        _ => mutate_bytes(rng, bytes),
    }
}
