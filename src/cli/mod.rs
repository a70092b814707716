//! The command line: `list`, `meshes`, `text`, `info`, `run`, `sweep`, `sdf`, `collide`,
//! `siren`, `bench`.
//! Exit status 0 on success, 2 for bad usage or bad input, 1 when an output could not
//! be written; messages go to stderr.

mod bench;
mod collide;
mod interrupt;
mod pipe;
mod sdf;
mod siren;
mod sweep;

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Context, bail};
use clap::{Parser, Subcommand};

use crate::lessons::{self, Inputs, Lesson, Outcome, Params, Progress};
use crate::mesh::{health_report, load_mesh, procedural};
use crate::report;

/// geolab — a lab for computational geometry lessons.
#[derive(Debug, Parser)]
#[command(name = "geolab", version, about, long_about = None)]
pub struct Cli {
    /// What to do (none: open the desktop lab).
    #[command(subcommand)]
    pub command: Option<Command>,
    /// The memory a run may plan to use, in GB (default 1.5, or GEOLAB_MAX_MEMORY): a
    /// run estimated above it is refused before it allocates.
    #[arg(long, global = true, value_name = "GB", value_parser = crate::parse_gigabytes)]
    pub max_memory: Option<u64>,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Open the desktop lab (the default when no command is given).
    Gui(GuiArgs),
    /// List the lessons: id and title, one per line.
    List,
    /// List the built-in meshes (`builtin:NAME`); `--write DIR` saves each as OBJ.
    Meshes {
        /// Write `NAME.obj` for every built-in mesh into this folder.
        #[arg(long, value_name = "DIR")]
        write: Option<PathBuf>,
    },
    /// Print a lesson's text with its numbered steps and their presets.
    Text {
        /// Lesson id (`geolab list`).
        lesson: String,
    },
    /// Print the health report of a mesh.
    Info {
        /// An OBJ path or `builtin:NAME`.
        mesh: String,
        /// Print one JSON object instead of text.
        #[arg(long)]
        json: bool,
    },
    /// Run one lesson headless and print or export its results.
    Run(RunArgs),
    /// Signed distance from a mesh to query points (CSV: x,y,z,sdf,closest_*,feature,index).
    Sdf(sdf::SdfArgs),
    /// Run a lesson over a grid of parameter values, one CSV row per run.
    Sweep(sweep::SweepArgs),
    /// Plot columns of a CSV file geolab wrote (a sweep, a series) as SVG or PNG.
    Plot(PlotArgs),
    /// Time of impact of two moving bodies (and the response, the lab's table).
    Collide(collide::CollideArgs),
    /// Train a neural signed distance field (SIREN) on a mesh.
    #[command(subcommand)]
    Siren(siren::SirenCommand),
    /// Time the algorithms (CSV: operation,vertices,repeats,median_secs,min_secs,max_secs).
    #[command(subcommand)]
    Bench(bench::BenchCommand),
}

/// `geolab gui`.
#[derive(Debug, Default, clap::Args)]
pub struct GuiArgs {
    /// Lesson to open.
    #[arg(long)]
    pub lesson: Option<String>,
    /// An OBJ path or `builtin:NAME`.
    #[arg(long)]
    pub mesh: Option<String>,
    /// Apply the preset of step N (1-based).
    #[arg(long)]
    pub step: Option<usize>,
    /// Set a parameter (repeatable; applied after --step).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Save a PNG of the window once the run is shown, then exit.
    #[arg(long, value_name = "FILE.png")]
    pub screenshot: Option<PathBuf>,
    /// Folder for exports (default: `exports` in geolab's data folder,
    /// ~/.local/share/geolab/exports on Linux).
    #[arg(long, value_name = "DIR")]
    pub export_dir: Option<PathBuf>,
    /// The window's size in points, WIDTHxHEIGHT (default 1280x800).
    #[arg(long, value_name = "WxH", value_parser = parse_window_size)]
    pub window_size: Option<[f32; 2]>,
    /// With --screenshot: where on the timeline of a motion (B3, B4) to take it.
    #[arg(long, value_enum, requires = "screenshot")]
    pub at: Option<TimelineArg>,
    /// Open the Sweep view and run this sweep preset of the lesson (`geolab sweep
    /// LESSON --preset list` lists them).
    #[arg(long, value_name = "PRESET", requires = "lesson")]
    pub sweep: Option<String>,
    /// Orbit the view for N frames, print the frame times and exit (benchmark).
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(2..=100_000))]
    pub frame_stats: Option<u32>,
}

