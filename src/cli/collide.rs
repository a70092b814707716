//! `geolab collide`: the time of impact of two moving bodies, the response, the
//! lab's proxy × method table.

use std::path::PathBuf;

use anyhow::anyhow;
use serde_json::{Value, json};

use crate::math::DVec3;
use crate::physics::{
    Body, BodyState, Impact, LabTable, MotionModel, ProxyKind, Response, Scenario, TimedImpact,
    ToiMethod, ToiSettings, default_settings, lab_table, respond, timed_time_of_impact,
};
use crate::write_atomic;

use super::{CliResult, Failure, check_output, shown_path};

/// `geolab collide`.
#[derive(Debug, clap::Args)]
pub struct CollideArgs {
    /// A scenario file (TOML) or builtin:lab, builtin:tunnel, builtin:edges.
    pub scene: String,
    /// Use this mesh for body 1 (an OBJ path or builtin:NAME).
    #[arg(long, value_name = "M")]
    pub mesh1: Option<String>,
    /// Use this mesh for body 2.
    #[arg(long, value_name = "M")]
    pub mesh2: Option<String>,
    /// rigid, free or lab-euler (default: the scenario's).
    #[arg(long)]
    pub motion: Option<String>,
    /// What stands in for body 1: sphere, aabb, obb or mesh.
    #[arg(long, default_value = "mesh")]
    pub proxy: String,
    /// fixed-step, sdf or ca.
    #[arg(long, default_value = "ca")]
    pub method: String,
    /// The fixed step in seconds (default: the scenario's, else sized from the bodies).
    #[arg(long, value_name = "DT")]
    pub dt: Option<f64>,
    /// Contact distance in mesh units (default: the scenario's, else 1e-3 × the
    /// smaller bounding-box diagonal).
    #[arg(long, value_name = "T")]
    pub tolerance: Option<f64>,
    /// Seconds searched (default: the scenario's, else sized from the bodies).
    #[arg(long, value_name = "SECS")]
    pub horizon: Option<f64>,
    /// Also compute the collision response (impulse, velocities after, ledger).
    #[arg(long)]
    pub respond: bool,
    /// Write every iteration (t, distance, step) to this CSV.
    #[arg(long, value_name = "FILE.csv")]
    pub trace: Option<PathBuf>,
    /// Run every proxy × method and write the lab's comparison table to this CSV
    /// (proxy,method,toi,compute_secs,iterations,conservative,distance_at_toi).
    #[arg(long, value_name = "FILE.csv")]
    pub table: Option<PathBuf>,
    /// Print one JSON object instead of a summary.
    #[arg(long)]
    pub json: bool,
    /// Run a fixed-step search estimated (from its first timed step) to take over a
    /// minute, instead of refusing it.
    #[arg(long)]
    pub allow_long: bool,
}

fn positive(name: &str, v: Option<f64>) -> Result<Option<f64>, Failure> {
    match v {
        Some(x) if !(x.is_finite() && x > 0.0) => Err(Failure::Input(anyhow!(
            "--{name} {x}: must be a positive number"
        ))),
        other => Ok(other),
    }
}

fn vector(v: DVec3) -> Value {
    json!([v.x, v.y, v.z])
}

fn option_vector(v: Option<DVec3>) -> Value {
    v.map_or(Value::Null, vector)
}

/// Scenario `scene`, with `--motion` if given.
pub(crate) fn load_scenario(scene: &str, motion: Option<&str>) -> Result<Scenario, Failure> {
    let mut scenario = Scenario::load(scene).map_err(|e| Failure::Input(e.into()))?;
    if let Some(m) = motion {
        scenario.motion = MotionModel::from_id(m).ok_or_else(|| {
            Failure::Input(anyhow!(
                "--motion {m}: use {}",
                MotionModel::IDS.join(" or ")
            ))
        })?;
    }
    Ok(scenario)
}

/// The scenario with the command line's overrides, and its bodies.
fn prepare(args: &CollideArgs) -> Result<(Scenario, [Body; 2]), Failure> {
    let mut scenario = load_scenario(&args.scene, args.motion.as_deref())?;
    if let Some(dt) = positive("dt", args.dt)? {
        scenario.dt = Some(dt);
    }
    if let Some(t) = positive("tolerance", args.tolerance)? {
        scenario.tolerance = Some(t);
    }
    if let Some(h) = positive("horizon", args.horizon)? {
        scenario.horizon = Some(h);
    }
    let bodies = scenario
        .build([args.mesh1.as_deref(), args.mesh2.as_deref()])
        .map_err(|e| Failure::Input(e.into()))?;
    Ok((scenario, bodies))
}

