//! Time of impact of body 1 (through its proxy) and body 2 moving rigidly: the lab's
//! two methods, kept to show why they fail, and conservative advancement.
//!
//! - `fixed-step`: step t by dt and stop at the first step where a vertex of one is
//!   inside the other. Misses edge–edge contacts and thin parts between steps.
//! - `sdf`: the lab's adaptive step `|min_sdf| / (8 |U1 − U2|)`, then bisection once
//!   the sign flips. It ignores rotation, so it is not conservative (`conservative:
//!   false`), and tests vertices only.
//! - `ca`: conservative advancement [Mirtich 1996; the FCL and parry implementations]:
//!   the exact distance d between the proxy and body 2 (a simultaneous BVH–BVH walk with
//!   exact triangle–triangle distances), then a step d / μ with μ a true bound on how
//!   fast any two points approach ([`Proxy::approach_speed_bound`]). No contact can
//!   happen within a step, so the time found is never after the first contact; it stops
//!   when d < tolerance.

use serde::Serialize;

use crate::math::{Aabb, DVec3};
use crate::mesh::MeshError;
use crate::primitives::triangle_distance;
use crate::sdf::Signer;
use crate::spatial::Bvh;

use super::body::Body;
use super::motion::Pose;
use super::proxy::{Proxy, ProxyKind, body_signed_distance};

/// The relative error of conservative advancement's distance while the bodies are
/// far apart (its steps use the lower bound `d / (1 + ε)`).
const CA_RELATIVE_ERROR: f64 = 0.25;

/// The time-of-impact methods.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum ToiMethod {
    /// The lab's fixed step with a vertex-inside test.
    FixedStep,
    /// The lab's SDF-driven step with bisection (not conservative).
    Sdf,
    /// Conservative advancement with the exact distance.
    Ca,
}

impl ToiMethod {
    /// Every method.
    pub const ALL: [Self; 3] = [Self::FixedStep, Self::Sdf, Self::Ca];

    /// The CLI name.
    pub fn id(self) -> &'static str {
        match self {
            Self::FixedStep => "fixed-step",
            Self::Sdf => "sdf",
            Self::Ca => "ca",
        }
    }

    /// The method named `id`.
    pub fn from_id(id: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|m| m.id() == id)
    }
}

/// How a search runs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ToiSettings {
    /// The method.
    pub method: ToiMethod,
    /// Seconds searched from t = 0.
    pub horizon: f64,
    /// Contact distance (mesh units).
    pub tolerance: f64,
    /// The fixed step (seconds), for `fixed-step`.
    pub dt: f64,
    /// Iterations at most (the search gives up with no result past it).
    pub max_iterations: usize,
}

/// One iteration of a search.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct TraceRow {
    /// The time tested.
    pub t: f64,
    /// The distance there: the exact proxy–body distance for `ca`; the least SDF over
    /// the tested vertices for `sdf` and `fixed-step` (for `fixed-step` the gap between
    /// bounding spheres while they are apart, a lower bound, as the vertex test is
    /// skipped then).
    pub distance: f64,
    /// The step taken from there (0 at the last row).
    pub step: f64,
}

/// The answer of a search.
#[derive(Debug, Clone, PartialEq)]
pub struct Impact {
    /// The method used.
    pub method: ToiMethod,
    /// The proxy used for body 1.
    pub proxy: ProxyKind,
    /// The time of impact, or None when there is no contact within the horizon (or the
    /// iterations ran out: see `gave_up`).
    pub toi: Option<f64>,
    /// The contact point (world, at the TOI).
    pub contact_point: Option<DVec3>,
    /// The unit contact normal, from body 1 towards body 2.
    pub contact_normal: Option<DVec3>,
    /// The distance (or least SDF) at the TOI.
    pub distance_at_toi: Option<f64>,
    /// Iterations (distance evaluations).
    pub iterations: usize,
    /// Whether the method's steps are guaranteed not to pass the first contact.
    pub conservative: bool,
    /// Whether the search stopped at `max_iterations` before reaching the horizon.
    pub gave_up: bool,
    /// Every iteration.
    pub trace: Vec<TraceRow>,
}

