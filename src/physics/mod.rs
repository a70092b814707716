//! Rigid bodies in motion (lessons B3 and B4): mass properties, two motion models,
//! proxies for body 1, the time of impact by the lab's two methods and by
//! conservative advancement, and the collision response with its ledger.
//!
//! Units are the meshes' own: lengths in mesh units, time in seconds, angles in
//! radians (degrees only in scenario files' `orientation_deg`). The contact normal
//! points from body 1 towards body 2.

mod body;
mod distance;
mod experiment;
mod free_spin;
mod mass;
mod motion;
mod proxy;
mod response;
mod scenario;
mod toi;

pub use body::Body;
pub use experiment::{LabTable, TableCell, TimedImpact, lab_table, timed_time_of_impact};
pub use free_spin::{FreeSpin, MAX_TURN, STEP_TURN};
pub use mass::{
    MassProperties, mass_properties, mass_properties_unchecked, point_mass_inertia, solid_problem,
};
pub use motion::{BodyMotion, MotionModel, Pose, euler_xyz};
pub use proxy::{BoxShape, PlacedProxy, Proxy, ProxyKind, body_signed_distance, principal_box};
pub use response::{BodyState, Ledger, MassModel, Response, motions_after, respond};
pub use scenario::{BodySpec, BuiltinScenario, Scenario, ScenarioError};
pub use toi::{
    DEFAULT_MAX_SEARCH_SECS, Impact, Query, Separation, ToiError, ToiMethod, ToiSettings, TraceRow,
    tree_distance, tree_distance_within,
};

/// The search settings a scenario implies, sized from its bodies where it names none:
/// the tolerance 1e-3 × the smaller bounding-box diagonal; the fixed step the time
/// in which the fastest relative motion (the mesh proxy's bound) covers 1 % of that
/// diagonal; the horizon the time in which the bounding spheres (about the pivots),
/// closing at the pivots' relative speed, pass through each other (10 s when they do
/// not approach).
pub fn default_settings(scenario: &Scenario, bodies: &[Body; 2], method: ToiMethod) -> ToiSettings {
    let small = bodies[0].diagonal().min(bodies[1].diagonal());
    let tolerance = scenario.tolerance.unwrap_or(1e-3 * small);
    let mu = (bodies[0].motion.velocity - bodies[1].motion.velocity).length()
        + bodies[0].motion.angular_rate_sum() * bodies[0].radius_about_pivot
        + bodies[1].motion.angular_rate_sum() * bodies[1].radius_about_pivot;
    let dt = scenario
        .dt
        .unwrap_or(if mu > 0.0 { 0.01 * small / mu } else { 1e-3 });
    let horizon = scenario.horizon.unwrap_or_else(|| {
        let c1 = bodies[0].motion.center_of_mass_at(0.0);
        let c2 = bodies[1].motion.center_of_mass_at(0.0);
        let (r1, r2) = (bodies[0].radius_about_pivot, bodies[1].radius_about_pivot);
        let gap = c1.distance(c2) - r1 - r2;
        let closing = (c2 - c1).try_normalize().map_or(0.0, |d| {
            (bodies[0].motion.velocity - bodies[1].motion.velocity).dot(d)
        });
        if closing > 0.0 {
            // Until the bounding spheres have passed through each other.
            (gap + 2.0 * (r1 + r2)) / closing
        } else {
            10.0
        }
    });
    ToiSettings {
        method,
        horizon,
        tolerance,
        dt,
        max_iterations: 200_000,
        // The window and the lessons have their own estimate, bar and Stop; the
        // command line sets a limit.
        max_secs: None,
    }
}
