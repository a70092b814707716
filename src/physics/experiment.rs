//! The B3/B4 experiments that the lessons, `geolab collide` and the tests share: one
//! timed time-of-impact search, and the lab's proxy × method table. A front-end builds
//! the bodies and the settings, calls these, and only formats what they return.

use crate::platform::Instant;

use super::body::Body;
use super::proxy::ProxyKind;
use super::toi::{Impact, Query, ToiError, ToiMethod, ToiSettings};

/// One search with its timings.
#[derive(Debug, Clone, PartialEq)]
pub struct TimedImpact {
    /// The answer.
    pub impact: Impact,
    /// Seconds spent building the query (the proxy, what it keeps per tree node).
    pub build_secs: f64,
    /// Seconds spent searching.
    pub search_secs: f64,
}

/// Runs `settings.method` with `proxy` standing in for body 1; `stop(reached)` turning
/// true ends the search with [`ToiError::Cancelled`] (see [`Query::with_stop`]).
pub fn timed_time_of_impact(
    bodies: &[Body; 2],
    proxy: ProxyKind,
    settings: &ToiSettings,
    stop: &dyn Fn(f64) -> bool,
) -> Result<TimedImpact, ToiError> {
    let start = Instant::now();
    let query = Query::new(&bodies[0], &bodies[1], proxy)?.with_stop(stop);
    let build_secs = start.elapsed().as_secs_f64();
    let start = Instant::now();
    let impact = query.time_of_impact(settings)?;
    Ok(TimedImpact {
        impact,
        build_secs,
        search_secs: start.elapsed().as_secs_f64(),
    })
}

/// One cell of the lab's table: a proxy and a method, and what the search gave — or
/// why it could not run (a body 1 that is not a solid cannot be its own proxy).
#[derive(Debug, Clone, PartialEq)]
pub struct TableCell {
    /// The proxy for body 1.
    pub proxy: ProxyKind,
    /// The method.
    pub method: ToiMethod,
    /// The timed search, or the reason it did not run.
    pub result: Result<TimedImpact, String>,
}

/// The lab's comparison: every proxy × every method, proxy by proxy
/// ([`ProxyKind::ALL`] × [`ToiMethod::ALL`], 4 × 3 cells).
#[derive(Debug, Clone, PartialEq)]
pub struct LabTable {
    /// The cells, proxy-major.
    pub cells: Vec<TableCell>,
}

impl LabTable {
    /// The reasons of the cells that did not run, one line per proxy
    /// (`mesh × every method: …`).
    pub fn skipped(&self) -> Vec<String> {
        let mut lines: Vec<String> = Vec::new();
        for p in ProxyKind::ALL {
            let why: Vec<&str> = self
                .cells
                .iter()
                .filter(|c| c.proxy == p)
                .filter_map(|c| c.result.as_ref().err().map(String::as_str))
                .collect();
            if let Some(first) = why.first() {
                let methods = if why.len() == ToiMethod::ALL.len() && why.iter().all(|w| w == first)
                {
                    "every method".to_owned()
                } else {
                    format!("{} of the methods", why.len())
                };
                lines.push(format!("{} × {methods}: {first}", p.id()));
            }
        }
        lines
    }
}

/// Runs the lab's table on `bodies`: each method with `base`'s horizon, tolerance,
/// step and iteration limit. A cell that cannot run (the mesh proxy of a body 1 that
/// is not a solid, a proxy that cannot be built) records why and the table goes on;
/// `stop(reached)` ends it with [`ToiError::Cancelled`] (`reached`: the share of the
/// cell's horizon its search has reached). `on_cell(k)` is told before cell `k` of 12
/// runs (for progress).
pub fn lab_table(
    bodies: &[Body; 2],
    base: &ToiSettings,
    stop: &dyn Fn(f64) -> bool,
    mut on_cell: impl FnMut(usize),
) -> Result<LabTable, ToiError> {
    let mut cells = Vec::with_capacity(ProxyKind::ALL.len() * ToiMethod::ALL.len());
    for proxy in ProxyKind::ALL {
        for method in ToiMethod::ALL {
            if stop(0.0) {
                return Err(ToiError::Cancelled);
            }
            on_cell(cells.len());
            let settings = ToiSettings { method, ..*base };
            let result = match timed_time_of_impact(bodies, proxy, &settings, stop) {
                Ok(t) => Ok(t),
                Err(ToiError::Cancelled) => return Err(ToiError::Cancelled),
                Err(e) => Err(e.to_string()),
            };
            cells.push(TableCell {
                proxy,
                method,
                result,
            });
        }
    }
    Ok(LabTable { cells })
}
