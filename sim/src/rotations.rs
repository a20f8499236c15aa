//! Rotation conversions with exactly the conventions of gymnasium-robotics' `utils/rotations.py`, so the
//! object orientation in observations matches MuJoCo's tasks number for number.

/// Euler angles of a rotation matrix (row-major `m[row][col]`), as `rotations.mat2euler`.
pub fn mat2euler(m: [[f32; 3]; 3]) -> [f32; 3] {
    const EPS4: f32 = f32::EPSILON * 4.0;
    let cy = (m[2][2] * m[2][2] + m[1][2] * m[1][2]).sqrt();
    if cy > EPS4 {
        [-m[1][2].atan2(m[2][2]), -(-m[0][2]).atan2(cy), -m[0][1].atan2(m[0][0])]
    } else {
        [0.0, -(-m[0][2]).atan2(cy), -(-m[1][0]).atan2(m[1][1])]
    }
}

/// The rotation matrix of a unit quaternion `(w, x, y, z)`.
pub fn quat_to_mat(w: f32, x: f32, y: f32, z: f32) -> [[f32; 3]; 3] {
    [
        [1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y - w * z), 2.0 * (x * z + w * y)],
        [2.0 * (x * y + w * z), 1.0 - 2.0 * (x * x + z * z), 2.0 * (y * z - w * x)],
        [2.0 * (x * z - w * y), 2.0 * (y * z + w * x), 1.0 - 2.0 * (x * x + y * y)],
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn identity_has_zero_angles() {
        assert_eq!(mat2euler(quat_to_mat(1.0, 0.0, 0.0, 0.0)), [0.0, 0.0, 0.0]);
    }

    #[test]
    fn rotation_about_z_is_read_back() {
        // 0.3 rad about z: quaternion (cos 0.15, 0, 0, sin 0.15).
        let e = mat2euler(quat_to_mat(0.15f32.cos(), 0.0, 0.0, 0.15f32.sin()));
        assert!((e[2] - 0.3).abs() < 1e-6 && e[0].abs() < 1e-6 && e[1].abs() < 1e-6, "{e:?}");
    }

    #[test]
    fn rotation_about_x_is_read_back() {
        let e = mat2euler(quat_to_mat(0.2f32.cos(), 0.2f32.sin(), 0.0, 0.0));
        assert!((e[0] - 0.4).abs() < 1e-6 && e[1].abs() < 1e-6 && e[2].abs() < 1e-6, "{e:?}");
    }
}