/// A cancelled search as the command's interruption, other errors as bad input.
fn search_failure(e: crate::physics::ToiError) -> Failure {
    match e {
        crate::physics::ToiError::Cancelled => Failure::Interrupted(
            "interrupted (Ctrl-C): the search stopped before its outputs were written".into(),
        ),
        e => Failure::Input(e.into()),
    }
}

fn search(
    bodies: &[Body; 2],
    proxy: ProxyKind,
    settings: &ToiSettings,
) -> Result<TimedImpact, Failure> {
    // The run's bar (on a terminal only), fed the share of the horizon searched;
    // Ctrl-C stops the search there.
    let (bar, progress, job) = super::progress_bar(None);
    let what = format!(
        "{} with the {} proxy: share of the horizon searched (Ctrl-C stops)",
        settings.method.id(),
        proxy.id()
    );
    let stop = |reached: f64| {
        progress.report(reached, &what);
        progress.is_cancelled()
    };
    let found = timed_time_of_impact(bodies, proxy, settings, &stop);
    bar.finish_and_clear();
    drop(job);
    found.map_err(search_failure)
}

fn response_of(
    scenario: &Scenario,
    bodies: &[Body; 2],
    impact: &Impact,
) -> Result<Option<Response>, Failure> {
    let (Some(t), Some(p), Some(n)) = (impact.toi, impact.contact_point, impact.contact_normal)
    else {
        return Ok(None);
    };
    let state = |k: usize| {
        BodyState::of(&bodies[k], t).ok_or_else(|| {
            Failure::Input(anyhow!(
                "--respond needs the mass of body {}, but its mesh ({}) is not a solid: {}",
                k + 1,
                bodies[k].mesh_name,
                bodies[k].solid_problem.as_deref().unwrap_or("unknown")
            ))
        })
    };
    let (a, b) = (state(0)?, state(1)?);
    Ok(Some(respond(
        &a,
        &b,
        p,
        n,
        scenario.restitution,
        scenario.contact_duration,
    )))
}

fn write_trace(path: &std::path::Path, impact: &Impact) -> std::io::Result<()> {
    write_atomic(path, |w| {
        let mut csv = csv::Writer::from_writer(w);
        csv.write_record(["iteration", "t", "distance", "step"])?;
        for (i, row) in impact.trace.iter().enumerate() {
            // An infinite step (nothing ever closes) is an empty cell, as in every
            // file geolab writes.
            let cell = crate::report::format_number;
            csv.write_record([
                i.to_string(),
                cell(row.t),
                cell(row.distance),
                cell(row.step),
            ])?;
        }
        csv.flush()
    })
}

fn write_table(path: &std::path::Path, table: &LabTable) -> std::io::Result<()> {
    write_atomic(path, |w| {
        let mut csv = csv::Writer::from_writer(w);
        csv.write_record([
            "proxy",
            "method",
            "toi",
            "compute_secs",
            "build_secs",
            "iterations",
            "conservative",
            "distance_at_toi",
            "geolab_version",
        ])?;
        let text = |v: Option<f64>| v.map_or_else(String::new, |x| x.to_string());
        for cell in &table.cells {
            let (proxy, method) = (cell.proxy, cell.method);
            let Ok(t) = &cell.result else { continue };
            csv.write_record([
                proxy.id().to_owned(),
                method.id().to_owned(),
                text(t.impact.toi),
                t.search_secs.to_string(),
                t.build_secs.to_string(),
                t.impact.iterations.to_string(),
                t.impact.conservative.to_string(),
                text(t.impact.distance_at_toi),
                env!("CARGO_PKG_VERSION").to_owned(),
            ])?;
        }
        csv.flush()
    })
}

