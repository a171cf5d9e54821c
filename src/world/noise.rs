//! Deterministic value noise (integer hashing, no global state), for terrain detail.

/// A 32-bit integer hash (lowbias32 by Chris Wellons).
fn hash(mut x: u32) -> u32 {
    x ^= x >> 16;
    x = x.wrapping_mul(0x7feb_352d);
    x ^= x >> 15;
    x = x.wrapping_mul(0x846c_a68b);
    x ^ (x >> 16)
}

fn lattice(seed: u32, ix: i32, iy: i32) -> f32 {
    let h = hash(seed ^ hash(ix as u32 ^ hash(iy as u32).wrapping_mul(0x9e37_79b9)));
    (h as f32 / u32::MAX as f32) * 2.0 - 1.0
}

/// Smooth value noise in [-1, 1] with features about one unit apart.
pub fn value_noise(seed: u32, x: f32, y: f32) -> f32 {
    let (fx, fy) = (x.floor(), y.floor());
    let (ix, iy) = (fx as i32, fy as i32);
    let (tx, ty) = (x - fx, y - fy);
    let (sx, sy) = (tx * tx * (3.0 - 2.0 * tx), ty * ty * (3.0 - 2.0 * ty));
    let a = lattice(seed, ix, iy);
    let b = lattice(seed, ix + 1, iy);
    let c = lattice(seed, ix, iy + 1);
    let d = lattice(seed, ix + 1, iy + 1);
    let top = a + (b - a) * sx;
    let bottom = c + (d - c) * sx;
    top + (bottom - top) * sy
}

/// Two octaves of value noise at `scale_m` metres per feature, in about [-1, 1].
pub fn fbm(seed: u32, x: f32, y: f32, scale_m: f32) -> f32 {
    let (u, v) = (x / scale_m, y / scale_m);
    0.67 * value_noise(seed, u, v) + 0.33 * value_noise(seed.wrapping_add(17), 2.0 * u, 2.0 * v)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn noise_is_bounded_and_continuous() {
        let mut prev = value_noise(3, 0.0, 0.5);
        for i in 1..1000 {
            let v = value_noise(3, i as f32 * 0.01, 0.5);
            assert!((-1.0..=1.0).contains(&v));
            assert!((v - prev).abs() < 0.1);
            prev = v;
        }
    }
}
