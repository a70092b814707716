//! The ten sums of the faces' tetrahedra (the parent's `triangle_integrals`), four
//! faces per step, and the lab's point-mass sums, four vertices per step, written out
//! for AVX2 (x86_64).
//!
//! The portable kernel in the parent module leaves the gathering of the corners into
//! lanes to the compiler, which builds each lane vector from scalar loads, inserts and
//! scalar subtractions of the reference. Here each corner is read as one 256-bit load
//! of (x, y, z, next x) from the flat coordinate array, four such rows are transposed
//! into x, y and z lanes by unpacks and 128-bit permutes (7 shuffles for the four), and
//! the reference is subtracted from the lanes. The arithmetic is the parent's, with
//! fused multiply–adds. On an AVX-512 machine the same code is compiled for that
//! target, whose 32 vector registers leave fewer values spilled to the stack. The
//! last vertex's row would read past the array, so a group of four faces that uses it
//! is summed by the scalar formula instead.
//!
//! `cargo bench --bench collide -- mass_properties` times it against the portable
//! kernel (the README's performance table has the figures): the loads of the gathered
//! corners, not the arithmetic, bound the loop.
//!
//! Safe code throughout: `pulp` hands out the instruction set as a token found at run
//! time, and its intrinsics take the token.

use std::arch::x86_64::__m256d;

use pulp::x86::{V3, V4};

use super::{add, add_point_sums, triangle_integrals};
use crate::math::DVec3;

/// The ten sums over `faces` with the corners relative to `reference`, or None on a
/// processor without the x86-64-v3 set (AVX2, FMA, …; the caller then runs the
/// portable kernel).
pub(super) fn face_sums(
    positions: &[DVec3],
    reference: DVec3,
    faces: &[[u32; 3]],
) -> Option<[f64; 10]> {
    run(|simd| Kernel::new(simd, positions, reference, faces))
}

/// Runs the kernel that `make` builds for the AVX2 token, compiled for AVX-512 where
/// the processor has it, else for AVX2; None without the x86-64-v3 set.
fn run<K: pulp::NullaryFnOnce>(make: impl FnOnce(V3) -> K) -> Option<K::Output> {
    if let Some(v4) = V4::try_new() {
        return Some(v4.vectorize(make(*v4)));
    }
    V3::try_new().map(|v3| v3.vectorize(make(v3)))
}

/// `p` as three lanes of four equal values (x, y, z).
#[inline(always)]
fn splat(simd: V3, p: DVec3) -> [__m256d; 3] {
    let avx = simd.avx;
    [
        avx._mm256_set1_pd(p.x),
        avx._mm256_set1_pd(p.y),
        avx._mm256_set1_pd(p.z),
    ]
}

/// The arguments of one run of the kernel, with the AVX2 token.
pub(super) struct Kernel<'a> {
    simd: V3,
    /// `positions` as x0, y0, z0, x1, …: a corner is the four values from 3·i.
    flat: &'a [f64],
    positions: &'a [DVec3],
    reference: DVec3,
    faces: &'a [[u32; 3]],
}

impl<'a> Kernel<'a> {
    pub(super) fn new(
        simd: V3,
        positions: &'a [DVec3],
        reference: DVec3,
        faces: &'a [[u32; 3]],
    ) -> Self {
        Self {
            simd,
            flat: bytemuck::cast_slice(positions),
            positions,
            reference,
            faces,
        }
    }
}

/// Vertex `i` as (x, y, z, ·) in one load. The caller makes sure that `i` is not the
/// last vertex, whose fourth value would lie past the array. The check here stays as
/// a safety net (the compiler keeps it as a cheap select): were the caller wrong, the
/// row would be all zeros, the vertex taken at the origin, and debug builds stop.
#[inline(always)]
fn row(flat: &[f64], i: u32) -> __m256d {
    let k = 3 * i as usize;
    debug_assert!(
        k + 4 <= flat.len(),
        "vertex {i} is the last: its row would read past the array"
    );
    match flat.get(k..k + 4).and_then(<[f64]>::first_chunk::<4>) {
        Some(r) => bytemuck::cast(*r),
        None => bytemuck::cast([0.0; 4]),
    }
}