/// `--at`: where on a motion's timeline a screenshot is taken.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum TimelineArg {
    /// Its first time.
    Start,
    /// The time of impact (where a collision's timeline opens).
    Contact,
    /// Its last time.
    End,
}

impl From<TimelineArg> for crate::app::TimelineAt {
    fn from(a: TimelineArg) -> Self {
        match a {
            TimelineArg::Start => Self::Start,
            TimelineArg::Contact => Self::Contact,
            TimelineArg::End => Self::End,
        }
    }
}

/// `geolab run`.
#[derive(Debug, clap::Args)]
pub struct RunArgs {
    /// Lesson id (`geolab list`).
    pub lesson: String,
    /// An OBJ path or `builtin:NAME` (`geolab meshes`); default: the lesson's own.
    #[arg(long)]
    pub mesh: Option<String>,
    /// Set a parameter, e.g. `--set lambda=0.33` (repeatable; applied after --step).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Apply the parameter preset of step N of the lesson text (1-based).
    #[arg(long)]
    pub step: Option<usize>,
    /// Write run.json, series-*.csv, samples.csv, mesh.obj and the report page
    /// (report.md, report.html and its plots) into this folder.
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Print the run as one JSON object.
    #[arg(long)]
    pub json: bool,
}

/// `geolab plot`.
#[derive(Debug, clap::Args)]
pub struct PlotArgs {
    /// The CSV file (a sweep's, a series-NAME.csv).
    pub csv: PathBuf,
    /// The x column.
    #[arg(long)]
    pub x: String,
    /// The y column(s), comma separated (one for a heat map: its second axis).
    #[arg(long, value_name = "COL[,COL]")]
    pub y: String,
    /// Draw a heat map of this column over the x and y columns' values.
    #[arg(long, value_name = "COL")]
    pub heat: Option<String>,
    /// A log10 x axis.
    #[arg(long)]
    pub log_x: bool,
    /// A log10 y axis.
    #[arg(long)]
    pub log_y: bool,
    /// The picture to write: FILE.svg or FILE.png.
    #[arg(long, value_name = "FILE.svg|png")]
    pub out: PathBuf,
}

fn plot(args: &PlotArgs) -> CliResult {
    let shown = shown_path(&args.csv);
    // A CSV geolab wrote: at most 256 MiB (a device or a pipe is read no further),
    // parsed into a few times that, within the memory budget.
    let text = crate::read_capped(&args.csv, 256 << 20)
        .and_then(|b| {
            String::from_utf8(b).map_err(|_| {
                std::io::Error::new(std::io::ErrorKind::InvalidData, "it is not UTF-8 text")
            })
        })
        .map_err(|e| Failure::Input(anyhow::anyhow!("cannot read {shown}: {e}")))?;
    let spec = report::plot::CsvPlotSpec {
        x: args.x.clone(),
        ys: args
            .y
            .split(',')
            .map(|c| c.trim().to_owned())
            .filter(|c| !c.is_empty())
            .collect(),
        heat: args.heat.clone(),
        log_x: args.log_x,
        log_y: args.log_y,
    };
    let picture = report::plot::from_csv(&text, &shown, &spec)
        .map_err(|e| Failure::Input(anyhow::anyhow!(e)))?;
    let extension = args
        .out
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    let bytes = match extension.as_deref() {
        Some("svg") => report::plot::to_svg(&picture).map(String::into_bytes),
        Some("png") => report::plot::to_png(&picture),
        _ => {
            return Err(Failure::Input(anyhow::anyhow!(
                "--out {}: name a .svg or a .png file",
                shown_path(&args.out)
            )));
        }
    }
    .map_err(|e| Failure::Input(e.into()))?;
    check_output(&args.out)?;
    crate::write_atomic(&args.out, |w| w.write_all(&bytes))
        .map_err(|e| write_failure(&args.out, e))?;
    eprintln!("wrote {}", shown_path(&args.out));
    Ok(())
}

