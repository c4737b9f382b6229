//! Uncompressed `.npz` files (a ZIP64 archive of `.npy` arrays), written in place as data streams
//! in and read back by positioned reads, so a 10 GB pixel dataset is never held in memory.
//!
//! Python reads them with numpy alone: `np.load("file.npz")["actions"]`. Every array's bytes
//! start on a 64-byte boundary of the file (padding goes into a ZIP extra field), so the arrays
//! can also be memory-mapped by offset.
//!
//! All array shapes are declared when the file is created (episodes have a fixed length, so a
//! dataset's size is known up front); each array is then filled front to back. The archive is
//! written under a temporary name and renamed once its directory is complete: an interrupted
//! writer leaves no file that looks complete.

use anyhow::{anyhow, bail, Context, Result};
use std::collections::BTreeMap;
use std::fs::File;
use std::io::{Read, Seek, SeekFrom, Write};
use std::os::unix::fs::FileExt;
use std::path::{Path, PathBuf};

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Dtype {
    U8,
    F32,
    I64,
}

impl Dtype {
    pub fn size(self) -> usize {
        match self {
            Dtype::U8 => 1,
            Dtype::F32 => 4,
            Dtype::I64 => 8,
        }
    }
    fn descr(self) -> &'static str {
        match self {
            Dtype::U8 => "|u1",
            Dtype::F32 => "<f4",
            Dtype::I64 => "<i8",
        }
    }
    fn parse(d: &str) -> Option<Dtype> {
        match d {
            "|u1" | "<u1" => Some(Dtype::U8),
            "<f4" => Some(Dtype::F32),
            "<i8" => Some(Dtype::I64),
            _ => None,
        }
    }
}

/// An array to be stored: name (without `.npy`), element type and shape.
#[derive(Debug, Clone)]
pub struct ArraySpec {
    pub name: String,
    pub dtype: Dtype,
    pub shape: Vec<usize>,
}

impl ArraySpec {
    pub fn new(name: &str, dtype: Dtype, shape: &[usize]) -> ArraySpec {
        ArraySpec { name: name.to_string(), dtype, shape: shape.to_vec() }
    }
    pub fn nbytes(&self) -> u64 {
        self.shape.iter().product::<usize>() as u64 * self.dtype.size() as u64
    }
}

fn npy_header(spec: &ArraySpec) -> Vec<u8> {
    let shape = match spec.shape.len() {
        1 => format!("({},)", spec.shape[0]),
        _ => format!("({})", spec.shape.iter().map(|s| s.to_string()).collect::<Vec<_>>().join(", ")),
    };
    let dict = format!("{{'descr': '{}', 'fortran_order': False, 'shape': {}, }}", spec.dtype.descr(), shape);
    // Version 1.0: magic (6) + version (2) + header length (2) + dict padded with spaces and a
    // newline to a multiple of 64 bytes.
    let unpadded = 10 + dict.len() + 1;
    let total = unpadded.div_ceil(64) * 64;
    let mut h = Vec::with_capacity(total);
    h.extend_from_slice(b"\x93NUMPY\x01\x00");
    h.extend_from_slice(&((total - 10) as u16).to_le_bytes());
    h.extend_from_slice(dict.as_bytes());
    h.resize(total - 1, b' ');
    h.push(b'\n');
    h
}

const LOCAL_SIG: u32 = 0x0403_4b50;
const CENTRAL_SIG: u32 = 0x0201_4b50;
const EOCD64_SIG: u32 = 0x0606_4b50;
const LOCATOR_SIG: u32 = 0x0706_4b50;
const EOCD_SIG: u32 = 0x0605_4b50;
const PAD_TAG: u16 = 0xd935;
/// 1980-01-01 00:00: fixed so that the same data gives the same bytes.
const DOS_DATE: u16 = 0x21;