/// Corner `k` of four faces as x, y and z lanes, relative to the reference `r`.
#[inline(always)]
fn corners(
    simd: V3,
    flat: &[f64],
    r: [__m256d; 3],
    faces: &[[u32; 3]; 4],
    k: usize,
) -> [__m256d; 3] {
    let avx = simd.avx;
    // Written out: `faces.map(…)` is not inlined here and would pass the vectors
    // through memory.
    let r0 = row(flat, faces[0][k]);
    let r1 = row(flat, faces[1][k]);
    let r2 = row(flat, faces[2][k]);
    let r3 = row(flat, faces[3][k]);
    // (x0 x1 | z0 z1), (y0 y1 | w0 w1), (x2 x3 | z2 z3), (y2 y3 | w2 w3).
    let t0 = avx._mm256_unpacklo_pd(r0, r1);
    let t1 = avx._mm256_unpackhi_pd(r0, r1);
    let t2 = avx._mm256_unpacklo_pd(r2, r3);
    let t3 = avx._mm256_unpackhi_pd(r2, r3);
    let x = avx._mm256_permute2f128_pd::<0x20>(t0, t2);
    let y = avx._mm256_permute2f128_pd::<0x20>(t1, t3);
    let z = avx._mm256_permute2f128_pd::<0x31>(t0, t2);
    [
        avx._mm256_sub_pd(x, r[0]),
        avx._mm256_sub_pd(y, r[1]),
        avx._mm256_sub_pd(z, r[2]),
    ]
}

/// p·gp + q·gq + s·gs, four faces wide.
#[inline(always)]
fn dot3(simd: V3, [p, q, s]: [__m256d; 3], [gp, gq, gs]: [__m256d; 3]) -> __m256d {
    let fma = simd.fma;
    fma._mm256_fmadd_pd(
        p,
        gp,
        fma._mm256_fmadd_pd(q, gq, simd.avx._mm256_mul_pd(s, gs)),
    )
}

impl pulp::NullaryFnOnce for Kernel<'_> {
    type Output = [f64; 10];

    // Inlined into pulp's target-feature function, with every helper above, so that
    // the intrinsics compile to single instructions. No intrinsic sits in a closure:
    // a closure does not take on those target features, and each intrinsic in it
    // would become a call (ten times slower, measured).
    #[inline(always)]
    fn call(self) -> [f64; 10] {
        let Self {
            simd,
            flat,
            positions,
            reference,
            faces,
        } = self;
        let (avx, fma) = (simd.avx, simd.fma);
        let r = splat(simd, reference);
        let mut acc = [avx._mm256_setzero_pd(); 10];
        let corner = |i: u32| positions[i as usize] - reference;
        // The groups of four that use the last vertex, summed one face at a time
        // (usually few; a fan of faces about a vertex added last makes more).
        let mut total = [0.0; 10];
        let last = positions.len().saturating_sub(1) as u32;
        let chunks = faces.chunks_exact(4);
        let rest = chunks.remainder();
        for four in chunks.filter_map(<[[u32; 3]]>::first_chunk::<4>) {
            // One test for the four (their largest index), rather than a fallback in
            // each row: a fallback that reads the vertex's three values is compiled
            // into every row as a blend, and one out of line spills the registers
            // around it (each about a third slower, measured).
            if four.as_flattened().iter().fold(0, |m, &v| m.max(v)) >= last {
                for &[a, b, c] in four {
                    total = add(total, triangle_integrals(corner(a), corner(b), corner(c)));
                }
                continue;
            }
            let [ax, ay, az] = corners(simd, flat, r, four, 0);
            let [bx, by, bz] = corners(simd, flat, r, four, 1);
            let [cx, cy, cz] = corners(simd, flat, r, four, 2);
            // det = a·((b − a) × (c − a)), six times the signed volume of (reference,
            // a, b, c), with the edges as in `triangle_integrals`.
            let (ux, uy, uz) = (
                avx._mm256_sub_pd(bx, ax),
                avx._mm256_sub_pd(by, ay),
                avx._mm256_sub_pd(bz, az),
            );
            let (vx, vy, vz) = (
                avx._mm256_sub_pd(cx, ax),
                avx._mm256_sub_pd(cy, ay),
                avx._mm256_sub_pd(cz, az),
            );
            let nx = fma._mm256_fmsub_pd(uy, vz, avx._mm256_mul_pd(uz, vy));
            let ny = fma._mm256_fmsub_pd(uz, vx, avx._mm256_mul_pd(ux, vz));
            let nz = fma._mm256_fmsub_pd(ux, vy, avx._mm256_mul_pd(uy, vx));
            let det = dot3(simd, [ax, ay, az], [nx, ny, nz]);
            let sx = avx._mm256_add_pd(avx._mm256_add_pd(ax, bx), cx);
            let sy = avx._mm256_add_pd(avx._mm256_add_pd(ay, by), cy);
            let sz = avx._mm256_add_pd(avx._mm256_add_pd(az, bz), cz);
            let (x, y, z) = ([ax, bx, cx], [ay, by, cy], [az, bz, cz]);
            // a aᵀ + b bᵀ + c cᵀ + s sᵀ: xx, yy, zz, xy, yz, zx.
            let second = [
                fma._mm256_fmadd_pd(sx, sx, dot3(simd, x, x)),
                fma._mm256_fmadd_pd(sy, sy, dot3(simd, y, y)),
                fma._mm256_fmadd_pd(sz, sz, dot3(simd, z, z)),
                fma._mm256_fmadd_pd(sx, sy, dot3(simd, x, y)),
                fma._mm256_fmadd_pd(sy, sz, dot3(simd, y, z)),
                fma._mm256_fmadd_pd(sz, sx, dot3(simd, z, x)),
            ];
            acc[0] = avx._mm256_add_pd(acc[0], det);
            acc[1] = fma._mm256_fmadd_pd(det, sx, acc[1]);
            acc[2] = fma._mm256_fmadd_pd(det, sy, acc[2]);
            acc[3] = fma._mm256_fmadd_pd(det, sz, acc[3]);
            for (a, t) in acc[4..].iter_mut().zip(second) {
                *a = fma._mm256_fmadd_pd(det, t, *a);
            }
        }
        let lanes = acc.map(|v| bytemuck::cast::<__m256d, [f64; 4]>(v).iter().sum());
        total = add(total, lanes);
        for &[a, b, c] in rest {
            total = add(total, triangle_integrals(corner(a), corner(b), corner(c)));
        }
        total
    }
}

