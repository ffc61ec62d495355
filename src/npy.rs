//! NumPy `.npy` (format 1.0) and `.npz` (a zip of stored `.npy` entries)
//! writing, and `.npy` reading of little-endian float32 arrays — what the
//! voxel and prefilter commands exchange with anyone checking them.

#[cfg(feature = "cli")]
use std::io::Write;
use std::path::Path;

/// A `.npy` file in memory: `descr` is the dtype ('|u1', '<f4', '<u4').
pub fn npy_bytes(descr: &str, shape: &[usize], data: &[u8]) -> Vec<u8> {
    let dims: Vec<String> = shape.iter().map(|d| d.to_string()).collect();
    let shape = if dims.len() == 1 { format!("({},)", dims[0]) } else { format!("({})", dims.join(", ")) };
    let mut header = format!("{{'descr': '{descr}', 'fortran_order': False, 'shape': {shape}, }}");
    // Magic (6) + version (2) + header length (2) + header + '\n' is a multiple of 64.
    let unpadded = 10 + header.len() + 1;
    header.push_str(&" ".repeat((64 - unpadded % 64) % 64));
    header.push('\n');
    let mut out = Vec::with_capacity(10 + header.len() + data.len());
    out.extend_from_slice(b"\x93NUMPY\x01\x00");
    out.extend_from_slice(&(header.len() as u16).to_le_bytes());
    out.extend_from_slice(header.as_bytes());
    out.extend_from_slice(data);
    out
}

pub fn write_u8(path: &Path, shape: [usize; 3], data: &[u8]) -> std::io::Result<()> {
    assert_eq!(shape.iter().product::<usize>(), data.len(), "shape matches data");
    std::fs::write(path, npy_bytes("|u1", &shape, data))
}

/// Writes named `.npy` entries into an uncompressed zip, as `numpy.savez`
/// (feature `cli`: the CRC-32 comes from crc32fast).
#[cfg(feature = "cli")]
pub fn write_npz(path: &Path, entries: &[(&str, Vec<u8>)]) -> std::io::Result<()> {
    let mut f = std::io::BufWriter::new(std::fs::File::create(path)?);
    let mut central = Vec::new();
    let mut offset = 0u32;
    for (name, data) in entries {
        let name = format!("{name}.npy");
        let crc = crc32fast::hash(data);
        let size = u32::try_from(data.len()).map_err(|_| std::io::Error::other("npz entry over 4 GiB"))?;
        // Local file header: stored (method 0), no data descriptor.
        let mut local = Vec::new();
        local.extend_from_slice(&0x0403_4b50u32.to_le_bytes());
        local.extend_from_slice(&[20, 0, 0, 0, 0, 0, 0, 0, 0x21, 0]);
        local.extend_from_slice(&crc.to_le_bytes());
        local.extend_from_slice(&size.to_le_bytes());
        local.extend_from_slice(&size.to_le_bytes());
        local.extend_from_slice(&(name.len() as u16).to_le_bytes());
        local.extend_from_slice(&0u16.to_le_bytes());
        local.extend_from_slice(name.as_bytes());
        f.write_all(&local)?;
        f.write_all(data)?;
        central.extend_from_slice(&0x0201_4b50u32.to_le_bytes());
        central.extend_from_slice(&[20, 0, 20, 0, 0, 0, 0, 0, 0, 0, 0x21, 0]);
        central.extend_from_slice(&crc.to_le_bytes());
        central.extend_from_slice(&size.to_le_bytes());
        central.extend_from_slice(&size.to_le_bytes());
        central.extend_from_slice(&(name.len() as u16).to_le_bytes());
        central.extend_from_slice(&[0; 12]);
        central.extend_from_slice(&offset.to_le_bytes());
        central.extend_from_slice(name.as_bytes());
        offset += local.len() as u32 + size;
    }
    f.write_all(&central)?;
    let mut end = Vec::new();
    end.extend_from_slice(&0x0605_4b50u32.to_le_bytes());
    end.extend_from_slice(&[0; 4]);
    end.extend_from_slice(&(entries.len() as u16).to_le_bytes());
    end.extend_from_slice(&(entries.len() as u16).to_le_bytes());
    end.extend_from_slice(&(central.len() as u32).to_le_bytes());
    end.extend_from_slice(&offset.to_le_bytes());
    end.extend_from_slice(&0u16.to_le_bytes());
    f.write_all(&end)?;
    f.flush()
}

