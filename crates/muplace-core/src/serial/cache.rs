//! The on-disk cache of voxel maps: a built map is kept in a file named by a content hash of everything it
//! depends on (the chain, its limits and actuation, the voxel size, the sampling plan, the map algorithm and
//! muplace's version), and read back instead of rebuilt.
//!
//! **Never trusted.** The file carries a magic number, a format version, the full key the hash was taken of and a
//! CRC-32 of its bytes; a file that is foreign (wrong magic), stale (another version or key), truncated or
//! corrupt (length or checksum wrong) is rebuilt and overwritten, never read. So a hash collision, a file from
//! an older muplace or a half-written file only costs a rebuild.
//!
//! **Atomic.** A map is written to a temporary file in the cache folder and renamed over the target, so a reader
//! sees a whole file or none, and two processes building the same map at once both leave a whole file.
//!
//! **Where.** `--cache DIR` on the command line ([`set_map_cache_dir`]), else the `MUPLACE_CACHE` environment
//! variable (`off` turns the cache off), else the user's cache folder (`$XDG_CACHE_HOME`, `~/.cache`,
//! `~/Library/Caches` or `%LOCALAPPDATA%`) under `muplace/maps`. A folder that cannot be written only means no
//! cache: the map is built as if there were none.
//!
//! The user cache folder is found from the environment by hand (four variables) rather than with a crate: the
//! workspace has none that does it, and the rule is the XDG and platform convention, not logic to maintain.

use std::fmt::Write as _;
use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::sync::RwLock;

use super::chain::{JointKind, SerialChain};
use super::voxel::{VoxelMap, VoxelPlan};

/// The first bytes of a map file.
const MAGIC: &[u8; 8] = b"MUPLVOXM";

/// The file format's version: bump when the layout below changes.
pub const MAP_FORMAT_VERSION: u32 = 1;

/// The map algorithm's version, part of the key: bump when the way a map is built changes its values.
const MAP_ALGORITHM: u32 = 3;

/// Where the caller said maps are cached ([`set_map_cache_dir`]).
#[derive(Debug, Clone)]
enum Chosen {
    /// Not said: the variable, else the user cache folder.
    Unset,
    /// No cache.
    Off,
    /// This folder.
    Dir(PathBuf),
}

static CACHE_DIR: RwLock<Chosen> = RwLock::new(Chosen::Unset);

/// Sets the folder voxel maps are cached in for the rest of the process (`None`: no cache), over the
/// `MUPLACE_CACHE` variable and the user cache folder: the CLI's `--cache DIR`.
pub fn set_map_cache_dir(dir: Option<PathBuf>) {
    if let Ok(mut slot) = CACHE_DIR.write() {
        *slot = dir.map_or(Chosen::Off, Chosen::Dir);
    }
}

/// The folder voxel maps are cached in (module documentation), or `None` when the cache is off.
#[must_use]
pub fn map_cache_dir() -> Option<PathBuf> {
    match CACHE_DIR.read().map(|s| s.clone()) {
        Ok(Chosen::Off) => return None,
        Ok(Chosen::Dir(dir)) => return Some(dir),
        _ => {}
    }
    let var = |name: &str| std::env::var_os(name).filter(|v| !v.is_empty()).map(PathBuf::from);
    if let Some(dir) = var("MUPLACE_CACHE") {
        return (dir.as_os_str() != "off").then_some(dir);
    }
    let user = if cfg!(windows) {
        var("LOCALAPPDATA")
    } else if cfg!(target_os = "macos") {
        var("HOME").map(|h| h.join("Library/Caches"))
    } else {
        var("XDG_CACHE_HOME").or_else(|| var("HOME").map(|h| h.join(".cache")))
    };
    user.map(|u| u.join("muplace").join("maps"))
}

/// Why a cached map file was not used.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum CacheMiss {
    /// There is no file (or it cannot be read).
    Missing,
    /// The file is not a muplace map file.
    Foreign,
    /// The file is a map of another format version, or of another chain or settings.
    Stale,
    /// The file is shorter or longer than its header says.
    Truncated,
    /// The file's checksum does not match its bytes.
    Corrupt,
}