/// The point sums of [`super::point_sums`] (Σr, then Σ r rᵀ as xx, yy, zz, xy, yz, zx)
/// of `points` relative to `origin`, four points per step; None without the
/// x86-64-v3 set.
pub(super) fn point_sums(points: &[DVec3], origin: DVec3) -> Option<[f64; 9]> {
    run(|simd| PointKernel::new(simd, points, origin))
}

/// The arguments of one run of the point kernel, with the AVX2 token.
pub(super) struct PointKernel<'a> {
    simd: V3,
    flat: &'a [f64],
    points: &'a [DVec3],
    origin: DVec3,
}

impl<'a> PointKernel<'a> {
    pub(super) fn new(simd: V3, points: &'a [DVec3], origin: DVec3) -> Self {
        Self {
            simd,
            flat: bytemuck::cast_slice(points),
            points,
            origin,
        }
    }
}

impl pulp::NullaryFnOnce for PointKernel<'_> {
    type Output = [f64; 9];

    // Inlined into the target-feature function, as the face kernel's `call`.
    #[inline(always)]
    fn call(self) -> [f64; 9] {
        let Self {
            simd,
            flat,
            points,
            origin,
        } = self;
        let (avx, fma) = (simd.avx, simd.fma);
        let o = splat(simd, origin);
        let mut acc = [avx._mm256_setzero_pd(); 9];
        // The groups of four stop before the last point (its row would read past the
        // array); the rest is summed one by one.
        let groups = points.len().saturating_sub(1) / 4;
        for g in 0..groups {
            // The four consecutive points as the corner 0 of four one-corner "faces".
            let i = 4 * g as u32;
            let four = [[i; 3], [i + 1; 3], [i + 2; 3], [i + 3; 3]];
            let [x, y, z] = corners(simd, flat, o, &four, 0);
            acc[0] = avx._mm256_add_pd(acc[0], x);
            acc[1] = avx._mm256_add_pd(acc[1], y);
            acc[2] = avx._mm256_add_pd(acc[2], z);
            acc[3] = fma._mm256_fmadd_pd(x, x, acc[3]);
            acc[4] = fma._mm256_fmadd_pd(y, y, acc[4]);
            acc[5] = fma._mm256_fmadd_pd(z, z, acc[5]);
            acc[6] = fma._mm256_fmadd_pd(x, y, acc[6]);
            acc[7] = fma._mm256_fmadd_pd(y, z, acc[7]);
            acc[8] = fma._mm256_fmadd_pd(z, x, acc[8]);
        }
        let total = acc.map(|v| bytemuck::cast::<__m256d, [f64; 4]>(v).iter().sum());
        add_point_sums(total, &points[4 * groups..], origin)
    }
}