struct Member {
    spec: ArraySpec,
    file_name: String,
    header_off: u64,
    extra_pad: usize,
    npy: Vec<u8>,
    /// Offset of the array's first byte (after the npy header).
    data_off: u64,
    written: u64,
    crc: crc32fast::Hasher,
}

impl Member {
    fn local_header_len(name_len: usize, pad: usize) -> u64 {
        (30 + name_len + 20 + 4 + pad) as u64
    }
    fn content_len(&self) -> u64 {
        self.npy.len() as u64 + self.spec.nbytes()
    }
}

/// Streams arrays into an `.npz` at a temporary path; [`NpzWriter::finish`] renames it into place.
pub struct NpzWriter {
    file: File,
    tmp: PathBuf,
    path: PathBuf,
    members: Vec<Member>,
    end: u64,
}

/// The temporary name a dataset is written under until it is complete.
pub fn partial_path(path: &Path) -> PathBuf {
    let mut s = path.as_os_str().to_owned();
    s.push(".partial");
    PathBuf::from(s)
}

impl NpzWriter {
    pub fn create(path: &Path, specs: &[ArraySpec]) -> Result<NpzWriter> {
        let tmp = partial_path(path);
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).with_context(|| format!("{}: cannot create the folder", dir.display()))?;
        }
        let file = File::create(&tmp).with_context(|| format!("{}: cannot create", tmp.display()))?;
        let mut members = Vec::new();
        let mut off = 0u64;
        for spec in specs {
            let file_name = format!("{}.npy", spec.name);
            let npy = npy_header(spec);
            let base = Member::local_header_len(file_name.len(), 0) + npy.len() as u64;
            let pad = ((64 - (off + base) % 64) % 64) as usize;
            let header_off = off;
            let data_off = off + base + pad as u64;
            let mut crc = crc32fast::Hasher::new();
            crc.update(&npy);
            let m = Member { spec: spec.clone(), file_name, header_off, extra_pad: pad, npy, data_off, written: 0, crc };
            off = data_off + spec.nbytes();
            members.push(m);
        }
        file.set_len(off).with_context(|| format!("{}: cannot reserve {off} bytes", tmp.display()))?;
        Ok(NpzWriter { file, tmp, path: path.to_path_buf(), members, end: off })
    }

    /// Index of an array by name.
    pub fn index(&self, name: &str) -> Result<usize> {
        self.members.iter().position(|m| m.spec.name == name).ok_or_else(|| anyhow!("no array '{name}' in the dataset layout"))
    }

    /// Appends bytes to array `i` (little-endian element bytes, in row-major order).
    pub fn append(&mut self, i: usize, bytes: &[u8]) -> Result<()> {
        let m = &mut self.members[i];
        if m.written + bytes.len() as u64 > m.spec.nbytes() {
            bail!("{}: array '{}' would overflow its declared shape {:?}", self.tmp.display(), m.spec.name, m.spec.shape);
        }
        self.file
            .write_all_at(bytes, m.data_off + m.written)
            .with_context(|| format!("{}: write failed", self.tmp.display()))?;
        m.crc.update(bytes);
        m.written += bytes.len() as u64;
        Ok(())
    }

    pub fn append_f32(&mut self, i: usize, v: &[f32]) -> Result<()> {
        self.append(i, bytemuck::cast_slice(v))
    }
    pub fn append_i64(&mut self, i: usize, v: &[i64]) -> Result<()> {
        self.append(i, bytemuck::cast_slice(v))
    }

    /// Writes the headers and the archive directory, syncs, and renames the file into place.
    pub fn finish(self) -> Result<PathBuf> {
        let NpzWriter { mut file, tmp, path, members, end } = self;
        for m in &members {
            if m.written != m.spec.nbytes() {
                bail!(
                    "{}: array '{}' has {} of its {} bytes",
                    tmp.display(),
                    m.spec.name,
                    m.written,
                    m.spec.nbytes()
                );
            }
        }
        let mut central = Vec::new();
        for m in &members {
            let crc = m.crc.clone().finalize();
            let size = m.content_len();
            let mut h = Vec::new();
            h.extend_from_slice(&LOCAL_SIG.to_le_bytes());
            h.extend_from_slice(&45u16.to_le_bytes()); // version needed: ZIP64
            h.extend_from_slice(&0u16.to_le_bytes()); // flags
            h.extend_from_slice(&0u16.to_le_bytes()); // stored
            h.extend_from_slice(&0u16.to_le_bytes());
            h.extend_from_slice(&DOS_DATE.to_le_bytes());
            h.extend_from_slice(&crc.to_le_bytes());
            h.extend_from_slice(&u32::MAX.to_le_bytes());
            h.extend_from_slice(&u32::MAX.to_le_bytes());
            h.extend_from_slice(&(m.file_name.len() as u16).to_le_bytes());
            h.extend_from_slice(&((20 + 4 + m.extra_pad) as u16).to_le_bytes());
            h.extend_from_slice(m.file_name.as_bytes());
            h.extend_from_slice(&1u16.to_le_bytes()); // ZIP64 extra: sizes
            h.extend_from_slice(&16u16.to_le_bytes());
            h.extend_from_slice(&size.to_le_bytes());
            h.extend_from_slice(&size.to_le_bytes());
            h.extend_from_slice(&PAD_TAG.to_le_bytes()); // alignment padding
            h.extend_from_slice(&(m.extra_pad as u16).to_le_bytes());
            h.resize(h.len() + m.extra_pad, 0);
            h.extend_from_slice(&m.npy);
            debug_assert_eq!(m.header_off + h.len() as u64, m.data_off);
            file.write_all_at(&h, m.header_off).with_context(|| format!("{}: write failed", tmp.display()))?;

            central.extend_from_slice(&CENTRAL_SIG.to_le_bytes());
            central.extend_from_slice(&45u16.to_le_bytes()); // made by
            central.extend_from_slice(&45u16.to_le_bytes()); // needed
            central.extend_from_slice(&0u16.to_le_bytes());
            central.extend_from_slice(&0u16.to_le_bytes());
            central.extend_from_slice(&0u16.to_le_bytes());
            central.extend_from_slice(&DOS_DATE.to_le_bytes());
            central.extend_from_slice(&crc.to_le_bytes());
            central.extend_from_slice(&u32::MAX.to_le_bytes());
            central.extend_from_slice(&u32::MAX.to_le_bytes());
            central.extend_from_slice(&(m.file_name.len() as u16).to_le_bytes());
            central.extend_from_slice(&28u16.to_le_bytes()); // extra length
            central.extend_from_slice(&0u16.to_le_bytes()); // comment
            central.extend_from_slice(&0u16.to_le_bytes()); // disk
            central.extend_from_slice(&0u16.to_le_bytes()); // internal attributes
            central.extend_from_slice(&0u32.to_le_bytes()); // external attributes
            central.extend_from_slice(&u32::MAX.to_le_bytes()); // offset: in the ZIP64 extra
            central.extend_from_slice(m.file_name.as_bytes());
            central.extend_from_slice(&1u16.to_le_bytes());
            central.extend_from_slice(&24u16.to_le_bytes());
            central.extend_from_slice(&size.to_le_bytes());
            central.extend_from_slice(&size.to_le_bytes());
            central.extend_from_slice(&m.header_off.to_le_bytes());
        }
        let n = members.len() as u64;
        let cd_off = end;
        let cd_size = central.len() as u64;
        let eocd64_off = cd_off + cd_size;
        let mut tail = central;
        tail.extend_from_slice(&EOCD64_SIG.to_le_bytes());
        tail.extend_from_slice(&44u64.to_le_bytes());
        tail.extend_from_slice(&45u16.to_le_bytes());
        tail.extend_from_slice(&45u16.to_le_bytes());
        tail.extend_from_slice(&0u32.to_le_bytes());
        tail.extend_from_slice(&0u32.to_le_bytes());
        tail.extend_from_slice(&n.to_le_bytes());
        tail.extend_from_slice(&n.to_le_bytes());
        tail.extend_from_slice(&cd_size.to_le_bytes());
        tail.extend_from_slice(&cd_off.to_le_bytes());
        tail.extend_from_slice(&LOCATOR_SIG.to_le_bytes());
        tail.extend_from_slice(&0u32.to_le_bytes());
        tail.extend_from_slice(&eocd64_off.to_le_bytes());
        tail.extend_from_slice(&1u32.to_le_bytes());
        tail.extend_from_slice(&EOCD_SIG.to_le_bytes());
        tail.extend_from_slice(&0u16.to_le_bytes());
        tail.extend_from_slice(&0u16.to_le_bytes());
        tail.extend_from_slice(&u16::MAX.to_le_bytes());
        tail.extend_from_slice(&u16::MAX.to_le_bytes());
        tail.extend_from_slice(&u32::MAX.to_le_bytes());
        tail.extend_from_slice(&u32::MAX.to_le_bytes());
        tail.extend_from_slice(&0u16.to_le_bytes());
        file.seek(SeekFrom::Start(cd_off))?;
        file.write_all(&tail).with_context(|| format!("{}: write failed", tmp.display()))?;
        file.sync_all().with_context(|| format!("{}: sync failed", tmp.display()))?;
        drop(file);
        std::fs::rename(&tmp, &path).with_context(|| format!("cannot rename {} to {}", tmp.display(), path.display()))?;
        Ok(path)
    }
}