/// An error with the exit status it deserves.
#[derive(Debug)]
pub(crate) enum Failure {
    /// Bad usage or input: status 2.
    Input(anyhow::Error),
    /// An output could not be written: status 1.
    Output(anyhow::Error),
    /// Stopped by Ctrl-C after keeping what it had (a sweep's rows): status 130.
    Interrupted(String),
}

impl From<anyhow::Error> for Failure {
    fn from(e: anyhow::Error) -> Self {
        Self::Input(e)
    }
}

pub(crate) type CliResult = Result<(), Failure>;

/// Parses the process arguments and runs; returns the exit status.
pub fn main() -> ExitCode {
    pipe::install_hook();
    // A closed stdout or stderr, wherever it is written (the messages below included),
    // ends the program quietly (see `pipe`).
    match std::panic::catch_unwind(run_main) {
        Ok(code) => code,
        Err(payload) if pipe::is_closed_pipe_panic(payload.as_ref()) => {
            ExitCode::from(pipe::CLOSED_PIPE_STATUS)
        }
        Err(payload) => std::panic::resume_unwind(payload),
    }
}

/// The command line's command, its error reported, as an exit status.
fn run_main() -> ExitCode {
    let cli = Cli::parse();
    if let Some(bytes) = cli.max_memory {
        crate::set_memory_limit(bytes);
    }
    // The desktop lab handles its own window; every other command stops on Ctrl-C.
    if !matches!(cli.command, None | Some(Command::Gui(_))) {
        interrupt::install();
    }
    match run_command(cli.command) {
        Ok(()) => ExitCode::SUCCESS,
        Err(Failure::Input(e) | Failure::Output(e)) if pipe::is_closed_pipe_error(&e) => {
            ExitCode::from(pipe::CLOSED_PIPE_STATUS)
        }
        Err(Failure::Interrupted(message)) => {
            eprintln!("{message}");
            ExitCode::from(interrupt::INTERRUPTED_STATUS)
        }
        Err(e) if interrupt::interrupted() => {
            let cancelled = matches!(&e, Failure::Input(e) | Failure::Output(e)
                if e.chain().any(|c| matches!(c.downcast_ref::<lessons::LessonError>(), Some(lessons::LessonError::Cancelled))));
            if cancelled {
                eprintln!("error: interrupted (Ctrl-C) before any output was written");
            } else {
                eprintln!("error: interrupted (Ctrl-C): {}", describe_failure(&e));
            }
            ExitCode::from(interrupt::INTERRUPTED_STATUS)
        }
        Err(Failure::Input(e)) => {
            eprintln!("error: {}", describe(&e));
            ExitCode::from(2)
        }
        Err(Failure::Output(e)) => {
            eprintln!("error: {}", describe(&e));
            ExitCode::from(1)
        }
    }
}

fn describe_failure(f: &Failure) -> String {
    match f {
        Failure::Input(e) | Failure::Output(e) => describe(e),
        Failure::Interrupted(m) => m.clone(),
    }
}

/// An error and its causes on one line, each cause once: a library error that already
/// printed its source (`cannot read a.obj: No such file`) is not followed by that
/// source again.
pub(crate) fn describe(e: &anyhow::Error) -> String {
    let mut text = String::new();
    for cause in e.chain() {
        let part = cause.to_string();
        if text.contains(&part) {
            continue;
        }
        if !text.is_empty() {
            text.push_str(": ");
        }
        text.push_str(&part);
    }
    text
}

