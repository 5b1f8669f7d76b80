//! Conversions between nalgebra (f64, our model) and rapier's glam math (f32).

use nalgebra::{Isometry3, Matrix3, Quaternion, Translation3, UnitQuaternion, Vector3};
use rapier3d::math::{Matrix as Mat3, Pose, Rotation, Vector};

pub fn pose(iso: &Isometry3<f64>) -> Pose {
    Pose::from_parts(vec3(&iso.translation.vector), rot(&iso.rotation))
}

pub fn vec3(v: &Vector3<f64>) -> Vector {
    Vector::new(v.x as f32, v.y as f32, v.z as f32)
}

pub fn rot(q: &UnitQuaternion<f64>) -> Rotation {
    let q = q.quaternion();
    Rotation::from_xyzw(q.i as f32, q.j as f32, q.k as f32, q.w as f32).normalize()
}

pub fn mat3(m: &Matrix3<f64>) -> Mat3 {
    // glam matrices are column-major.
    Mat3::from_cols_array(&[
        m[(0, 0)] as f32, m[(1, 0)] as f32, m[(2, 0)] as f32,
        m[(0, 1)] as f32, m[(1, 1)] as f32, m[(2, 1)] as f32,
        m[(0, 2)] as f32, m[(1, 2)] as f32, m[(2, 2)] as f32,
    ])
}

pub fn to_iso(p: &Pose) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(p.translation.x as f64, p.translation.y as f64, p.translation.z as f64),
        to_quat(&p.rotation),
    )
}

pub fn to_quat(r: &Rotation) -> UnitQuaternion<f64> {
    UnitQuaternion::new_normalize(Quaternion::new(r.w as f64, r.x as f64, r.y as f64, r.z as f64))
}

pub fn to_vec(v: &Vector) -> Vector3<f64> {
    Vector3::new(v.x as f64, v.y as f64, v.z as f64)
}
