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
        let steps = (settings.horizon / settings.dt).floor() as usize;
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
}