/// A search's failure.
#[derive(Debug, thiserror::Error)]
pub enum ToiError {
    /// A proxy could not be built.
    #[error("the proxy of body 1 could not be built: {0}")]
    Proxy(#[from] MeshError),
    /// Invalid settings.
    #[error("{0}")]
    Settings(String),
    /// Body 1 is not a solid, so it cannot be its own proxy (its SDF sign and its
    /// mass mean nothing).
    #[error(
        "body 1 ({mesh}) cannot be its own proxy: {why}; use the sphere, aabb or obb proxy, or repair the mesh"
    )]
    NotSolid {
        /// Body 1's mesh.
        mesh: String,
        /// Why it is not a solid.
        why: String,
    },
    /// Stopped by the caller's stop test ([`Query::with_stop`]).
    #[error("cancelled")]
    Cancelled,
}

/// The most steps a fixed-step search may take over its horizon (each may test every
/// vertex of both bodies).
pub const MAX_FIXED_STEPS: f64 = 100_000.0;

/// The closest pair between two bodies' surfaces (world).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Separation {
    /// The distance (0 when they touch or cross).
    pub distance: f64,
    /// The closest point on body 1's proxy.
    pub on_1: DVec3,
    /// The closest point on body 2.
    pub on_2: DVec3,
}

impl Separation {
    /// The unit direction from body 1 towards body 2 along the pair, when the pair is
    /// apart.
    pub fn normal(&self) -> Option<DVec3> {
        (self.on_2 - self.on_1).try_normalize()
    }
}

/// The exact distance between triangle trees `a` (at pose `pa`) and `b` (at `pb`),
/// with the closest pair in world coordinates. Boxes of `b` are mapped into `a`'s frame
/// as the axis-aligned box of the rotated box (centre mapped, half extents by |R|).
pub fn tree_distance(a: &Bvh, pa: &Pose, b: &Bvh, pb: &Pose) -> Option<Separation> {
    tree_distance_within(a, pa, b, pb, 0.0)
}

/// [`tree_distance`] to a relative error: node pairs whose box gap is within a factor
/// `1 + relative_error` of the best pair found are not opened, so the distance
/// returned, d, lies in [d_true, (1 + relative_error)·d_true] and the pair is a real
/// pair at distance d. `d / (1 + relative_error)` is then a lower bound of the true
/// distance — all that a conservative step needs, at a fraction of the cost while the
/// bodies are far apart.
pub fn tree_distance_within(
    a: &Bvh,
    pa: &Pose,
    b: &Bvh,
    pb: &Pose,
    relative_error: f64,
) -> Option<Separation> {
    tree_distance_seeded(a, pa, b, pb, relative_error, None).map(|(s, _)| s)
}

/// A pair of triangles, each in its own tree's frame: the closest pair of one query,
/// the warm start of the next.
type TrianglePairSeed = ([DVec3; 3], [DVec3; 3]);