/// A failed write of `path`, its cause kept (a closed pipe among them is told
/// from other errors: see `pipe`).
pub(crate) fn write_failure(path: &std::path::Path, e: impl Into<anyhow::Error>) -> Failure {
    Failure::Output(
        e.into()
            .context(format!("cannot write {}", shown_path(path))),
    )
}

/// An output path for messages: absolute, or "standard output" for `-`.
pub(crate) fn shown_path(path: &std::path::Path) -> String {
    if path.as_os_str() == "-" {
        return "standard output".to_owned();
    }
    std::path::absolute(path)
        .unwrap_or_else(|_| path.to_owned())
        .display()
        .to_string()
}

/// Checks an output file before any work: `-`, a pipe or device, or a file whose
/// folder exists (a folder itself, a link loop or a missing folder fail now, with exit
/// status 1, instead of after minutes of work).
pub(crate) fn check_output(path: &std::path::Path) -> Result<crate::OutputKind, Failure> {
    let shown = shown_path(path);
    let kind = crate::output_kind(path)
        .map_err(|e| Failure::Output(anyhow::anyhow!("cannot write {shown}: {e}")))?;
    if let crate::OutputKind::File(target) = &kind {
        let name = target.file_name().map_or(0, |n| n.len());
        if name > crate::MAX_NAME_BYTES {
            return Err(Failure::Output(anyhow::anyhow!(
                "cannot write {shown}: its file name is {name} bytes long, over the {} that file systems take: shorten it",
                crate::MAX_NAME_BYTES
            )));
        }
        let folder = target
            .parent()
            .filter(|p| !p.as_os_str().is_empty())
            .unwrap_or(std::path::Path::new("."));
        if !folder.is_dir() {
            return Err(Failure::Output(anyhow::anyhow!(
                "cannot write {shown}: the folder {} does not exist (create it first)",
                shown_path(folder)
            )));
        }
    }
    Ok(kind)
}

/// Checks a binary output (a model file) before any work, as [`check_output`], and
/// refuses standard output: its bytes would mix with the text geolab prints there
/// (`--json`'s object among it).
pub(crate) fn check_binary_output(
    path: &std::path::Path,
    what: &str,
) -> Result<crate::OutputKind, Failure> {
    let kind = check_output(path)?;
    if matches!(kind, crate::OutputKind::Stdout) {
        return Err(Failure::Input(anyhow::anyhow!(
            "--out {}: {what} is binary and standard output carries text: name a file",
            path.display()
        )));
    }
    Ok(kind)
}

/// `n` and the noun, singular for 1 (`1 row`, `3 rows`): the one formatter's.
pub(crate) use crate::lessons::format::count_of;

fn run_command(command: Option<Command>) -> CliResult {
    let command = command.unwrap_or(Command::Gui(GuiArgs::default()));
    match command {
        Command::Gui(args) => gui(args),
        Command::List => {
            for lesson in lessons::all() {
                println!("{}\t{}", lesson.id(), lesson.title());
            }
            Ok(())
        }
        Command::Meshes { write } => {
            for (name, about) in procedural::BUILTINS {
                println!("builtin:{name}\t{about}");
            }
            if let Some(dir) = write {
                std::fs::create_dir_all(&dir)
                    .with_context(|| format!("cannot create {}", dir.display()))
                    .map_err(Failure::Output)?;
                for (name, _) in procedural::BUILTINS {
                    let mesh = procedural::builtin(name).map_err(anyhow::Error::from)?;
                    let path = dir.join(format!("{name}.obj"));
                    crate::mesh::write_obj(&path, &mesh).map_err(|e| Failure::Output(e.into()))?;
                    eprintln!("wrote {}", path.display());
                }
            }
            Ok(())
        }
        Command::Text { lesson } => {
            let lesson = find_lesson(&lesson)?;
            let text = lesson.text();
            println!("# {}\n\n{}\n", text.title, text.intro);
            for (i, step) in text.steps.iter().enumerate() {
                println!("## Step {}: {}", i + 1, step.title);
                if !step.preset.is_empty() {
                    println!("(preset: {})", step.preset.join(" "));
                }
                if step.any_mesh() {
                    println!("(any mesh: the step brings its own data)");
                } else if let Some(mesh) = &step.mesh {
                    match &step.lab_mesh {
                        Some(lab) => println!("(mesh: {mesh}; the lab's figures: {lab})"),
                        None => println!("(mesh: {mesh})"),
                    }
                }
                println!("\n{}\n", step.body);
            }
            Ok(())
        }
        Command::Info { mesh, json } => info(&mesh, json),
        Command::Collide(args) => collide::collide_command(&args),
        Command::Run(args) => run(&args),
        Command::Sdf(args) => sdf::sdf_command(&args),
        Command::Siren(command) => siren::siren_command(&command),
        Command::Sweep(args) => sweep::sweep(&args),
        Command::Plot(args) => plot(&args),
        Command::Bench(command) => bench::bench(&command),
    }
}