/// The key of a map: every number it depends on, as text with the exact bits of each float.
#[must_use]
pub(crate) fn key(chain: &SerialChain, plan: &VoxelPlan, voxel_mm: f64) -> String {
    let mut k = String::new();
    let bits = |k: &mut String, label: &str, values: &[f64]| {
        let _ = write!(k, "{label}");
        for v in values {
            let _ = write!(k, " {:016x}", v.to_bits());
        }
        k.push('\n');
    };
    let _ = writeln!(k, "muplace {} map algorithm {MAP_ALGORITHM}", env!("CARGO_PKG_VERSION"));
    bits(&mut k, "voxel", &[voxel_mm]);
    for j in chain.joints() {
        let kind = match j.kind {
            JointKind::Revolute => "revolute",
            JointKind::Prismatic => "prismatic",
        };
        let t = j.origin.translation.vector;
        let q = j.origin.rotation.coords;
        bits(&mut k, kind, &[t.x, t.y, t.z, q.x, q.y, q.z, q.w, j.axis.x, j.axis.y, j.axis.z, j.range[0], j.range[1]]);
    }
    let (tail, tip) = chain.tail_and_tip();
    let (t, q) = (tail.translation.vector, tail.rotation.coords);
    bits(&mut k, "tail", &[t.x, t.y, t.z, q.x, q.y, q.z, q.w, tip.x, tip.y, tip.z]);
    bits(&mut k, "actuation", chain.actuation().as_slice());
    for (c, max) in chain.coupled_internal() {
        bits(&mut k, "coupled", c);
        bits(&mut k, "max", &[*max]);
    }
    for m in chain.motor_box() {
        bits(&mut k, "motor", m);
    }
    bits(&mut k, "lo", &plan.lo);
    let _ = writeln!(k, "dims {} {} {} samples {}", plan.dims[0], plan.dims[1], plan.dims[2], plan.samples);
    k
}

/// FNV-1a, 64 bits: the file name of a key (the file repeats the key, so a collision only costs a rebuild).
fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3))
}

/// The file in `dir` a map of `key` is cached in.
#[must_use]
pub(crate) fn path_for(dir: &Path, key: &str) -> PathBuf {
    dir.join(format!("serial-{:016x}.map", fnv1a(key.as_bytes())))
}

/// The bytes of a map file of `map` under `key`.
fn encode(map: &VoxelMap, key: &str) -> Vec<u8> {
    let voxels = map.mu[0].len();
    let mut out = Vec::with_capacity(64 + key.len() + voxels * 12 + map.start.len() * 4);
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&MAP_FORMAT_VERSION.to_le_bytes());
    out.extend_from_slice(&(key.len() as u64).to_le_bytes());
    out.extend_from_slice(key.as_bytes());
    for v in map.lo.iter().chain([&map.voxel_mm]) {
        out.extend_from_slice(&v.to_le_bytes());
    }
    for d in map.dims {
        out.extend_from_slice(&(d as u64).to_le_bytes());
    }
    out.extend_from_slice(&map.samples.to_le_bytes());
    out.extend_from_slice(&(map.start.len() as u64).to_le_bytes());
    for values in &map.mu {
        for v in values {
            out.extend_from_slice(&v.to_le_bytes());
        }
    }
    for s in &map.start {
        out.extend_from_slice(&s.to_le_bytes());
    }
    let crc = crc32fast::hash(&out);
    out.extend_from_slice(&crc.to_le_bytes());
    out
}

/// A little-endian reader over a map file that feeds every byte it reads to the checksum and reports running out
/// as a truncated file. The arrays are read through a small buffer straight into their vectors: the file is never
/// held whole in memory beside the map it becomes.
struct Reader<R> {
    inner: R,
    /// Bytes of the file not read yet.
    left: u64,
    crc: crc32fast::Hasher,
}

/// Bytes per read of an array.
const CHUNK: usize = 1 << 16;

impl<R: std::io::Read> Reader<R> {
    fn fill(&mut self, buf: &mut [u8]) -> Result<(), CacheMiss> {
        if buf.len() as u64 > self.left {
            return Err(CacheMiss::Truncated);
        }
        self.inner.read_exact(buf).map_err(|_| CacheMiss::Truncated)?;
        self.left -= buf.len() as u64;
        self.crc.update(buf);
        Ok(())
    }

    fn bytes<const N: usize>(&mut self) -> Result<[u8; N], CacheMiss> {
        let mut out = [0; N];
        self.fill(&mut out)?;
        Ok(out)
    }

    fn u64(&mut self) -> Result<u64, CacheMiss> {
        self.bytes().map(u64::from_le_bytes)
    }

    fn f64(&mut self) -> Result<f64, CacheMiss> {
        self.u64().map(f64::from_bits)
    }