/// [`tree_distance_within`] that starts from the distance of `seed` (the closest pair
/// of a nearby pose: an upper bound that prunes from the first node), and returns the
/// closest pair as the next seed.
fn tree_distance_seeded(
    a: &Bvh,
    pa: &Pose,
    b: &Bvh,
    pb: &Pose,
    relative_error: f64,
    seed: Option<TrianglePairSeed>,
) -> Option<(Separation, TrianglePairSeed)> {
    let shrink = 1.0 / (1.0 + relative_error.max(0.0));
    let rel = pa.inverse().then_after(pb);
    let r = rel.rotation;
    let abs_r = crate::math::DMat3::from_cols(r.x_axis.abs(), r.y_axis.abs(), r.z_axis.abs());
    let mut best: Option<(f64, DVec3, DVec3)> = None;
    let mut best_pair: Option<TrianglePairSeed> = None;
    if let Some((s, t)) = seed {
        let pair = triangle_distance(s, t.map(|p| rel.apply(p)));
        best = Some((pair.distance, pair.on_first, pair.on_second));
        best_pair = Some((s, t));
    }
    let start = best.map_or(f64::INFINITY, |(d, _, _)| d * shrink);
    // Two lower bounds of the gap, the larger kept: the boxes (b's box rotated into
    // a's frame grows by |R|, up to √3 for 45°), and the boxes' bounding spheres (which
    // do not grow under rotation).
    let bound = |x: &Aabb, y: &Aabb| {
        let cy = rel.apply(y.center());
        let (hx, hy0) = ((x.max - x.min) * 0.5, (y.max - y.min) * 0.5);
        let hy = abs_r * hy0;
        let gap = ((x.center() - cy).abs() - hx - hy).max(DVec3::ZERO);
        let spheres = x.center().distance(cy) - hx.length() - hy0.length();
        gap.length().max(spheres)
    };
    a.visit_pairs(b, start, bound, |s, t| {
        let moved = [rel.apply(t[0]), rel.apply(t[1]), rel.apply(t[2])];
        let limit = best.map_or(f64::INFINITY, |(d, _, _)| d * shrink);
        // The gap between the two triangles' boxes first: far cheaper than the exact
        // test, and most pairs of a leaf pair end there.
        let lo = s[0].min(s[1]).min(s[2]);
        let hi = s[0].max(s[1]).max(s[2]);
        let lo2 = moved[0].min(moved[1]).min(moved[2]);
        let hi2 = moved[0].max(moved[1]).max(moved[2]);
        if (lo - hi2).max(lo2 - hi).max(DVec3::ZERO).length_squared() >= limit * limit {
            return limit;
        }
        let pair = triangle_distance(*s, moved);
        if best.is_none_or(|(d, _, _)| pair.distance < d) {
            best = Some((pair.distance, pair.on_first, pair.on_second));
            best_pair = Some((*s, *t));
        }
        best.map_or(f64::INFINITY, |(d, _, _)| d * shrink)
    });
    let (distance, p, q) = best?;
    Some((
        Separation {
            distance,
            on_1: pa.apply(p),
            on_2: pa.apply(q),
        },
        best_pair?,
    ))
}

/// A collision query between body 1 (through a proxy) and body 2.
pub struct Query<'a> {
    /// Body 1.
    pub body1: &'a Body,
    /// Body 2.
    pub body2: &'a Body,
    /// Body 1's proxy.
    pub proxy: Proxy,
    signer1: Signer<'a>,
    signer2: Signer<'a>,
    /// The closest triangle pair of the last tree query: the next one starts from it.
    seed: std::cell::Cell<Option<TrianglePairSeed>>,
    /// Asked once per iteration: true stops the search (a GUI's Cancel).
    stop: Option<&'a dyn Fn() -> bool>,
}

impl std::fmt::Debug for Query<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Query")
            .field("proxy", &self.proxy.kind())
            .finish_non_exhaustive()
    }
}

impl<'a> Query<'a> {
    /// Prepares a query (builds the proxy and the sign helpers). The mesh proxy needs
    /// body 1 to be a solid ([`ToiError::NotSolid`]).
    pub fn new(body1: &'a Body, body2: &'a Body, proxy: ProxyKind) -> Result<Self, ToiError> {
        if proxy == ProxyKind::Mesh
            && let Some(why) = &body1.solid_problem
        {
            return Err(ToiError::NotSolid {
                mesh: body1.mesh_name.clone(),
                why: why.clone(),
            });
        }
        Ok(Self {
            body1,
            body2,
            proxy: Proxy::new(proxy, body1)?,
            signer1: body1.signer(),
            signer2: body2.signer(),
            seed: std::cell::Cell::new(None),
            stop: None,
        })
    }

    /// The same query, stopped with [`ToiError::Cancelled`] when `stop()` turns true
    /// (it is asked once per iteration).
    #[must_use]
    pub fn with_stop(mut self, stop: &'a dyn Fn() -> bool) -> Self {
        self.stop = Some(stop);
        self
    }

    fn check_stop(&self) -> Result<(), ToiError> {
        if self.stop.is_some_and(|f| f()) {
            Err(ToiError::Cancelled)
        } else {
            Ok(())
        }
    }

    /// The exact distance between the proxy and body 2 at `t`.
    pub fn separation(&self, t: f64) -> Result<Separation, ToiError> {
        self.separation_within(t, 0.0)
    }

