//! The lab's fixed step: t advances by dt, and the search stops at the first step
//! where a vertex of one body is inside the other. It misses edge–edge contacts and
//! thin parts between steps.

use super::{Impact, Query, ToiError, ToiSettings, TraceRow};

impl Query<'_> {
    pub(super) fn fixed_step(
        &self,
        settings: &ToiSettings,
        impact: &mut Impact,
    ) -> Result<(), ToiError> {
        // Two bodies at rest are where they started at every step: the first decides
        // (a sphere resting in a torus's hole took 10,000 identical steps).
        let at_rest = self.body1.motion.is_at_rest() && self.body2.motion.is_at_rest();
        let steps = if at_rest {
            0
        } else {
            (settings.horizon / settings.dt).floor() as usize
        };
        let mut estimated = false;
        for k in 0..=steps.min(settings.max_iterations) {
            if k % 64 == 0 {
                self.check_stop(k as f64 * settings.dt, settings.horizon)?;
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
            let timed = crate::platform::Instant::now();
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
            if !estimated && let Some(limit) = settings.max_secs {
                // Every later step may test vertices too: this one stands for them (a
                // contact found by it is the answer, whatever the estimate).
                estimated = true;
                let per_step = timed.elapsed().as_secs_f64();
                let left = steps.min(settings.max_iterations) - k;
                if per_step * left as f64 > limit {
                    return Err(ToiError::TooLong {
                        estimate: per_step * left as f64,
                        steps: left,
                        per_step_ms: per_step * 1e3,
                        horizon: settings.horizon,
                        limit,
                    });
                }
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
}
