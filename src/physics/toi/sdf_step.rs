//! The lab's SDF-driven step `|min_sdf| / (8 |U1 − U2|)`, then bisection once the
//! sign flips. It ignores rotation, so it is not conservative, and tests vertices only.

use crate::math::DVec3;

use super::{Impact, Query, ToiError, ToiSettings, TraceRow};

impl Query<'_> {
    pub(super) fn sdf_step(
        &self,
        settings: &ToiSettings,
        impact: &mut Impact,
    ) -> Result<(), ToiError> {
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
            self.check_stop(t, settings.horizon)?;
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
                    self.check_stop(mid, settings.horizon)?;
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