/// Reads an (M, 3) little-endian float32 `.npy` (C order).
pub fn read_f32_rows3(path: &Path) -> Result<Vec<[f32; 3]>, String> {
    let bytes = std::fs::read(path).map_err(|e| e.to_string())?;
    if bytes.len() < 10 || &bytes[..6] != b"\x93NUMPY" {
        return Err("not a .npy file".into());
    }
    let (hlen, start) = match bytes[6] {
        1 => (u16::from_le_bytes([bytes[8], bytes[9]]) as usize, 10),
        2 | 3 if bytes.len() >= 12 => (u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]) as usize, 12),
        v => return Err(format!("unsupported .npy version {v}")),
    };
    let header =
        std::str::from_utf8(bytes.get(start..start + hlen).ok_or("truncated header")?).map_err(|e| e.to_string())?;
    if !header.contains("'descr': '<f4'") {
        return Err(format!("expected float32 ('<f4'), header says {}", header.trim()));
    }
    if header.contains("'fortran_order': True") {
        return Err("expected C order".into());
    }
    let dims = parse_shape(header)?;
    let [m, 3] = dims[..] else { return Err(format!("expected shape (M, 3), got {dims:?}")) };
    let data = &bytes[start + hlen..];
    // Checked: a huge M wrapped m * 12 around to the data's length and
    // loaded two rows of a file that claimed 2^62 + 2 (tests/fuzz_corpus).
    let needed = m.checked_mul(12).ok_or_else(|| format!("shape ({m}, 3) is larger than any file"))?;
    if data.len() != needed {
        return Err(format!("shape ({m}, 3) needs {needed} bytes of data, file has {}", data.len()));
    }
    Ok(data
        .chunks(12)
        .map(|c| [0, 1, 2].map(|k| f32::from_le_bytes([c[4 * k], c[4 * k + 1], c[4 * k + 2], c[4 * k + 3]])))
        .collect())
}

/// The `'shape'` tuple of a header, every entry a non-negative integer:
/// `(M, 3)`, `(M,)` or `()`. An entry that does not parse is an error (it
/// used to be dropped, so `(-5, 0, 3)` read as `(0, 3)`).
fn parse_shape(header: &str) -> Result<Vec<usize>, String> {
    let after = header.split_once("'shape':").ok_or("no shape")?.1.trim_start();
    let inner = after.strip_prefix('(').and_then(|s| s.split_once(')')).ok_or("shape is not a tuple")?.0;
    let entries: Vec<&str> = inner.split(',').map(str::trim).collect();
    // A trailing comma leaves one empty entry: "(M,)", or "" for "()".
    let entries = match entries.split_last() {
        Some((&"", rest)) if rest.is_empty() || inner.trim_end().ends_with(',') => rest,
        _ => &entries[..],
    };
    entries
        .iter()
        .map(|d| d.parse::<usize>().map_err(|_| format!("shape entry {d:?} is not a size (shape ({inner}))")))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn header_is_aligned_and_parsable() {
        let p = std::env::temp_dir().join(format!("dirocc-npy-{}.npy", std::process::id()));
        write_u8(&p, [2, 3, 4], &[7u8; 24]).unwrap();
        let bytes = std::fs::read(&p).unwrap();
        let hlen = u16::from_le_bytes([bytes[8], bytes[9]]) as usize;
        assert_eq!((10 + hlen) % 64, 0);
        let header = std::str::from_utf8(&bytes[10..10 + hlen]).unwrap();
        assert!(header.contains("'shape': (2, 3, 4)") && header.ends_with('\n'));
        assert_eq!(bytes.len(), 10 + hlen + 24);
        let _ = std::fs::remove_file(p);
    }

    #[test]
    fn float_rows_round_trip_and_bad_files_are_refused() {
        let p = std::env::temp_dir().join(format!("dirocc-npy-f4-{}.npy", std::process::id()));
        let rows = [[1.0f32, -2.0, 0.5], [0.0, 1.0, 0.0]];
        let data: Vec<u8> = rows.iter().flatten().flat_map(|v| v.to_le_bytes()).collect();
        std::fs::write(&p, npy_bytes("<f4", &[2, 3], &data)).unwrap();
        assert_eq!(read_f32_rows3(&p).unwrap(), rows.to_vec());
        std::fs::write(&p, npy_bytes("<f8", &[2, 3], &[0u8; 48])).unwrap();
        assert!(read_f32_rows3(&p).unwrap_err().contains("float32"));
        std::fs::write(&p, npy_bytes("<f4", &[2, 4], &[0u8; 32])).unwrap();
        assert!(read_f32_rows3(&p).unwrap_err().contains("(M, 3)"));
        std::fs::write(&p, b"hello").unwrap();
        assert!(read_f32_rows3(&p).is_err());
        // Found by tests/fuzz_loaders.rs: an M whose M * 12 wraps to the
        // data's 24 bytes loaded 2 rows, and unparsable shape entries were
        // dropped, so (-5, 0, 3) loaded as (0, 3).
        std::fs::write(&p, npy_bytes("<f4", &[(1 << 62) + 2, 3], &[0u8; 24])).unwrap();
        assert!(read_f32_rows3(&p).unwrap_err().contains("larger than any file"));
        let header = |shape: &str| format!("{{'descr': '<f4', 'fortran_order': False, 'shape': {shape}, }}");
        for shape in ["(-5, 0, 3)", "(18446744073709551616, 3)", "(1e9, 3)", "(, 3)", "(2 3)"] {
            assert!(parse_shape(&header(shape)).is_err(), "{shape}");
        }
        assert_eq!(parse_shape(&header("(2, 3)")), Ok(vec![2, 3]));
        assert_eq!(parse_shape(&header("(7,)")), Ok(vec![7]));
        assert_eq!(parse_shape(&header("()")), Ok(vec![]));
        let _ = std::fs::remove_file(p);
    }
}
