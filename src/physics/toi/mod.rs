//! Time of impact of body 1 (through its proxy) and body 2 moving rigidly: the lab's
//! two methods, kept to show why they fail, and conservative advancement.
//!
//! - `fixed-step`: step t by dt and stop at the first step where a vertex of one is
//!   inside the other. Misses edge–edge contacts and thin parts between steps.
//! - `sdf`: the lab's adaptive step `|min_sdf| / (8 |U1 − U2|)`, then bisection once
//!   the sign flips. It ignores rotation, so it is not conservative (`conservative:
//!   false`), and tests vertices only.
//! - `ca`: conservative advancement [Mirtich 1996; the FCL and parry implementations]:
//!   no contact can happen within a step, so the time found is never after the first
//!   contact; it stops when the distance is under the tolerance. For the sphere and
//!   the AABB proxies the step is the global one: the distance d between the proxy
//!   and body 2 (a simultaneous BVH–BVH walk with exact triangle–triangle distances)
//!   over μ, a true bound on how fast any two points approach
//!   ([`Proxy::approach_speed_bound`]). For a proxy that moves rigidly with body 1
//!   (the box, the mesh) each pair of tree boxes, and then of triangles, gets its own
//!   safe time along its own separating direction, with a second-order term for the
//!   turning (`pairwise_safe_step`; the idea of C2A, Tang, Kim and Manocha 2009): far
//!   longer steps, as most pairs move across the gap rather than into it, or turn
//!   slower than the fastest points. The walk measures the distance of the triangle
//!   pairs it reaches, and the search stops once one of them is under the tolerance
//!   (the exact distance query then gives the contact).
//!
//! One file per method, as parry's `query/`: [`fixed_step`], [`sdf_step`],
//! [`conservative`]; the per-pair bound of the rigid proxies in [`pair_bound`]; the
//! mesh–mesh distance in [`super::distance`].

mod conservative;
mod fixed_step;
mod pair_bound;
mod sdf_step;

use serde::Serialize;

use crate::math::DVec3;
use crate::mesh::MeshError;
use crate::primitives::triangle_distance;
use crate::sdf::Signer;
use crate::spatial::Bvh;

use super::body::Body;
use super::distance::{TrianglePairSeed, tree_distance_seeded};
use super::motion::Pose;
use super::proxy::{Proxy, ProxyKind, body_signed_distance};
use pair_bound::{Kinematics, NodeData, PairStep, pairwise_safe_step};

pub use super::distance::{Separation, tree_distance, tree_distance_within};

crate::id_enum! {
    /// The time-of-impact methods.
    #[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
    #[serde(rename_all = "kebab-case")]
    pub enum ToiMethod {
        /// The lab's fixed step with a vertex-inside test.
        FixedStep = "fixed-step",
        /// The lab's SDF-driven step with bisection (not conservative).
        Sdf = "sdf",
        /// Conservative advancement with the exact distance.
        Ca = "ca",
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
    /// The longest a `fixed-step` search may be estimated to take, in seconds: its
    /// first step that tests vertices is timed, and a search whose remaining steps
    /// would take longer is refused there ([`ToiError::TooLong`]). None: no limit.
    pub max_secs: Option<f64>,
}

/// The limit `geolab collide` sets on [`ToiSettings::max_secs`]: a minute.
pub const DEFAULT_MAX_SEARCH_SECS: f64 = 60.0;

/// One iteration of a search.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct TraceRow {
    /// The time tested.
    pub t: f64,
    /// The distance there: for `ca`, the proxy–body distance (exact near the
    /// tolerance, within a factor 2 far) for the sphere and AABB proxies, and the
    /// least distance of the triangle pairs the walk measured for the mesh and the box
    /// (a real pair's, so never under the true distance); the least SDF over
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
    /// Iterations (distance queries, per-pair walks or vertex tests: one per trace row).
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
    /// Body 2 is not a solid, and the method tests points inside it (the sign of its
    /// distance): `sdf` and `fixed-step`.
    #[error(
        "body 2 ({mesh}) is not a solid: {why}; the {method} method tests points inside body 2 (the sign of its distance), which an open or inside-out mesh gets wrong: use --method ca, or repair the mesh"
    )]
    Body2NotSolid {
        /// The method asked for.
        method: &'static str,
        /// Body 2's mesh.
        mesh: String,
        /// Why it is not a solid.
        why: String,
    },
    /// Stopped by the caller's stop test ([`Query::with_stop`]).
    #[error("cancelled")]
    Cancelled,
    /// A fixed-step search estimated, from its first timed step, to take longer than
    /// [`ToiSettings::max_secs`].
    #[error(
        "the fixed step could take up to about {estimate:.0} s ({steps} steps of {per_step_ms:.1} ms, the first one timed, if no contact comes before the horizon of {horizon} s), more than the {limit:.0} s allowed: use a larger dt, a shorter horizon or the ca method (on the command line, --allow-long runs it anyway)"
    )]
    TooLong {
        /// The estimated seconds of the remaining steps.
        estimate: f64,
        /// The steps left.
        steps: usize,
        /// The timed step, in milliseconds.
        per_step_ms: f64,
        /// The horizon, in seconds.
        horizon: f64,
        /// The limit, in seconds.
        limit: f64,
    },
}