/// One array of an opened archive.
#[derive(Debug, Clone)]
pub struct Array {
    pub dtype: Dtype,
    pub shape: Vec<usize>,
    data_off: u64,
}

impl Array {
    pub fn len(&self) -> usize {
        self.shape.first().copied().unwrap_or(1)
    }
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// Bytes of one row (one index along the first axis).
    pub fn row_bytes(&self) -> usize {
        self.shape.iter().skip(1).product::<usize>() * self.dtype.size()
    }
    pub fn nbytes(&self) -> u64 {
        self.shape.iter().product::<usize>() as u64 * self.dtype.size() as u64
    }
}

/// An `.npz` opened for reading: the archive directory is parsed and checked; array bytes are
/// read on demand.
pub struct NpzReader {
    file: File,
    path: PathBuf,
    arrays: BTreeMap<String, Array>,
}

fn u16_at(b: &[u8], o: usize) -> u16 {
    u16::from_le_bytes([b[o], b[o + 1]])
}
fn u32_at(b: &[u8], o: usize) -> u32 {
    u32::from_le_bytes(b[o..o + 4].try_into().unwrap())
}
fn u64_at(b: &[u8], o: usize) -> u64 {
    u64::from_le_bytes(b[o..o + 8].try_into().unwrap())
}

/// Parses the dict of an npy header: dtype and shape (C order only).
fn parse_npy_dict(dict: &str) -> Option<(Dtype, Vec<usize>)> {
    let grab = |key: &str| -> Option<&str> {
        let i = dict.find(&format!("'{key}':"))? + key.len() + 3;
        Some(dict[i..].trim_start())
    };
    let descr = grab("descr")?;
    let descr = descr.strip_prefix('\'')?;
    let dtype = Dtype::parse(&descr[..descr.find('\'')?])?;
    if !grab("fortran_order")?.starts_with("False") {
        return None;
    }
    let shape = grab("shape")?.strip_prefix('(')?;
    let shape = &shape[..shape.find(')')?];
    let dims: Option<Vec<usize>> = shape.split(',').map(str::trim).filter(|s| !s.is_empty()).map(|s| s.parse().ok()).collect();
    Some((dtype, dims?))
}

