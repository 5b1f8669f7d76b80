//! Reading collision meshes: the vertices of an STL file (binary or ASCII), for convex hulls.

use std::path::Path;

use nalgebra::Point3;

/// Reads every vertex of the STL file at `path`, scaled per axis by `scale`, in the mesh's own frame (metres).
pub fn read_stl_vertices(path: &Path, scale: [f64; 3]) -> Result<Vec<Point3<f64>>, String> {
    let mut file = std::fs::File::open(path).map_err(|e| format!("cannot open: {e}"))?;
    let mesh = stl_io::read_stl(&mut file).map_err(|e| format!("not a readable STL file: {e}"))?;
    if mesh.vertices.is_empty() {
        return Err("STL file has no vertices".into());
    }
    let points: Vec<Point3<f64>> = mesh
        .vertices
        .iter()
        .map(|v| Point3::new(v[0] as f64 * scale[0], v[1] as f64 * scale[1], v[2] as f64 * scale[2]))
        .collect();
    if points.iter().any(|p| !p.coords.iter().all(|c| c.is_finite())) {
        return Err("STL file has non-finite vertex coordinates".into());
    }
    Ok(points)
}