/// `WIDTHxHEIGHT` in points, each from 640 to 8192.
fn parse_window_size(text: &str) -> Result<[f32; 2], String> {
    let bad =
        || format!("`{text}` is not WIDTHxHEIGHT with each from 640 to 8192 (e.g. 1920x1080)");
    let (w, h) = text.split_once(['x', 'X']).ok_or_else(bad)?;
    let side = |s: &str| {
        s.trim()
            .parse::<u32>()
            .ok()
            .filter(|v| (640..=8192).contains(v))
            .map(|v| v as f32)
    };
    Ok([side(w).ok_or_else(bad)?, side(h).ok_or_else(bad)?])
}

fn gui(args: GuiArgs) -> CliResult {
    let options = crate::app::GuiOptions {
        ignore_storage: args.screenshot.is_some() || args.frame_stats.is_some(),
        frame_stats: args.frame_stats,
        lesson: args.lesson,
        mesh: args.mesh,
        step: args.step,
        set: args.set,
        screenshot: args.screenshot,
        export_dir: args.export_dir,
        window_size: args.window_size,
        at: args.at.map(Into::into),
        sweep: args.sweep,
    };
    match crate::app::run(options)? {
        0 => Ok(()),
        1 => Err(Failure::Output(anyhow::anyhow!(
            "the screenshot could not be saved"
        ))),
        _ => Err(Failure::Input(anyhow::anyhow!(
            "the lesson could not be shown"
        ))),
    }
}

/// The lesson with this id, or an error listing the ids.
pub(crate) fn find_lesson(id: &str) -> anyhow::Result<Box<dyn Lesson>> {
    lessons::find(id).with_context(|| {
        let ids: Vec<_> = lessons::all().iter().map(|l| l.id()).collect();
        format!("unknown lesson `{id}`; the lessons are {}", ids.join(", "))
    })
}

/// Loads the mesh for a lesson: `spec`, else the mesh of `step` (its preset's `mesh=`),
/// else the lesson's default.
pub(crate) fn load_inputs(
    lesson: &dyn Lesson,
    spec: Option<&str>,
    step: Option<usize>,
) -> anyhow::Result<Inputs> {
    let spec = spec.map_or_else(|| lesson.mesh_for_step(step), str::to_owned);
    let mesh = load_mesh(&spec)?;
    Ok(Inputs::new(mesh, spec))
}

/// Defaults, then the step preset, then each `--set`.
pub(crate) fn build_params(
    lesson: &dyn Lesson,
    step: Option<usize>,
    set: &[String],
) -> anyhow::Result<Params> {
    let mut params = lesson.params_for_step(step)?;
    for pair in set {
        params.set_pair(lesson.id(), lesson.params(), pair)?;
    }
    Ok(params)
}