    /// The distance between the proxy and body 2 at `t` to a relative error (see
    /// [`tree_distance_within`]; the sphere proxy is always exact).
    pub fn separation_within(&self, t: f64, relative_error: f64) -> Result<Separation, ToiError> {
        let p2 = self.body2.pose(t);
        let p1 = self.body1.pose(t);
        let none = || Separation {
            distance: f64::INFINITY,
            on_1: DVec3::ZERO,
            on_2: DVec3::ZERO,
        };
        Ok(match &self.proxy {
            Proxy::Sphere { center, radius } => {
                let c = p1.apply(*center);
                let local = p2.inverse().apply(c);
                match self.body2.bvh.closest(local) {
                    Some(hit) => {
                        let q = p2.apply(hit.closest.point);
                        let d = hit.closest.distance_squared.sqrt();
                        let dir = (q - c).try_normalize().unwrap_or(DVec3::X);
                        Separation {
                            distance: (d - radius).max(0.0),
                            on_1: c + dir * radius.min(d),
                            on_2: q,
                        }
                    }
                    None => none(),
                }
            }
            Proxy::Aabb => {
                let shape = Proxy::world_aabb(self.body1, t);
                let bvh = Bvh::new(&shape.mesh()?);
                // The box changes with t: no seed from the last one.
                tree_distance_within(&bvh, &Pose::IDENTITY, &self.body2.bvh, &p2, relative_error)
                    .unwrap_or_else(none)
            }
            Proxy::Obb { bvh, .. } => self
                .seeded(bvh, &p1, &p2, relative_error)
                .unwrap_or_else(none),
            Proxy::Mesh => self
                .seeded(&self.body1.bvh, &p1, &p2, relative_error)
                .unwrap_or_else(none),
        })
    }

    /// A tree query of `a` (body 1's or its box's) against body 2, warm-started from
    /// the last closest pair.
    fn seeded(&self, a: &Bvh, p1: &Pose, p2: &Pose, relative_error: f64) -> Option<Separation> {
        let (sep, pair) =
            tree_distance_seeded(a, p1, &self.body2.bvh, p2, relative_error, self.seed.get())?;
        self.seed.set(Some(pair));
        Some(sep)
    }

    /// The least signed distance at `t` over the lab's vertex tests: the proxy's
    /// points in body 2's SDF and body 2's vertices in the proxy's SDF. Returns it with
    /// the point that has it (world) and the unit normal from body 1 towards body 2
    /// there.
    pub fn least_vertex_sdf(&self, t: f64) -> (f64, DVec3, DVec3) {
        let p2 = self.body2.pose(t);
        let mut best = (f64::INFINITY, DVec3::ZERO, DVec3::X);
        for p in self.proxy.world_points(self.body1, t) {
            let (d, q) = body_signed_distance(self.body2, &self.signer2, &p2, p);
            if d < best.0 {
                // A body-1 point: towards body 2 is towards q outside, away inside.
                let n = if d >= 0.0 { q - p } else { p - q };
                best = (d, p, n.try_normalize().unwrap_or(DVec3::X));
            }
        }
        let placed = self.proxy.placed(self.body1, t);
        for p in self.body2.world_vertices(t) {
            let (d, q) = placed.signed_distance(&self.signer1, p);
            if d < best.0 {
                // A body-2 point: from body 1 towards it is from q to p outside.
                let n = if d >= 0.0 { p - q } else { q - p };
                best = (d, p, n.try_normalize().unwrap_or(DVec3::X));
            }
        }
        best
    }

    /// The gap between the bounding spheres of the proxy's body and body 2 at `t`
    /// (about the pivots): a lower bound of their distance.
    fn sphere_gap(&self, t: f64) -> f64 {
        let c1 = self.body1.pose(t).apply(self.body1.motion.pivot());
        let c2 = self.body2.pose(t).apply(self.body2.motion.pivot());
        let r1 = self.body1.radius_about_pivot * 3.0_f64.sqrt();
        c1.distance(c2) - r1 - self.body2.radius_about_pivot
    }

