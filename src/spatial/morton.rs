//! Morton (Z-order) ordering of query points: consecutive queries are close in space,
//! so they touch the same parts of a tree (cache) and the previous answer is a good
//! start for the next.

use rayon::prelude::*;

use crate::math::{Aabb, DVec3};

/// Interleaves the bits of three 21-bit integers (a Morton / Z-order key).
fn morton(x: u64, y: u64, z: u64) -> u64 {
    fn spread(mut v: u64) -> u64 {
        v &= 0x1f_ffff;
        v = (v | v << 32) & 0x1f_0000_0000_ffff;
        v = (v | v << 16) & 0x1f_0000_ff00_00ff;
        v = (v | v << 8) & 0x100f_00f0_0f00_f00f;
        v = (v | v << 4) & 0x10c3_0c30_c30c_30c3;
        (v | v << 2) & 0x1249_2492_4924_9249
    }
    spread(x) | spread(y) << 1 | spread(z) << 2
}

/// The query indices (#Q, each once) sorted along a Morton curve over the queries' box.
/// Parallel (rayon's current pool).
pub fn morton_order(queries: &[DVec3]) -> Vec<u32> {
    // 10 bits per axis (a 1024³ grid over the queries: far finer than their spacing)
    // leave the low 32 bits of one u64 for the query's index, so the sort moves and
    // compares single integers.
    const BITS: u32 = 10;
    let bounds = Aabb::from_points(queries);
    let extent = (bounds.max - bounds.min).max(DVec3::splat(f64::MIN_POSITIVE));
    let cells = DVec3::splat(((1u64 << BITS) - 1) as f64);
    let scale = cells / extent;
    let mut keyed: Vec<u64> = queries
        .par_iter()
        .enumerate()
        .map(|(i, p)| {
            let g = ((*p - bounds.min) * scale).clamp(DVec3::ZERO, cells);
            (morton(g.x as u64, g.y as u64, g.z as u64) << 32) | i as u64
        })
        .collect();
    keyed.par_sort_unstable();
    keyed.into_par_iter().map(|k| k as u32).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_permutation_that_follows_the_z_curve() {
        assert_eq!(morton(1, 0, 0), 1);
        assert_eq!(morton(0, 1, 0), 2);
        assert_eq!(morton(0, 0, 1), 4);
        assert_eq!(morton(3, 3, 3), 63);
        // The eight corners of a cube come out in Z order, whatever order they came in.
        let corners: Vec<DVec3> = [7, 2, 5, 0, 3, 6, 1, 4]
            .iter()
            .map(|&k| DVec3::new(f64::from(k & 1), f64::from(k >> 1 & 1), f64::from(k >> 2)))
            .collect();
        let order = morton_order(&corners);
        let keys: Vec<u32> = order
            .iter()
            .map(|&i| {
                let p = corners[i as usize];
                p.x as u32 | (p.y as u32) << 1 | (p.z as u32) << 2
            })
            .collect();
        assert_eq!(keys, (0..8).collect::<Vec<u32>>());
        // NaN and infinite coordinates still give a permutation (clamped cells).
        let odd = [DVec3::NAN, DVec3::INFINITY, DVec3::ZERO];
        let mut o = morton_order(&odd);
        o.sort_unstable();
        assert_eq!(o, vec![0, 1, 2]);
    }
}