fn info(spec: &str, json: bool) -> CliResult {
    let mesh = load_mesh(spec).map_err(anyhow::Error::from)?;
    let r = health_report(&mesh);
    let mass = match crate::physics::solid_problem(&r) {
        None => Ok(crate::physics::mass_properties_unchecked(&mesh)),
        Some(why) => Err(why),
    };
    if json {
        let mut value = serde_json::to_value(&r).map_err(|e| Failure::Output(e.into()))?;
        if let Some(map) = value.as_object_mut() {
            match &mass {
                Ok(mp) => {
                    let v = serde_json::to_value(mp).map_err(|e| Failure::Output(e.into()))?;
                    map.insert("mass_properties".into(), v);
                }
                Err(why) => {
                    map.insert("mass_properties".into(), serde_json::Value::Null);
                    map.insert(
                        "mass_properties_note".into(),
                        format!("no mass properties: {why}").into(),
                    );
                }
            }
        }
        let text = serde_json::to_string_pretty(&value).map_err(|e| Failure::Output(e.into()))?;
        println!("{text}");
        return Ok(());
    }
    let yes_no = |b: bool| if b { "yes" } else { "no" };
    println!("mesh                   {spec}");
    println!("vertices               {}", r.vertices);
    println!("faces                  {}", r.faces);
    println!(
        "boundary edges (loops) {} ({})",
        r.boundary_edges, r.boundary_loops
    );
    println!("non-manifold edges     {}", r.non_manifold_edges);
    println!("duplicate faces        {}", r.duplicate_faces);
    println!("non-manifold vertices  {}", r.non_manifold_vertices);
    println!("degenerate faces       {}", r.degenerate_faces);
    println!("unreferenced vertices  {}", r.unreferenced_vertices);
    println!("components             {}", r.components);
    println!("closed                 {}", yes_no(r.is_closed));
    println!("oriented               {}", yes_no(r.is_oriented));
    println!("Euler characteristic   {}", r.euler_characteristic);
    match r.genus {
        Some(g) => println!("genus                  {g}"),
        None => {
            let why = if !r.is_closed {
                "not closed"
            } else if !r.is_oriented {
                "not oriented"
            } else if r.non_manifold_vertices > 0 {
                "non-manifold vertices"
            } else {
                "2c − χ is odd"
            };
            println!("genus                  - ({why})");
        }
    }
    // Reals through the lab's one formatter (4 significant digits); `--json` has them
    // in full.
    let num = crate::lessons::format::number;
    let triple = |v: [f64; 3]| format!("({}, {}, {})", num(v[0]), num(v[1]), num(v[2]));
    println!("volume                 {}", num(r.volume));
    println!("area                   {}", num(r.area));
    println!("bbox min               {}", triple(r.bbox_min));
    println!("bbox max               {}", triple(r.bbox_max));
    match &mass {
        Ok(mp) => {
            println!("centre of mass         {}", triple(mp.center_of_mass));
            let m = mp.principal_moments;
            println!(
                "principal moments      {}, {}, {} (density 1, about the centre of mass)",
                num(m[0]),
                num(m[1]),
                num(m[2])
            );
        }
        Err(why) => println!("mass properties        - ({why})"),
    }
    Ok(())
}

pub(crate) fn run_lesson_with(
    lesson: &dyn Lesson,
    inputs: &Inputs,
    params: &Params,
    progress: &Progress,
) -> anyhow::Result<Outcome> {
    crate::lessons::run_experiment(lesson, inputs, params, progress)
        .with_context(|| format!("lesson {} on {}", lesson.id(), inputs.mesh_name))
}