    /// Runs `settings.method` from t = 0.
    pub fn time_of_impact(&self, settings: &ToiSettings) -> Result<Impact, ToiError> {
        check_settings(settings)?;
        let mut impact = Impact {
            method: settings.method,
            proxy: self.proxy.kind(),
            toi: None,
            contact_point: None,
            contact_normal: None,
            distance_at_toi: None,
            iterations: 0,
            conservative: settings.method == ToiMethod::Ca,
            gave_up: false,
            trace: Vec::new(),
        };
        match settings.method {
            ToiMethod::Ca => self.conservative_advancement(settings, &mut impact)?,
            ToiMethod::FixedStep => self.fixed_step(settings, &mut impact)?,
            ToiMethod::Sdf => self.sdf_step(settings, &mut impact)?,
        }
        impact.iterations = impact.trace.len();
        Ok(impact)
    }

    fn conservative_advancement(
        &self,
        settings: &ToiSettings,
        impact: &mut Impact,
    ) -> Result<(), ToiError> {
        let mu = self.proxy.approach_speed_bound(self.body1, self.body2);
        // Already overlapping at the start (one inside the other, surfaces apart):
        // contact at t = 0. Only possible when the bounding spheres overlap.
        let start = if self.sphere_gap(0.0) > 0.0 {
            (f64::INFINITY, DVec3::ZERO, DVec3::X)
        } else {
            self.least_vertex_sdf(0.0)
        };
        if start.0 < 0.0 {
            impact.trace.push(TraceRow {
                t: 0.0,
                distance: start.0,
                step: 0.0,
            });
            impact.toi = Some(0.0);
            impact.contact_point = Some(start.1);
            impact.contact_normal = Some(start.2);
            impact.distance_at_toi = Some(0.0);
            return Ok(());
        }
        let mut t = 0.0;
        for _ in 0..settings.max_iterations {
            self.check_stop()?;
            // Far away a distance within 25 % is enough (its lower bound gives a safe
            // step); near the tolerance the search is exact.
            let mut sep = self.separation_within(t, CA_RELATIVE_ERROR)?;
            if sep.distance < settings.tolerance * (1.0 + CA_RELATIVE_ERROR) * 4.0 {
                sep = self.separation(t)?;
            }
            if sep.distance < settings.tolerance {
                impact.trace.push(TraceRow {
                    t,
                    distance: sep.distance,
                    step: 0.0,
                });
                impact.toi = Some(t);
                impact.contact_point = Some((sep.on_1 + sep.on_2) * 0.5);
                impact.contact_normal = sep.normal().or_else(|| {
                    // Touching: the lab's vertex normal at the contact.
                    Some(self.least_vertex_sdf(t).2)
                });
                impact.distance_at_toi = Some(sep.distance);
                return Ok(());
            }
            if mu <= 0.0 || !sep.distance.is_finite() {
                impact.trace.push(TraceRow {
                    t,
                    distance: sep.distance,
                    step: f64::INFINITY,
                });
                return Ok(());
            }
            // The distance found is at most (1 + ε) times the true one.
            let lower = sep.distance / (1.0 + CA_RELATIVE_ERROR);
            let step = lower / mu;
            impact.trace.push(TraceRow {
                t,
                distance: sep.distance,
                step,
            });
            t += step;
            if t > settings.horizon {
                return Ok(());
            }
        }
        impact.gave_up = true;
        Ok(())
    }

    fn fixed_step(&self, settings: &ToiSettings, impact: &mut Impact) -> Result<(), ToiError> {
        let steps = (settings.horizon / settings.dt).floor() as usize;
        for k in 0..=steps.min(settings.max_iterations) {
            if k % 64 == 0 {
                self.check_stop()?;
            }
            let t = k as f64 * settings.dt;
            let gap = self.sphere_gap(t);
            if gap > 0.0 {
                impact.trace.push(TraceRow {
                    t,
                    distance: gap,
                    step: settings.dt,
                });
                continue;
            }
            let (d, p, n) = self.least_vertex_sdf(t);
            if d < 0.0 {
                impact.trace.push(TraceRow {
                    t,
                    distance: d,
                    step: 0.0,
                });
                impact.toi = Some(t);
                impact.contact_point = Some(p);
                impact.contact_normal = Some(n);
                impact.distance_at_toi = Some(d);
                return Ok(());
            }
            impact.trace.push(TraceRow {
                t,
                distance: d,
                step: settings.dt,
            });
        }
        impact.gave_up = steps > settings.max_iterations;
        Ok(())
    }

