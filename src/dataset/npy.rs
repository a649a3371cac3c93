//! Minimal NumPy `.npy` / `.npz` writing (and reading back the `.npy` header) for dataset files.
//!
//! Arrays are little-endian, C order, format version 1.0. `.npz` is a zip of `NAME.npy` entries
//! (stored uncompressed, as `numpy.savez` does), readable with `numpy.load` without pickle.

use std::io::{Seek, Write};
use std::path::Path;

use crate::error::{Error, Result};

/// One array to be written: its dtype descriptor, shape and raw little-endian bytes.
#[derive(Clone, Debug, PartialEq)]
pub struct NpyArray {
    /// NumPy dtype string, e.g. `<f4`, `<i4`, `|u1`, `<U12`.
    pub descr: String,
    /// Shape (C order).
    pub shape: Vec<usize>,
    /// Raw data, `shape.product() * itemsize` bytes.
    pub data: Vec<u8>,
}

impl NpyArray {
    /// A float32 array.
    pub fn f32(shape: &[usize], values: &[f32]) -> Result<NpyArray> {
        check_len(shape, values.len())?;
        Ok(NpyArray {
            descr: "<f4".into(),
            shape: shape.to_vec(),
            data: values.iter().flat_map(|v| v.to_le_bytes()).collect(),
        })
    }

    /// An int32 array.
    pub fn i32(shape: &[usize], values: &[i32]) -> Result<NpyArray> {
        check_len(shape, values.len())?;
        Ok(NpyArray {
            descr: "<i4".into(),
            shape: shape.to_vec(),
            data: values.iter().flat_map(|v| v.to_le_bytes()).collect(),
        })
    }

    /// A uint8 array.
    pub fn u8(shape: &[usize], values: &[u8]) -> Result<NpyArray> {
        check_len(shape, values.len())?;
        Ok(NpyArray { descr: "|u1".into(), shape: shape.to_vec(), data: values.to_vec() })
    }

    /// A 1-D array of unicode strings (`<U{n}`, UTF-32LE, n = longest string in characters).
    pub fn strings(values: &[String]) -> NpyArray {
        let width = values.iter().map(|s| s.chars().count()).max().unwrap_or(0).max(1);
        let mut data = Vec::with_capacity(values.len() * width * 4);
        for s in values {
            let mut n = 0;
            for c in s.chars() {
                data.extend_from_slice(&(c as u32).to_le_bytes());
                n += 1;
            }
            data.resize(data.len() + (width - n) * 4, 0);
        }
        NpyArray { descr: format!("<U{width}"), shape: vec![values.len()], data }
    }

    /// The complete `.npy` file bytes (header + data).
    pub fn to_npy_bytes(&self) -> Vec<u8> {
        let shape = match self.shape.len() {
            1 => format!("({},)", self.shape[0]),
            _ => format!(
                "({})",
                self.shape.iter().map(|s| s.to_string()).collect::<Vec<_>>().join(", ")
            ),
        };
        let mut header =
            format!("{{'descr': '{}', 'fortran_order': False, 'shape': {}, }}", self.descr, shape);
        // magic (6) + version (2) + header length (2) + header, padded with spaces to a multiple
        // of 64 and terminated by '\n'.
        let total = 10 + header.len() + 1;
        let pad = (64 - total % 64) % 64;
        header.push_str(&" ".repeat(pad));
        header.push('\n');
        let mut out = Vec::with_capacity(10 + header.len() + self.data.len());
        out.extend_from_slice(b"\x93NUMPY\x01\x00");
        out.extend_from_slice(&(header.len() as u16).to_le_bytes());
        out.extend_from_slice(header.as_bytes());
        out.extend_from_slice(&self.data);
        out
    }
}

fn check_len(shape: &[usize], len: usize) -> Result<()> {
    let n: usize = shape.iter().product();
    if n != len {
        return Err(Error::invalid(format!("array of shape {shape:?} needs {n} values, got {len}")));
    }
    Ok(())
}

/// Writes `arrays` (name, array) as an uncompressed `.npz` archive to `w`.
pub fn write_npz_to<W: Write + Seek>(w: W, arrays: &[(&str, NpyArray)]) -> Result<()> {
    let zerr = |e: zip::result::ZipError| Error::invalid(format!("writing npz: {e}"));
    let mut zw = zip::ZipWriter::new(w);
    // fixed timestamp: the file is byte-for-byte deterministic
    let opts = zip::write::SimpleFileOptions::default()
        .compression_method(zip::CompressionMethod::Stored)
        .last_modified_time(zip::DateTime::default())
        .large_file(true);
    for (name, arr) in arrays {
        zw.start_file(format!("{name}.npy"), opts).map_err(zerr)?;
        zw.write_all(&arr.to_npy_bytes())
            .map_err(|e| Error::invalid(format!("writing npz entry {name}: {e}")))?;
    }
    zw.finish().map_err(zerr)?;
    Ok(())
}

