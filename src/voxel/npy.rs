//! NumPy `.npy` (format 1.0) writer for voxel grids: uint8, C order
//! `[z][y][x]`, so `numpy.load` gives an array indexed `[z, y, x]`.

use std::io::Write;
use std::path::Path;

pub fn write_u8(path: &Path, shape: [usize; 3], data: &[u8]) -> std::io::Result<()> {
    assert_eq!(shape.iter().product::<usize>(), data.len(), "shape matches data");
    let mut header =
        format!("{{'descr': '|u1', 'fortran_order': False, 'shape': ({}, {}, {}), }}", shape[0], shape[1], shape[2]);
    // Magic (6) + version (2) + header length (2) + header + '\n' is a multiple of 64.
    let unpadded = 10 + header.len() + 1;
    header.push_str(&" ".repeat((64 - unpadded % 64) % 64));
    header.push('\n');
    let mut f = std::io::BufWriter::new(std::fs::File::create(path)?);
    f.write_all(b"\x93NUMPY\x01\x00")?;
    f.write_all(&(header.len() as u16).to_le_bytes())?;
    f.write_all(header.as_bytes())?;
    f.write_all(data)?;
    f.flush()
}

#[cfg(test)]
mod tests {
    #[test]
    fn header_is_aligned_and_parsable() {
        let p = std::env::temp_dir().join(format!("dirocc-npy-{}.npy", std::process::id()));
        super::write_u8(&p, [2, 3, 4], &[7u8; 24]).unwrap();
        let bytes = std::fs::read(&p).unwrap();
        let hlen = u16::from_le_bytes([bytes[8], bytes[9]]) as usize;
        assert_eq!((10 + hlen) % 64, 0);
        let header = std::str::from_utf8(&bytes[10..10 + hlen]).unwrap();
        assert!(header.contains("'shape': (2, 3, 4)") && header.ends_with('\n'));
        assert_eq!(bytes.len(), 10 + hlen + 24);
        let _ = std::fs::remove_file(p);
    }
}