pub(crate) fn collide_command(args: &CollideArgs) -> CliResult {
    let proxy = ProxyKind::from_id(&args.proxy).ok_or_else(|| {
        Failure::Input(anyhow!(
            "--proxy {}: use {}",
            args.proxy,
            ProxyKind::IDS.join(", ")
        ))
    })?;
    let method = ToiMethod::from_id(&args.method).ok_or_else(|| {
        Failure::Input(anyhow!(
            "--method {}: use {}",
            args.method,
            ToiMethod::IDS.join(", ")
        ))
    })?;
    for path in [&args.trace, &args.table].into_iter().flatten() {
        check_output(path)?;
    }
    let (scenario, bodies) = prepare(args)?;
    // Every precondition before the first output is written (the table and the trace
    // were written before `--respond` found a body with no mass).
    if args.respond {
        for (k, body) in bodies.iter().enumerate() {
            if let Some(why) = &body.solid_problem {
                return Err(Failure::Input(anyhow!(
                    "--respond needs the mass of body {}, but its mesh ({}) is not a solid: {why}",
                    k + 1,
                    body.mesh_name
                )));
            }
        }
    }
    let mut settings = default_settings(&scenario, &bodies, method);
    if !args.allow_long {
        settings.max_secs = Some(crate::physics::DEFAULT_MAX_SEARCH_SECS);
    }
    if let Some(path) = &args.table {
        let (bar, progress, job) = super::progress_bar(None);
        let stop = |_: f64| progress.is_cancelled();
        let cells = (ProxyKind::ALL.len() * ToiMethod::ALL.len()) as f64;
        let table = lab_table(&bodies, &settings, &stop, |k| {
            progress.report(
                k as f64 / cells,
                "the lab's table, every proxy × method (Ctrl-C stops)",
            );
        });
        bar.finish_and_clear();
        drop(job);
        let table = table.map_err(search_failure)?;
        // The cells that could not run are left out of the file, and said why, as b3
        // says in its notes.
        for line in table.skipped() {
            eprintln!("note: {line}");
        }
        write_table(path, &table).map_err(|e| super::write_failure(path, e))?;
        if !args.json {
            let rows = table.cells.iter().filter(|c| c.result.is_ok()).count();
            println!("wrote {} ({rows} rows)", shown_path(path));
        }
    }
    let timed = search(&bodies, proxy, &settings)?;
    let impact = &timed.impact;
    if let Some(path) = &args.trace {
        write_trace(path, impact).map_err(|e| super::write_failure(path, e))?;
    }
    let response = if args.respond {
        response_of(&scenario, &bodies, impact)?
    } else {
        None
    };
    let run = Run {
        scenario: &scenario,
        bodies: &bodies,
        settings: &settings,
        timed: &timed,
        response: response.as_ref(),
    };
    if args.json {
        return print_json(args, &run);
    }
    print_text(args, &run);
    Ok(())
}

/// What one `geolab collide` computed, for its output.
struct Run<'a> {
    scenario: &'a Scenario,
    bodies: &'a [Body; 2],
    settings: &'a ToiSettings,
    timed: &'a TimedImpact,
    response: Option<&'a Response>,
}

/// The run as one JSON object on standard output.
fn print_json(args: &CollideArgs, run: &Run<'_>) -> CliResult {
    let (scenario, bodies, settings) = (run.scenario, run.bodies, run.settings);
    let (timed, response) = (run.timed, run.response);
    let (impact, proxy, method) = (&timed.impact, timed.impact.proxy, timed.impact.method);
    let at = impact.toi.unwrap_or(settings.horizon);
    let centre = |k: usize| bodies[k].motion.center_of_mass_at(at);
    let mut out = json!({
        "hit": impact.toi.is_some(),
        "toi": impact.toi,
        "contact_point": option_vector(impact.contact_point),
        "contact_normal": option_vector(impact.contact_normal),
        "distance_at_toi": impact.distance_at_toi,
        "iterations": impact.iterations,
        "compute_secs": timed.search_secs,
        "build_secs": timed.build_secs,
        "method": method.id(),
        "proxy": proxy.id(),
        "motion": scenario.motion.id(),
        "conservative": impact.conservative,
        "gave_up": impact.gave_up,
        "horizon": settings.horizon,
        "tolerance": settings.tolerance,
        "dt": settings.dt,
        "mesh_1": bodies[0].mesh_name,
        "mesh_2": bodies[1].mesh_name,
        "center_of_mass_1": vector(centre(0)),
        "center_of_mass_2": vector(centre(1)),
    });
    if let (Some(r), Some(map)) = (&response, out.as_object_mut()) {
        let extra = json!({
            "impulse": r.impulse,
            "force": r.force,
            "restitution": scenario.restitution,
            "contact_duration": scenario.contact_duration,
            "mass_1": r.before_1.mass,
            "mass_2": r.before_2.mass,
            "velocity_1": vector(r.after_1.velocity),
            "velocity_2": vector(r.after_2.velocity),
            "angular_velocity_1": vector(r.after_1.angular_velocity),
            "angular_velocity_2": vector(r.after_2.angular_velocity),
            "momentum_before": vector(r.ledger_before.momentum),
            "momentum_after": vector(r.ledger_after.momentum),
            "angular_momentum_before": vector(r.ledger_before.angular_momentum),
            "angular_momentum_after": vector(r.ledger_after.angular_momentum),
            "energy_before": r.ledger_before.energy,
            "energy_after": r.ledger_after.energy,
        });
        if let Value::Object(e) = extra {
            map.extend(e);
        }
    } else if args.respond
        && let Some(map) = out.as_object_mut()
    {
        map.insert("impulse".into(), Value::Null);
    }
    let text = serde_json::to_string_pretty(&out).map_err(|e| Failure::Output(e.into()))?;
    println!("{text}");
    Ok(())
}

