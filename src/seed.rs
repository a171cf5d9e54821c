//! Seeds derived from a run's seed and names, so that maps and units get distinct,
//! repeatable random streams.

/// A stable 64-bit hash of a name (FNV-1a).
pub fn name_hash(name: &str) -> u64 {
    name.bytes().fold(0xcbf2_9ce4_8422_2325, |h, b| {
        (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

/// The seed of unit `k` of `name` in a run seeded `seed`: distinct per seed, unit and name
/// (splitmix64's finaliser over their mix).
pub fn unit_seed(seed: u64, k: u32, name: &str) -> u64 {
    let mut x = seed ^ name_hash(name) ^ (u64::from(k) + 1).wrapping_mul(0x9e37_79b9_7f4a_7c15);
    x = (x ^ (x >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    x = (x ^ (x >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    x ^ (x >> 31)
}

/// A number in [0, 1) from 32 bits, well mixed (the "lowbias32" finaliser), for
/// deterministic textures and placements.
pub fn unit_from_bits(bits: u32) -> f32 {
    let mut h = bits;
    h ^= h >> 16;
    h = h.wrapping_mul(0x7feb_352d);
    h ^= h >> 15;
    h = h.wrapping_mul(0x846c_a68b);
    h ^= h >> 16;
    (h >> 8) as f32 / (1u32 << 24) as f32
}