/// A progress bar on stderr (drawn only when stderr is a terminal) fed by the lesson,
/// with the time so far beside the lesson's estimate of the whole (`estimate`, in
/// seconds, given before the run starts), and the job's Ctrl-C registration (keep it
/// while the run goes on).
pub(crate) fn progress_bar(
    estimate: Option<f64>,
) -> (indicatif::ProgressBar, Progress, interrupt::Cancellable) {
    let bar = indicatif::ProgressBar::new(1000);
    let template = match estimate {
        Some(e) => format!(
            "{{bar:40}} {{percent:>3}}%  {{elapsed}} of about {}  {{msg}}",
            crate::lessons::format::seconds_rounded(e.max(1.0))
        ),
        None => "{bar:40} {percent:>3}%  {elapsed}  {msg}".to_owned(),
    };
    bar.set_style(
        indicatif::ProgressStyle::with_template(&template)
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    let feed = bar.clone();
    let (job, progress) = interrupt::Cancellable::new(|cancel| {
        Progress::new(
            cancel,
            std::sync::Arc::new(move |fraction: f64, message: &str| {
                feed.set_position((fraction * 1000.0) as u64);
                feed.set_message(message.to_owned());
            }),
        )
    });
    (bar, progress, job)
}

fn run(args: &RunArgs) -> CliResult {
    let lesson = find_lesson(&args.lesson)?;
    let params = build_params(lesson.as_ref(), args.step, &args.set)?;
    if let Some(dir) = &args.out {
        report::check_run_dir(dir).map_err(|e| Failure::Output(e.into()))?;
    }
    let inputs = load_inputs(lesson.as_ref(), args.mesh.as_deref(), args.step)?;
    let (bar, progress, job) = progress_bar(lesson.estimated_secs(&inputs, &params));
    let outcome = run_lesson_with(lesson.as_ref(), &inputs, &params, &progress);
    bar.finish_and_clear();
    // Ctrl-C from here on ends the command at once (the writes are atomic).
    drop(job);
    let outcome = outcome?;
    if interrupt::interrupted() {
        return Err(Failure::Interrupted(
            "interrupted (Ctrl-C): the run ended before its outputs were written".into(),
        ));
    }
    let run = report::run_json(lesson.id(), &inputs, &params, &outcome);
    let written = match &args.out {
        Some(dir) => {
            let command = report::run_command(lesson.as_ref(), &inputs.mesh_name, &params);
            let page = report::page::run_page(
                lesson.as_ref(),
                args.step,
                &inputs,
                &params,
                &outcome,
                &command,
                None,
            );
            report::write_run(dir, &run, &outcome, Some(&page))
                .map_err(|e| Failure::Output(e.into()))?
        }
        None => Vec::new(),
    };
    if args.json {
        let text = serde_json::to_string_pretty(&run).map_err(|e| Failure::Output(e.into()))?;
        println!("{text}");
    } else {
        print_outcome(lesson.as_ref(), &inputs, &params, &outcome);
    }
    for path in written {
        eprintln!("wrote {}", path.display());
    }
    Ok(())
}

fn print_outcome(lesson: &dyn Lesson, inputs: &Inputs, params: &Params, outcome: &Outcome) {
    println!("{} — {}", lesson.id(), lesson.title());
    println!(
        "mesh: {} ({}, {})",
        inputs.mesh_name,
        count_of(inputs.mesh.vertex_count(), "vertex"),
        count_of(inputs.mesh.face_count(), "face")
    );
    let p: Vec<String> = params.iter().map(|(k, v)| format!("{k}={v}")).collect();
    println!("params: {}", p.join(" "));
    println!("\nmetrics:");
    for m in &outcome.metrics {
        println!("  {:<30} {:>16} {}", m.name, m.display(), m.unit);
    }
    println!("\ntimings:");
    for t in &outcome.timings {
        println!("  {:<30} {:>16}", t.name, lessons::format::seconds(t.secs));
    }
    for note in &outcome.notes {
        println!("\nnote: {note}");
    }
}

/// Fails with an input error unless `cond`.
pub(crate) fn ensure_input(cond: bool, message: impl FnOnce() -> String) -> anyhow::Result<()> {
    if !cond {
        bail!(message());
    }
    Ok(())
}

/// A bench's CSV `text`: to `out` (standard output for `-`), and echoed to standard
/// output when it goes to a file.
pub(crate) fn write_bench_csv(out: &std::path::Path, text: &str) -> CliResult {
    if out.as_os_str() != "-" {
        print!("{text}");
    }
    crate::write_atomic(out, |w| w.write_all(text.as_bytes()))
        .map_err(|e| write_failure(out, e))?;
    if out.as_os_str() != "-" {
        eprintln!("wrote {}", shown_path(out));
    }
    Ok(())
}