/// Writes `arrays` as an `.npz` file at `path`.
pub fn write_npz(path: &Path, arrays: &[(&str, NpyArray)]) -> Result<()> {
    let f = std::fs::File::create(path).map_err(|e| Error::io(path, e))?;
    write_npz_to(std::io::BufWriter::new(f), arrays)
}

/// Parses a little-endian float32/float64 `.npy` file into (shape, values as f32). Used to read
/// InterHuman-layout joint arrays.
pub fn read_npy_f32(bytes: &[u8], name: &str) -> Result<(Vec<usize>, Vec<f32>)> {
    let perr = |m: String| Error::Parse { source_name: name.to_string(), line: 0, message: m };
    if bytes.len() < 10 || &bytes[..6] != b"\x93NUMPY" {
        return Err(perr("not a .npy file (bad magic)".into()));
    }
    let (hlen, start) = match bytes[6] {
        1 => (u16::from_le_bytes([bytes[8], bytes[9]]) as usize, 10),
        2 | 3 if bytes.len() >= 12 => {
            (u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]) as usize, 12)
        }
        v => return Err(perr(format!("unsupported .npy version {v}"))),
    };
    let header = bytes
        .get(start..start + hlen)
        .ok_or_else(|| perr("truncated header".into()))
        .and_then(|h| std::str::from_utf8(h).map_err(|_| perr("header is not text".into())))?;
    let field = |key: &str| -> Option<&str> {
        let i = header.find(&format!("'{key}'"))?;
        Some(header[i + key.len() + 2..].trim_start().trim_start_matches(':').trim_start())
    };
    let descr = field("descr").ok_or_else(|| perr("no descr".into()))?;
    let itemsize = if descr.starts_with("'<f4'") {
        4
    } else if descr.starts_with("'<f8'") {
        8
    } else {
        return Err(perr(format!("unsupported dtype {}", descr.chars().take(8).collect::<String>())));
    };
    if field("fortran_order").is_some_and(|v| v.starts_with("True")) {
        return Err(perr("Fortran-order arrays are not supported".into()));
    }
    let sh = field("shape").ok_or_else(|| perr("no shape".into()))?;
    let close = sh.find(')').filter(|_| sh.starts_with('(')).ok_or_else(|| perr("bad shape".into()))?;
    let shape: Vec<usize> = sh[1..close]
        .split(',')
        .map(str::trim)
        .filter(|s| !s.is_empty())
        .map(|s| s.parse::<usize>().map_err(|_| perr(format!("bad shape entry {s:?}"))))
        .collect::<Result<_>>()?;
    let n = shape
        .iter()
        .try_fold(1usize, |a, &d| a.checked_mul(d))
        .filter(|n| n.checked_mul(itemsize).is_some())
        .ok_or_else(|| perr(format!("shape {shape:?} has more values than can be addressed")))?;
    let data = &bytes[start + hlen..];
    if data.len() < n * itemsize {
        return Err(perr(format!("{} data bytes for {n} values of {itemsize} bytes", data.len())));
    }
    let values = if itemsize == 4 {
        data[..n * 4].chunks_exact(4).map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]])).collect()
    } else {
        data[..n * 8]
            .chunks_exact(8)
            .map(|c| f64::from_le_bytes(c.try_into().expect("8 bytes")) as f32)
            .collect()
    };
    Ok((shape, values))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn header_is_64_aligned_and_round_trips() {
        let a = NpyArray::f32(&[2, 3], &[1.0, 2.0, 3.0, 4.0, 5.0, 6.5]).unwrap();
        let b = a.to_npy_bytes();
        let hlen = u16::from_le_bytes([b[8], b[9]]) as usize;
        assert_eq!((10 + hlen) % 64, 0);
        let (shape, v) = read_npy_f32(&b, "t").unwrap();
        assert_eq!(shape, vec![2, 3]);
        assert_eq!(v[5], 6.5);
        assert!(NpyArray::f32(&[2, 2], &[1.0]).is_err());
    }

    #[test]
    fn strings_are_fixed_width_utf32() {
        let a = NpyArray::strings(&["ab".into(), "é".into()]);
        assert_eq!(a.descr, "<U2");
        assert_eq!(a.data.len(), 2 * 2 * 4);
        assert_eq!(&a.data[8..12], &(0xE9u32).to_le_bytes());
    }
}
