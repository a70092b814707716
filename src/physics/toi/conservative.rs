//! Conservative advancement [Mirtich 1996, "Impulse-based dynamic simulation of rigid
//! body systems", PhD thesis; the FCL and parry implementations]: no contact can happen
//! within a step, so the time found is never after the first contact.

use super::{Impact, PairStep, Query, Separation, ToiError, ToiSettings, TraceRow};

/// The relative error of conservative advancement's distance query while the bodies
/// are far apart (the global step of the sphere and AABB proxies, and of the per-pair
/// search when its walk measured no pair): the walk leaves unopened the pairs within
/// a factor 2 of the best found, and the step uses the least bound of what it left
/// ([`Separation::lower`]), so the step loses far less than the factor: a few more,
/// far cheaper iterations than a tighter query (`geolab bench collide` measures it).
pub(super) const CA_RELATIVE_ERROR: f64 = 1.0;

/// Below this many tolerances the distance query of conservative advancement is
/// exact (and decides the contact); above, within a factor `1 + CA_RELATIVE_ERROR`.
pub(super) const NEAR_TOLERANCES: f64 = 8.0;

/// The per-pair walk's step is within a factor `1 + PAIRWISE_SLACK` of the best its
/// cover of pairs gives: it leaves unopened the pairs whose safe time is within that
/// factor of the least found: a tighter slack takes fewer iterations, each dearer,
/// and 1 was the quickest of 0.25 to 2 on `builtin:lab` with `armadillo_low_low`
/// (`geolab bench collide` measures it).
pub(super) const PAIRWISE_SLACK: f64 = 1.0;

/// Conservative advancement's global step from the distance query `sep`: the lower
/// bound of the distance over μ, keeping half the tolerance in hand, so that a
/// motion the bound describes exactly (a pure translation) stops just before the
/// contact, not on it, where rounding could put it past. (A lower bound under the
/// margin would give no step: half of it is taken then. It does not happen here, as
/// the search goes on only while the distance is over the tolerance, and a query to
/// a relative error only far above it.)
fn global_step(sep: &Separation, mu: f64, tolerance: f64) -> f64 {
    let margin = 0.5 * tolerance;
    (sep.lower - margin).max(0.5 * sep.lower) / mu
}

impl Query<'_> {
    pub(super) fn conservative_advancement(
        &self,
        settings: &ToiSettings,
        impact: &mut Impact,
    ) -> Result<(), ToiError> {
        let mu = self.proxy.approach_speed_bound(self.body1, self.body2);
        if self.rigid_tree().is_some() {
            return self.pairwise_advancement(settings, mu, impact);
        }
        let mut t = 0.0;
        for _ in 0..settings.max_iterations {
            self.check_stop(t, settings.horizon)?;
            let sep = self.advancement_distance(t, settings.tolerance)?;
            if sep.distance < settings.tolerance {
                self.record_contact(impact, t, &sep);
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
            let step = global_step(&sep, mu, settings.tolerance);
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

    /// Conservative advancement's distance query at `t`: far away a distance within
    /// a factor `1 + CA_RELATIVE_ERROR` is enough (its lower bound gives a safe
    /// step); below `NEAR_TOLERANCES` tolerances it is exact.
    pub(super) fn advancement_distance(
        &self,
        t: f64,
        tolerance: f64,
    ) -> Result<Separation, ToiError> {
        let sep = self.separation_within(t, CA_RELATIVE_ERROR)?;
        if sep.distance < tolerance * NEAR_TOLERANCES {
            self.separation(t)
        } else {
            Ok(sep)
        }
    }

    /// Records the contact at `t`, where the exact separation `sep` is under the
    /// tolerance: the midpoint of the closest pair, the normal along it.
    pub(super) fn record_contact(&self, impact: &mut Impact, t: f64, sep: &Separation) {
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
    }

    /// Conservative advancement for a proxy that moves rigidly with body 1 (the box,
    /// the mesh), stepped by the per-pair walk alone ([`pairwise_safe_step`]): far
    /// longer steps than the global bound's, as most pairs' points move across the gap
    /// rather than into it, or turn slower than the fastest. It stops once a measured
    /// pair (the last walk's binding pair, tested first, or one the walk measures) is
    /// under the tolerance, and the exact query then gives the contact. Only when a
    /// walk measured no pair does it run the distance query, for the trace's distance
    /// and the global step, taken when longer.
    pub(super) fn pairwise_advancement(
        &self,
        settings: &ToiSettings,
        mu: f64,
        impact: &mut Impact,
    ) -> Result<(), ToiError> {
        let margin = 0.5 * settings.tolerance;
        // A search starts afresh: a binding pair left by an earlier search on this
        // query would still give safe steps, but another count of iterations.
        self.binding.set(None);
        self.seed.set(None);
        let mut t = 0.0;
        for _ in 0..settings.max_iterations {
            self.check_stop(t, settings.horizon)?;
            let left = settings.horizon - t;
            if left <= 0.0 {
                // A step that landed on the horizon: nothing within it.
                return Ok(());
            }
            // Beyond the horizon nothing is asked: a step past it ends the search.
            let cap = 2.0 * left;
            // The last walk's binding pair first: near contact it is the one that
            // closes, and one exact triangle test may already find the contact.
            let walk = if self.binding_distance(t) < settings.tolerance {
                None
            } else {
                Some(
                    self.pairwise_step(t, cap, margin, PAIRWISE_SLACK)
                        .unwrap_or(PairStep {
                            step: 0.0,
                            closest: f64::INFINITY,
                            binding: None,
                        }),
                )
            };
            let Some(walk) = walk.filter(|w| w.closest >= settings.tolerance) else {
                // A measured pair is within the tolerance: a contact. The exact query
                // gives the closest pair for its point and normal; it starts from the
                // binding pair, which is near it.
                if let Some(pair) = self.binding.get() {
                    self.seed.set(Some(pair));
                }
                let sep = self.separation(t)?;
                self.record_contact(impact, t, &sep);
                return Ok(());
            };
            let (distance, step) = if walk.closest.is_finite() {
                (walk.closest, walk.step)
            } else {
                // The walk measured no pair (far from all, or a step capped by the
                // horizon): the distance query, for the trace and the global step.
                let sep = self.advancement_distance(t, settings.tolerance)?;
                if sep.distance < settings.tolerance {
                    self.record_contact(impact, t, &sep);
                    return Ok(());
                }
                let global = if mu > 0.0 && sep.distance.is_finite() {
                    global_step(&sep, mu, settings.tolerance)
                } else {
                    0.0
                };
                (sep.distance, walk.step.max(global))
            };
            impact.trace.push(TraceRow { t, distance, step });
            t += step;
            if t > settings.horizon {
                return Ok(());
            }
        }
        impact.gave_up = true;
        Ok(())
    }
}