/// The most steps a fixed-step search may take over its horizon (each may test every
/// vertex of both bodies).
pub const MAX_FIXED_STEPS: f64 = 100_000.0;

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
    /// The binding triangle pair of the last per-pair walk: the next one starts from
    /// it.
    binding: std::cell::Cell<Option<TrianglePairSeed>>,
    /// What the per-pair walk keeps per node of the proxy's tree (when it moves
    /// rigidly with body 1) and of body 2's.
    nodes: [NodeData; 2],
    /// Asked once per iteration with the share of the horizon the search has reached
    /// (0 to 1): true stops the search (a GUI's Cancel); it may report progress.
    stop: Option<&'a dyn Fn(f64) -> bool>,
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
        let proxy = Proxy::new(proxy, body1)?;
        let nodes = match proxy.rigid_tree(body1) {
            Some(tree) => [
                NodeData::new(tree, body1, proxy.radius_of_turn(body1)),
                NodeData::new(&body2.bvh, body2, body2.radius_of_turn),
            ],
            None => [NodeData::default(), NodeData::default()],
        };
        Ok(Self {
            body1,
            body2,
            proxy,
            nodes,
            signer1: body1.signer(),
            signer2: body2.signer(),
            seed: std::cell::Cell::new(None),
            binding: std::cell::Cell::new(None),
            stop: None,
        })
    }

    /// The same query, stopped with [`ToiError::Cancelled`] when `stop(reached)` turns
    /// true: it is asked once per iteration (every 64 steps of the fixed step) with the
    /// share of the horizon the search has reached, 0 to 1 (what a progress bar shows).
    #[must_use]
    pub fn with_stop(mut self, stop: &'a dyn Fn(f64) -> bool) -> Self {
        self.stop = Some(stop);
        self
    }

    /// `Err(Cancelled)` when the stop test says so at `t` of `horizon` seconds.
    fn check_stop(&self, t: f64, horizon: f64) -> Result<(), ToiError> {
        let reached = if horizon > 0.0 {
            (t / horizon).clamp(0.0, 1.0)
        } else {
            0.0
        };
        if self.stop.is_some_and(|f| f(reached)) {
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
            lower: f64::INFINITY,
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
                            lower: (d - radius).max(0.0),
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

    /// The per-pair safe step from `t` ([`pairwise_safe_step`], at most `cap`, keeping
    /// every pair `margin` apart, within a factor `1 + slack` of the walk's best) for a
    /// proxy that moves rigidly with body 1 (the box and the mesh); None for the
    /// others.
    fn pairwise_step(&self, t: f64, cap: f64, margin: f64, slack: f64) -> Option<PairStep> {
        let tree = self.rigid_tree()?;
        let seed = self.binding.get();
        let (p1, p2) = (self.body1.pose(t), self.body2.pose(t));
        let to_1 = p1.inverse();
        let k1 = Kinematics::of(self.body1, t, &p1, &to_1);
        let k2 = Kinematics::of(self.body2, t, &p2, &to_1);
        Some(pairwise_safe_step(
            tree,
            &p1,
            &k1,
            &self.body2.bvh,
            &p2,
            &k2,
            cap,
            margin,
            slack,
            self.proxy.approach_speed_bound(self.body1, self.body2),
            (&self.nodes[0], &self.nodes[1]),
            seed,
        ))
        .inspect(|walk| self.binding.set(walk.binding.or(seed)))
    }

    /// The distance at `t` of the last per-pair walk's binding pair (infinite before
    /// the first walk).
    fn binding_distance(&self, t: f64) -> f64 {
        let Some((s, u)) = self.binding.get() else {
            return f64::INFINITY;
        };
        let rel = self.body1.pose(t).inverse().then_after(&self.body2.pose(t));
        triangle_distance(s, u.map(|p| rel.apply(p))).distance
    }

    /// The proxy's tree when the proxy moves rigidly with body 1 (the box, the mesh).
    fn rigid_tree(&self) -> Option<&Bvh> {
        self.proxy.rigid_tree(self.body1)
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
        self.least_sdf_of(
            self.proxy.world_points(self.body1, t),
            self.body2.world_vertices(t),
            t,
        )
    }

    /// [`Query::least_vertex_sdf`] over `points1` (body 1's, or its proxy's, world
    /// points) against body 2 and `points2` (body 2's) against the proxy, at `t`.
    fn least_sdf_of(
        &self,
        points1: Vec<DVec3>,
        points2: Vec<DVec3>,
        t: f64,
    ) -> (f64, DVec3, DVec3) {
        let p2 = self.body2.pose(t);
        let mut best = (f64::INFINITY, DVec3::ZERO, DVec3::X);
        for p in points1 {
            let (d, q) = body_signed_distance(self.body2, &self.signer2, &p2, p);
            if d < best.0 {
                // A body-1 point: towards body 2 is towards q outside, away inside.
                let n = if d >= 0.0 { q - p } else { p - q };
                best = (d, p, n.try_normalize().unwrap_or(DVec3::X));
            }
        }
        let placed = self.proxy.placed(self.body1, t);
        for p in points2 {
            let (d, q) = placed.signed_distance(&self.signer1, p);
            if d < best.0 {
                // A body-2 point: from body 1 towards it is from q to p outside.
                let n = if d >= 0.0 { p - q } else { q - p };
                best = (d, p, n.try_normalize().unwrap_or(DVec3::X));
            }
        }
        best
    }

    /// How far the proxy is into body 2 at t = 0, where a point lies (and the normal,
    /// body 1 → body 2): negative when one is inside the other, even with their
    /// surfaces apart. The vertex test ([`Query::least_vertex_sdf`]) and, for the
    /// sphere proxy, which has no vertices, its centre: the sphere overlaps body 2
    /// exactly when the centre's signed distance is under the radius.
    fn start_overlap(&self) -> (f64, DVec3, DVec3) {
        // Only possible when the bounding spheres overlap.
        if self.sphere_gap(0.0) > 0.0 {
            return (f64::INFINITY, DVec3::ZERO, DVec3::X);
        }
        // Where the surfaces cross, the distance is 0 and every method finds the
        // contact at t = 0 by itself; where they do not, each connected component of
        // one surface is wholly inside or outside the other, so one vertex of each
        // says whether it is inside (the mesh proxy's components are body 1's; a
        // box's corners are few). Every vertex was tested here before: 50k signed
        // distances, most of a search's time, on a 100k-face body.
        // Only against a closed surface: the sign of an open body 2 may change along a
        // piece that never meets it, so all of body 1's vertices are asked then (the
        // proxies are closed, and the mesh proxy needs a solid body 1).
        let points1 = match &self.proxy {
            Proxy::Mesh if self.body2.solid_problem.is_none() => {
                self.body1.world_component_roots(0.0)
            }
            _ => self.proxy.world_points(self.body1, 0.0),
        };
        let mut best = self.least_sdf_of(points1, self.body2.world_component_roots(0.0), 0.0);
        if let Proxy::Sphere { center, radius } = &self.proxy {
            let c = self.body1.pose(0.0).apply(*center);
            let p2 = self.body2.pose(0.0);
            let (d, q) = body_signed_distance(self.body2, &self.signer2, &p2, c);
            if d - radius < best.0 {
                let n = if d >= 0.0 { q - c } else { c - q };
                best = (d - radius, c, n.try_normalize().unwrap_or(DVec3::X));
            }
        }
        best
    }

    /// The gap between the bounding spheres of the proxy and body 2 at `t` (about
    /// the pivots): a lower bound of their distance.
    fn sphere_gap(&self, t: f64) -> f64 {
        let c1 = self.body1.pose(t).apply(self.body1.motion.pivot());
        let c2 = self.body2.pose(t).apply(self.body2.motion.pivot());
        c1.distance(c2) - self.proxy.radius_about_pivot(self.body1) - self.body2.radius_about_pivot
    }

    /// The finest distance the scene's coordinates resolve over `horizon`: 64 ulps of
    /// the largest coordinate a body point reaches (each body's pivot at t = 0, its
    /// pivot speed times the horizon, and its radius about the pivot).
    fn position_resolution(&self, horizon: f64) -> f64 {
        let reach = |b: &Body| {
            let pivot = b.pose(0.0).apply(b.motion.pivot());
            pivot.abs().max_element()
                + b.motion.pivot_velocity().length() * horizon
                + b.radius_about_pivot
        };
        64.0 * f64::EPSILON * reach(self.body1).max(reach(self.body2))
    }

    /// Runs `settings.method` from t = 0.
    pub fn time_of_impact(&self, settings: &ToiSettings) -> Result<Impact, ToiError> {
        check_settings(settings)?;
        // The SDF step and the fixed step ask whether points are inside body 2: an
        // inside-out or open body 2 answers wrongly (an inside-out one everywhere).
        if settings.method != ToiMethod::Ca
            && let Some(why) = &self.body2.solid_problem
        {
            return Err(ToiError::Body2NotSolid {
                method: settings.method.id(),
                mesh: self.body2.mesh_name.clone(),
                why: why.clone(),
            });
        }
        // A tolerance finer than the scene's coordinates can resolve is never met: the
        // distances computed there are rounding (1e-16 on the lab's scene ran for a
        // minute; 1e-300 ended at the iteration limit with "no contact").
        let resolution = self.position_resolution(settings.horizon);
        if settings.tolerance < resolution {
            return Err(ToiError::Settings(format!(
                "the tolerance {:e} is below what the scene's coordinates resolve ({resolution:.3e}: 64 ulps of its largest coordinate over the horizon); use a tolerance of at least that",
                settings.tolerance
            )));
        }
        // A free motion is integrated as far as the horizon: refuse one too long.
        for (k, body) in [self.body1, self.body2].iter().enumerate() {
            body.motion
                .check_span(settings.horizon)
                .map_err(|e| ToiError::Settings(format!("body {}: {e}", k + 1)))?;
        }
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
        // One body inside the other at the start, surfaces apart: contact at t = 0, by
        // every method (each tests the same overlap first).
        let start = self.start_overlap();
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
            impact.iterations = 1;
            return Ok(impact);
        }
        match settings.method {
            ToiMethod::Ca => self.conservative_advancement(settings, &mut impact)?,
            ToiMethod::FixedStep => self.fixed_step(settings, &mut impact)?,
            ToiMethod::Sdf => self.sdf_step(settings, &mut impact)?,
        }
        impact.iterations = impact.trace.len();
        Ok(impact)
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

#[cfg(test)]
mod tests {
    use std::sync::Arc;

    use super::conservative::PAIRWISE_SLACK;
    use super::pair_bound::safe_time;
    use super::*;
    use crate::mesh::procedural;
    use crate::physics::{BodyMotion, MotionModel, euler_xyz};

    fn body(spec: &str, scale: f64, model: MotionModel, x: f64, u: f64, omega: DVec3) -> Body {
        let mesh = procedural::builtin(spec).unwrap_or_else(|e| panic!("{e}"));
        let mesh = mesh
            .with_positions(mesh.positions().iter().map(|p| *p * scale).collect())
            .unwrap_or_else(|e| panic!("{e}"));
        let motion = BodyMotion {
            model,
            position: DVec3::new(x, 0.3, -0.1),
            orientation: euler_xyz(DVec3::new(0.3, 0.2, -0.1)),
            velocity: DVec3::new(u, 0.0, 0.0),
            angular_velocity: omega,
            center_of_mass: DVec3::ZERO,
            start_time: 0.0,
            spin: None,
        };
        Body::new(Arc::new(mesh), spec.into(), 1.0, motion)
    }

    /// The safe time is the first root of `gap − v·τ − ½·a·τ²`, to rounding, also
    /// where the textbook form cancels (a separating pair, v < 0, with a tiny gap).
    #[test]
    fn the_safe_time_is_the_first_root_without_cancellation() {
        let mut checked = 0;
        for gap in [1e-14, 3e-13, 1e-6, 0.5, 4.0, 1e3] {
            for v in [-30.0, -1.0, -1e-9, 0.0, 1e-9, 1.0, 30.0] {
                for a in [0.0, 1e-3, 1.0, 47.0] {
                    let tau = safe_time(gap, v, a);
                    if a == 0.0 && v <= 0.0 {
                        assert_eq!(tau, f64::INFINITY);
                        continue;
                    }
                    assert!(tau.is_finite() && tau > 0.0, "{gap} {v} {a}: {tau}");
                    // At τ the closing equals the gap, to the rounding of its terms.
                    let closing = v * tau + 0.5 * a * tau * tau;
                    let scale = gap + (v * tau).abs() + 0.5 * a * tau * tau;
                    assert!(
                        (closing - gap).abs() <= 1e-12 * scale,
                        "{gap} {v} {a}: τ = {tau} closes {closing}"
                    );
                    checked += 1;
                }
            }
        }
        assert_eq!(checked, 6 * (7 * 4 - 4));
        assert_eq!(safe_time(0.0, 1.0, 1.0), 0.0);
    }

    /// The per-pair step is safe: from many start times, the exact distance stays
    /// above the margin at dense samples across the step, for two fast-turning bodies
    /// in every motion model (`free`: the torus turns with a moving axis, the cube, of
    /// equal moments, at constant ω) and with body 2 turning about one fixed axis (the reach
    /// from the axis), with and without the walk's slack (a sign slip in the approach
    /// speed, a wrong slab side, or an acceleration bound too small lets the bodies
    /// come closer inside a step). And it is useful: on average the exact walk's step
    /// is longer than the global bound's step `(d − margin) / μ`, and the slack loses
    /// at most its factor of that.
    #[test]
    fn the_pairwise_step_is_safe_and_longer_than_the_global_one() {
        let margin = 0.02;
        let turning = [
            (MotionModel::Rigid, DVec3::new(0.0, 1.1, -0.4)),
            (MotionModel::LabEuler, DVec3::new(0.0, 1.1, -0.4)),
            (MotionModel::LabEuler, DVec3::new(0.0, 1.6, 0.0)),
            (MotionModel::Free, DVec3::new(0.9, 1.1, -0.4)),
        ];
        for ((model, omega), proxy, slack) in turning
            .into_iter()
            .flat_map(|m| [ProxyKind::Mesh, ProxyKind::Obb].map(|p| (m, p)))
            .flat_map(|(m, p)| [0.0, PAIRWISE_SLACK].map(|s| (m, p, s)))
        {
            let a = body("cube", 0.7, model, -3.0, 1.2, DVec3::new(1.5, -2.0, 0.7));
            let b = body("torus", 1.4, model, 1.5, -0.3, omega);
            let one_axis = (omega.x == 0.0 && omega.z == 0.0) || model == MotionModel::Rigid;
            assert_eq!(b.motion.body_axis().is_some(), one_axis);
            let q = Query::new(&a, &b, proxy).unwrap_or_else(|e| panic!("{e}"));
            let mu = q.proxy.approach_speed_bound(&a, &b);
            let (mut pairwise, mut global, mut samples) = (0.0, 0.0, 0);
            let mut t = 0.0;
            while samples < 400 {
                let d = q.separation(t).unwrap_or_else(|e| panic!("{e}")).distance;
                if d < 2.0 * margin {
                    break;
                }
                let step = q
                    .pairwise_step(t, f64::INFINITY, margin, slack)
                    .unwrap_or_else(|| panic!("no step"))
                    .step;
                assert!(step >= 0.0);
                for j in 1..32 {
                    let s = t + step.min(10.0) * j as f64 / 32.0;
                    let dj = q.separation(s).unwrap_or_else(|e| panic!("{e}")).distance;
                    assert!(
                        dj >= margin * (1.0 - 1e-9),
                        "{model:?} {omega} {proxy:?}: {dj} apart at {s}, inside the step {step} from {t}"
                    );
                    samples += 1;
                }
                pairwise += step;
                global += (d - margin) / mu;
                // Advance by less than the step, to test many start times.
                t += 0.5 * step.min(d / mu * 4.0);
            }
            assert!(
                samples >= 400,
                "{model:?} {omega} {proxy:?}: {samples} samples"
            );
            // `free`'s axis moves, so its reach is from the centre and the walk gains
            // less over the global bound (1.18× measured on the OBB, without slack).
            let gain = if model == MotionModel::Free { 1.1 } else { 1.2 };
            assert!(
                pairwise > gain / (1.0 + slack) * global,
                "{model:?} {omega} {proxy:?} slack {slack}: pairwise {pairwise} against global {global}"
            );
        }
    }
}
