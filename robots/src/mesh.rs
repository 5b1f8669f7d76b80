//! Reading collision meshes: the vertices of an STL file (binary or ASCII), for convex hulls.

use std::collections::HashSet;
use std::hash::{BuildHasherDefault, Hasher};
use std::path::Path;

use nalgebra::Point3;

/// Reads every distinct vertex of the STL file at `path` (in the order of first use, as `stl_io` indexes
/// them), scaled per axis by `scale`, in the mesh's own frame (metres).
///
/// Binary files are read here: the whole file at once, distinct vertices found by their bit patterns in a hash set with a cheap hasher
/// (measured ~2× faster loading of the five robots than `stl_io`'s hash map over a buffered reader, for the
/// same vertices in the same order). ASCII files go through `stl_io`.
pub fn read_stl_vertices(path: &Path, scale: [f64; 3]) -> Result<Vec<Point3<f64>>, String> {
    let bytes = std::fs::read(path).map_err(|e| format!("cannot open: {e}"))?;
    let vertices: Vec<[f32; 3]> = match binary_vertices(&bytes) {
        Some(v) => distinct_in_first_use_order(v),
        None => {
            let mesh = stl_io::read_stl(&mut std::io::Cursor::new(&bytes))
                .map_err(|e| format!("not a readable STL file: {e}"))?;
            mesh.vertices.iter().map(|v| v.0).collect()
        }
    };
    if vertices.is_empty() {
        return Err("STL file has no vertices".into());
    }
    let points: Vec<Point3<f64>> = vertices
        .iter()
        .map(|v| Point3::new(v[0] as f64 * scale[0], v[1] as f64 * scale[1], v[2] as f64 * scale[2]))
        .collect();
    if points.iter().any(|p| !p.coords.iter().all(|c| c.is_finite())) {
        return Err("STL file has non-finite vertex coordinates".into());
    }
    Ok(points)
}

/// The triangle corners of a binary STL file (80-byte header, triangle count, 50 bytes per triangle: normal,
/// three corners, attribute), or `None` when the file is not one (its size does not match the count).
fn binary_vertices(bytes: &[u8]) -> Option<Vec<[f32; 3]>> {
    let count = u32::from_le_bytes(bytes.get(80..84)?.try_into().ok()?) as usize;
    if count.checked_mul(50)?.checked_add(84)? != bytes.len() {
        return None;
    }
    let f = |b: &[u8]| f32::from_le_bytes([b[0], b[1], b[2], b[3]]);
    let mut out = Vec::with_capacity(3 * count);
    for tri in bytes[84..].chunks_exact(50) {
        for corner in tri[12..48].chunks_exact(12) {
            out.push([f(&corner[0..4]), f(&corner[4..8]), f(&corner[8..12])]);
        }
    }
    Some(out)
}

/// Distinct vertices (equal bit patterns are one vertex) in the order of their first occurrence.
fn distinct_in_first_use_order(corners: Vec<[f32; 3]>) -> Vec<[f32; 3]> {
    let mut seen: HashSet<[u32; 3], BuildHasherDefault<BitsHasher>> =
        HashSet::with_capacity_and_hasher(corners.len() / 4, BuildHasherDefault::default());
    corners.into_iter().filter(|v| seen.insert(v.map(f32::to_bits))).collect()
}

/// A multiply-rotate hasher for vertex bit patterns (not resistant to chosen collisions, which a mesh file
/// can only use to slow its own loading down).
#[derive(Default)]
struct BitsHasher(u64);

impl Hasher for BitsHasher {
    fn finish(&self) -> u64 {
        self.0
    }

    fn write(&mut self, bytes: &[u8]) {
        for chunk in bytes.chunks(4) {
            let mut word = [0u8; 4];
            word[..chunk.len()].copy_from_slice(chunk);
            self.write_u32(u32::from_le_bytes(word));
        }
    }

    fn write_u32(&mut self, x: u32) {
        self.0 = (self.0.rotate_left(5) ^ u64::from(x)).wrapping_mul(0x51_7c_c1_b7_27_22_0a_95);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The shipped robots' meshes read the same, vertex for vertex, as through `stl_io`.
    #[test]
    fn binary_meshes_read_as_stl_io_reads_them() {
        let data = crate::DataDir::resolve(None).expect("data directory");
        let mut files = 0;
        let mut stack = vec![data.robots_dir()];
        while let Some(dir) = stack.pop() {
            for entry in std::fs::read_dir(&dir).expect("dir").flatten() {
                let path = entry.path();
                if path.is_dir() {
                    stack.push(path);
                } else if path.extension().is_some_and(|e| e.eq_ignore_ascii_case("stl")) {
                    let ours = read_stl_vertices(&path, [1.0; 3]).expect("ours");
                    let mesh = stl_io::read_stl(&mut std::fs::File::open(&path).expect("open")).expect("stl_io");
                    let theirs: Vec<Point3<f64>> =
                        mesh.vertices.iter().map(|v| Point3::new(v[0] as f64, v[1] as f64, v[2] as f64)).collect();
                    assert_eq!(ours, theirs, "{}", path.display());
                    files += 1;
                }
            }
        }
        assert!(files > 20, "only {files} STL files found");
    }
}