    /// `n` values of four bytes each, converted by `from`.
    fn values<T>(&mut self, n: usize, from: impl Fn([u8; 4]) -> T) -> Result<Vec<T>, CacheMiss> {
        let mut out = Vec::with_capacity(n);
        let mut chunk = vec![0; CHUNK.min(n * 4)];
        while out.len() < n {
            let buf = &mut chunk[..(n - out.len()).min(CHUNK / 4) * 4];
            self.fill(buf)?;
            out.extend(buf.chunks_exact(4).map(|b| from([b[0], b[1], b[2], b[3]])));
        }
        Ok(out)
    }
}

/// The map in `file` (`len` bytes long), if it is a whole, uncorrupted map file of `key` with the box and samples
/// of `plan`.
///
/// # Errors
/// Why the file was not used ([`CacheMiss`]).
fn decode(
    file: impl std::io::Read,
    len: u64,
    key: &str,
    plan: &VoxelPlan,
    voxel_mm: f64,
) -> Result<VoxelMap, CacheMiss> {
    let mut r = Reader { inner: file, left: len, crc: crc32fast::Hasher::new() };
    if r.bytes::<8>().map_err(|_| CacheMiss::Foreign)? != *MAGIC {
        return Err(CacheMiss::Foreign);
    }
    if u32::from_le_bytes(r.bytes()?) != MAP_FORMAT_VERSION {
        return Err(CacheMiss::Stale);
    }
    if usize::try_from(r.u64()?).ok() != Some(key.len()) {
        return Err(CacheMiss::Stale);
    }
    let mut stored_key = vec![0; key.len()];
    r.fill(&mut stored_key)?;
    if stored_key != key.as_bytes() {
        return Err(CacheMiss::Stale);
    }
    let lo = [r.f64()?, r.f64()?, r.f64()?];
    let voxel = r.f64()?;
    let dims = [r.u64()?, r.u64()?, r.u64()?];
    let samples = r.u64()?;
    let starts = r.u64()?;
    let plan_dims = plan.dims.map(|d| d as u64);
    let same_lo = lo.iter().zip(&plan.lo).all(|(a, b)| a.to_bits() == b.to_bits());
    if !same_lo || voxel.to_bits() != voxel_mm.to_bits() || dims != plan_dims || samples != plan.samples {
        return Err(CacheMiss::Stale);
    }
    let voxels = plan.voxels();
    if starts != 0 && starts != voxels {
        return Err(CacheMiss::Stale);
    }
    // The body's length and the checksum after it, before anything is read into memory.
    if r.left != voxels * 12 + starts * 4 + 4 {
        return Err(CacheMiss::Truncated);
    }
    let n = voxels as usize;
    let mut mu: [Vec<f32>; 3] = Default::default();
    for values in &mut mu {
        *values = r.values(n, f32::from_le_bytes)?;
    }
    let start = r.values(starts as usize, u32::from_le_bytes)?;
    let computed = std::mem::take(&mut r.crc).finalize();
    if u32::from_le_bytes(r.bytes()?) != computed {
        return Err(CacheMiss::Corrupt);
    }
    Ok(VoxelMap { lo, voxel_mm, per_mm: 1.0 / voxel_mm, dims: plan.dims, mu, start, samples })
}

/// The map cached in `dir` under `key`.
///
/// # Errors
/// Why there is none to use ([`CacheMiss`]).
pub(crate) fn load(dir: &Path, key: &str, plan: &VoxelPlan, voxel_mm: f64) -> Result<VoxelMap, CacheMiss> {
    let file = std::fs::File::open(path_for(dir, key)).map_err(|_| CacheMiss::Missing)?;
    let len = file.metadata().map_err(|_| CacheMiss::Missing)?.len();
    decode(file, len, key, plan, voxel_mm)
}

/// Writes `map` to `dir` under `key`, atomically (a temporary file renamed over the target).
///
/// # Errors
/// The I/O error that stopped it (the caller goes on without a cache).
pub(crate) fn store(dir: &Path, key: &str, map: &VoxelMap) -> std::io::Result<PathBuf> {
    std::fs::create_dir_all(dir)?;
    let target = path_for(dir, key);
    let mut file = tempfile::NamedTempFile::new_in(dir)?;
    file.write_all(&encode(map, key))?;
    file.as_file().sync_all()?;
    file.persist(&target).map_err(|e| e.error)?;
    Ok(target)
}