/// The run as a summary for a person.
fn print_text(args: &CollideArgs, run: &Run<'_>) {
    let (scenario, bodies, settings) = (run.scenario, run.bodies, run.settings);
    let (timed, response) = (run.timed, run.response);
    let (impact, proxy, method) = (&timed.impact, timed.impact.proxy, timed.impact.method);
    println!(
        "{}: body 1 {} (proxy {}), body 2 {}, motion {}",
        scenario.name,
        bodies[0].mesh_name,
        proxy.id(),
        bodies[1].mesh_name,
        scenario.motion.id()
    );
    match impact.toi {
        Some(t) => {
            let p = impact.contact_point.unwrap_or_default();
            let n = impact.contact_normal.unwrap_or_default();
            println!(
                "{}: contact at t = {t:.6} s after {} in {:.3} ms (build {:.3} ms){}",
                method.id(),
                super::count_of(impact.iterations, "iteration"),
                timed.search_secs * 1e3,
                timed.build_secs * 1e3,
                if impact.conservative {
                    ""
                } else {
                    "; not conservative: it may report a time after the first contact"
                }
            );
            println!("  point  ({:.6}, {:.6}, {:.6})", p.x, p.y, p.z);
            println!(
                "  normal ({:.6}, {:.6}, {:.6}), from body 1 towards body 2",
                n.x, n.y, n.z
            );
            println!(
                "  distance there {:.3e} (tolerance {:.3e})",
                impact.distance_at_toi.unwrap_or(f64::NAN),
                settings.tolerance
            );
        }
        None if impact.gave_up => println!(
            "{}: no contact found before the iteration limit ({}, up to t = {:.6} s)",
            method.id(),
            super::count_of(impact.iterations, "iteration"),
            impact.trace.last().map_or(0.0, |r| r.t)
        ),
        None => println!(
            "{}: no contact within the horizon of {:.6} s ({}, {:.3} ms)",
            method.id(),
            settings.horizon,
            super::count_of(impact.iterations, "iteration"),
            timed.search_secs * 1e3
        ),
    }
    if let Some(r) = &response {
        println!(
            "response (e = {}): impulse {:.6e}, force {:.6e} over {} s",
            scenario.restitution, r.impulse, r.force, scenario.contact_duration
        );
        let v = |x: DVec3| format!("({:.6}, {:.6}, {:.6})", x.x, x.y, x.z);
        for (what, before, after) in [
            ("body 1 velocity", r.before_1.velocity, r.after_1.velocity),
            ("body 2 velocity", r.before_2.velocity, r.after_2.velocity),
            (
                "momentum",
                r.ledger_before.momentum,
                r.ledger_after.momentum,
            ),
            (
                "angular momentum",
                r.ledger_before.angular_momentum,
                r.ledger_after.angular_momentum,
            ),
        ] {
            println!("  {what} {} → {}", v(before), v(after));
        }
        println!(
            "  kinetic energy {:.9e} → {:.9e}",
            r.ledger_before.energy, r.ledger_after.energy
        );
    } else if args.respond {
        println!("response: none (no contact)");
    }
    if let Some(path) = &args.trace {
        println!("wrote {}", shown_path(path));
    }
}