    fn sdf_step(&self, settings: &ToiSettings, impact: &mut Impact) -> Result<(), ToiError> {
        let speed = (self.body1.motion.velocity - self.body2.motion.velocity).length();
        let min_step = 1e-9 * settings.horizon;
        let mut t = 0.0;
        let mut last_outside: Option<f64> = None;
        let record_hit = |impact: &mut Impact, t: f64, (d, p, n): (f64, DVec3, DVec3)| {
            impact.toi = Some(t);
            impact.contact_point = Some(p);
            impact.contact_normal = Some(n);
            impact.distance_at_toi = Some(d);
        };
        for _ in 0..settings.max_iterations {
            self.check_stop()?;
            let found = self.least_vertex_sdf(t);
            let d = found.0;
            if d >= 0.0 && d < settings.tolerance {
                impact.trace.push(TraceRow {
                    t,
                    distance: d,
                    step: 0.0,
                });
                record_hit(impact, t, found);
                return Ok(());
            }
            if d < 0.0 {
                // Overshot: bisect between the last outside time and this one.
                let Some(mut lo) = last_outside else {
                    impact.trace.push(TraceRow {
                        t,
                        distance: d,
                        step: 0.0,
                    });
                    record_hit(impact, t, found);
                    return Ok(());
                };
                let mut hi = t;
                let mut mid = 0.5 * (lo + hi);
                impact.trace.push(TraceRow {
                    t,
                    distance: d,
                    step: mid - t,
                });
                while impact.trace.len() < settings.max_iterations {
                    self.check_stop()?;
                    let f = self.least_vertex_sdf(mid);
                    if (f.0 >= 0.0 && f.0 < settings.tolerance) || hi - lo < min_step {
                        impact.trace.push(TraceRow {
                            t: mid,
                            distance: f.0,
                            step: 0.0,
                        });
                        record_hit(impact, mid, f);
                        return Ok(());
                    }
                    if f.0 < 0.0 {
                        hi = mid;
                    } else {
                        lo = mid;
                    }
                    let next = 0.5 * (lo + hi);
                    impact.trace.push(TraceRow {
                        t: mid,
                        distance: f.0,
                        step: next - mid,
                    });
                    mid = next;
                }
                impact.gave_up = true;
                return Ok(());
            }
            if speed <= 0.0 {
                impact.trace.push(TraceRow {
                    t,
                    distance: d,
                    step: f64::INFINITY,
                });
                return Ok(());
            }
            // The lab's step: it ignores rotation, so it may pass the contact.
            let step = (d.abs() / (8.0 * speed)).max(min_step);
            impact.trace.push(TraceRow {
                t,
                distance: d,
                step,
            });
            last_outside = Some(t);
            t += step;
            if t > settings.horizon {
                return Ok(());
            }
        }
        impact.gave_up = true;
        Ok(())
    }
}

fn check_settings(s: &ToiSettings) -> Result<(), ToiError> {
    let positive = |name: &str, v: f64| {
        if v.is_finite() && v > 0.0 {
            Ok(())
        } else {
            Err(ToiError::Settings(format!(
                "{name} must be a positive finite number, not {v}"
            )))
        }
    };
    positive("the horizon", s.horizon)?;
    positive("the tolerance", s.tolerance)?;
    positive("the fixed step dt", s.dt)?;
    let steps = s.horizon / s.dt;
    if s.method == ToiMethod::FixedStep && steps > MAX_FIXED_STEPS {
        return Err(ToiError::Settings(format!(
            "the fixed step dt = {} s gives {steps:.3e} steps over the horizon of {} s; at most {MAX_FIXED_STEPS} are taken: use a dt of at least {:.3e} s (or a shorter horizon)",
            s.dt,
            s.horizon,
            s.horizon / MAX_FIXED_STEPS
        )));
    }
    if s.max_iterations == 0 {
        return Err(ToiError::Settings(
            "at least one iteration is needed".into(),
        ));
    }
    Ok(())
}