impl NpzReader {
    pub fn open(path: &Path) -> Result<NpzReader> {
        let shown = path.display();
        let mut file = File::open(path).with_context(|| format!("{shown}: cannot open"))?;
        let len = file.metadata().with_context(|| format!("{shown}: cannot stat"))?.len();
        let incomplete = || anyhow!("{shown}: not a complete dataset (no archive directory at its end: truncated, or still being written)");
        if len < 22 + 20 + 56 {
            return Err(incomplete());
        }
        let mut tail = vec![0u8; 98];
        file.seek(SeekFrom::Start(len - 98))?;
        file.read_exact(&mut tail)?;
        // EOCD (22 bytes) at the end, with no comment; the ZIP64 locator (20) before it; the
        // ZIP64 end record (56) before that.
        if u32_at(&tail, 76) != EOCD_SIG || u32_at(&tail, 56) != LOCATOR_SIG || u32_at(&tail, 0) != EOCD64_SIG {
            return Err(incomplete());
        }
        let eocd64_off = u64_at(&tail, 56 + 8);
        if eocd64_off != len - 98 {
            bail!("{shown}: corrupt archive directory (ZIP64 end record misplaced)");
        }
        let n = u64_at(&tail, 32) as usize;
        let cd_size = u64_at(&tail, 40);
        let cd_off = u64_at(&tail, 48);
        if cd_off + cd_size != eocd64_off || n > 10_000 {
            bail!("{shown}: corrupt archive directory (sizes do not add up)");
        }
        let mut cd = vec![0u8; cd_size as usize];
        file.read_exact_at(&mut cd, cd_off).with_context(|| format!("{shown}: cannot read the archive directory"))?;
        let mut arrays = BTreeMap::new();
        let mut o = 0usize;
        for _ in 0..n {
            let bad = |what: &str| anyhow!("{shown}: corrupt archive directory ({what})");
            if o + 46 > cd.len() || u32_at(&cd, o) != CENTRAL_SIG {
                return Err(bad("entry signature"));
            }
            if u16_at(&cd, o + 10) != 0 {
                bail!("{shown}: compressed arrays are not supported (write with np.savez, not savez_compressed)");
            }
            let name_len = u16_at(&cd, o + 28) as usize;
            let extra_len = u16_at(&cd, o + 30) as usize;
            let comment_len = u16_at(&cd, o + 32) as usize;
            let mut size = u32_at(&cd, o + 24) as u64;
            let mut header_off = u32_at(&cd, o + 42) as u64;
            let name = String::from_utf8_lossy(cd.get(o + 46..o + 46 + name_len).ok_or_else(|| bad("name"))?).into_owned();
            let mut e = o + 46 + name_len;
            let extra_end = e + extra_len;
            while e + 4 <= extra_end.min(cd.len()) {
                let (tag, l) = (u16_at(&cd, e), u16_at(&cd, e + 2) as usize);
                if tag == 1 {
                    let mut f = e + 4;
                    if size == u32::MAX as u64 {
                        size = u64_at(&cd, f); // uncompressed
                        f += 16; // and compressed (equal when stored)
                    }
                    if header_off == u32::MAX as u64 {
                        header_off = u64_at(&cd, f);
                    }
                }
                e += 4 + l;
            }
            o = extra_end + comment_len;
            // Local header: fixed part, then its own name and extra lengths.
            let mut lh = [0u8; 30];
            file.read_exact_at(&mut lh, header_off).map_err(|_| bad("entry outside the file"))?;
            if u32_at(&lh, 0) != LOCAL_SIG {
                return Err(bad("local header signature"));
            }
            let content_off = header_off + 30 + u16_at(&lh, 26) as u64 + u16_at(&lh, 28) as u64;
            let mut head = [0u8; 10];
            file.read_exact_at(&mut head, content_off).map_err(|_| bad("array outside the file"))?;
            if &head[..6] != b"\x93NUMPY" {
                bail!("{shown}: member '{name}' is not an .npy array");
            }
            let (hlen, hstart) = match head[6] {
                1 => (u16_at(&head, 8) as u64, 10u64),
                2 | 3 => {
                    let mut h4 = [0u8; 4];
                    file.read_exact_at(&mut h4, content_off + 8)?;
                    (u32::from_le_bytes(h4) as u64, 12u64)
                }
                v => bail!("{shown}: member '{name}' has npy version {v}"),
            };
            let mut dict = vec![0u8; hlen as usize];
            file.read_exact_at(&mut dict, content_off + hstart)?;
            let dict = String::from_utf8_lossy(&dict);
            let (dtype, shape) = parse_npy_dict(&dict)
                .ok_or_else(|| anyhow!("{shown}: member '{name}' has an unsupported npy header: {}", dict.trim()))?;
            let data_off = content_off + hstart + hlen;
            let arr = Array { dtype, shape, data_off };
            if data_off + arr.nbytes() > cd_off || hstart + hlen + arr.nbytes() != size {
                bail!("{shown}: array '{name}' is truncated ({} bytes declared, archive says {size})", arr.nbytes());
            }
            arrays.insert(name.trim_end_matches(".npy").to_string(), arr);
        }
        Ok(NpzReader { file, path: path.to_path_buf(), arrays })
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    pub fn names(&self) -> impl Iterator<Item = &str> {
        self.arrays.keys().map(String::as_str)
    }

    pub fn array(&self, name: &str) -> Result<&Array> {
        self.arrays.get(name).ok_or_else(|| anyhow!("{}: no array '{name}' in the dataset", self.path.display()))
    }

    /// Checks that an array has the given type and shape (`None` = any length on that axis).
    pub fn expect(&self, name: &str, dtype: Dtype, shape: &[Option<usize>]) -> Result<&Array> {
        let a = self.array(name)?;
        let ok = a.dtype == dtype && a.shape.len() == shape.len() && a.shape.iter().zip(shape).all(|(s, e)| e.map_or(true, |e| e == *s));
        if !ok {
            bail!("{}: array '{name}' is {:?} {:?}, expected {:?} {:?}", self.path.display(), a.dtype, a.shape, dtype, shape);
        }
        Ok(a)
    }

    /// Reads rows `start..start + out.len() / row_bytes` of an array into `out`.
    pub fn read_rows(&self, a: &Array, start: usize, out: &mut [u8]) -> Result<()> {
        self.file
            .read_exact_at(out, a.data_off + (start * a.row_bytes()) as u64)
            .with_context(|| format!("{}: read failed", self.path.display()))
    }

    pub fn read_all_bytes(&self, name: &str) -> Result<Vec<u8>> {
        let a = self.array(name)?.clone();
        let mut v = vec![0u8; a.nbytes() as usize];
        self.read_rows(&a, 0, &mut v)?;
        Ok(v)
    }

    pub fn read_f32(&self, name: &str) -> Result<Vec<f32>> {
        let a = self.array(name)?.clone();
        let mut v = vec![0f32; a.nbytes() as usize / 4];
        self.read_rows(&a, 0, bytemuck::cast_slice_mut(&mut v))?;
        Ok(v)
    }

    pub fn read_i64(&self, name: &str) -> Result<Vec<i64>> {
        let a = self.array(name)?.clone();
        let mut v = vec![0i64; a.nbytes() as usize / 8];
        self.read_rows(&a, 0, bytemuck::cast_slice_mut(&mut v))?;
        Ok(v)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn npy_headers_are_64_byte_multiples_and_parse_back() {
        for shape in [vec![7], vec![3, 48, 48, 3], vec![0, 8]] {
            let spec = ArraySpec::new("x", Dtype::F32, &shape);
            let h = npy_header(&spec);
            assert_eq!(h.len() % 64, 0);
            let dict = std::str::from_utf8(&h[10..]).unwrap();
            assert_eq!(parse_npy_dict(dict), Some((Dtype::F32, shape)));
        }
    }
}
