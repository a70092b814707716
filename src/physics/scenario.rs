//! Collision scenarios: two bodies, their meshes and motions, read from TOML or built in.
//!
//! ```toml
//! motion = "rigid"          # or "free", "lab-euler"
//! horizon = 10.0            # seconds searched (default: twice the time to close
//!                           # the gap between the bounding spheres)
//! tolerance = 0.001         # contact distance, mesh units (default 1e-3 × the
//!                           # smaller bounding-box diagonal)
//! dt = 0.01                 # the fixed step, seconds (default: the time for the
//!                           # fastest point to move 1 % of the smaller diagonal)
//! restitution = 1.0         # 0–1
//! contact_duration = 0.001  # seconds, for the force j / Δt
//!
//! [[body]]                  # body 1 first
//! mesh = "builtin:skittle"  # a path relative to this file, or builtin:NAME
//! scale = 1.0               # the body frame holds the file's vertices × scale
//! position = [-3, 0, 0]     # the body origin at t = 0
//! orientation_deg = [0, 0, 0]  # R0 = Rx·Ry·Rz
//! velocity = [1, 0, 0]
//! angular_velocity = [0, 0, 0] # rad/s
//! density = 1.0
//!
//! [[body]]
//! mesh = "builtin:bumpy"
//! ```
//!
//! Unknown keys are refused; every error names the file, the line and the key.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use serde::Deserialize;
use toml::Spanned;

use crate::math::DVec3;
use crate::mesh::{BUILTIN_PREFIX, TriMesh, load_mesh};

use super::body::Body;
use super::motion::{BodyMotion, MotionModel, euler_xyz};
use crate::mesh::vertex_mean;

/// The largest scale, speed or density accepted (keeps coordinates and energies
/// finite).
const MAX_MAGNITUDE: f64 = 1e12;

/// A scenario error: where, what, and what is allowed.
#[derive(Debug, thiserror::Error)]
pub enum ScenarioError {
    /// The file could not be read.
    #[error("cannot read scenario file {path}: {source}")]
    Read {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// A key or value is wrong.
    #[error("{path}:{line}: {message}")]
    Invalid {
        /// The file (or `builtin:NAME`).
        path: String,
        /// 1-based line.
        line: usize,
        /// What is wrong and what is allowed.
        message: String,
    },
    /// A body's mesh could not be loaded.
    #[error("{path}: body {body}'s mesh: {message}")]
    Mesh {
        /// The file.
        path: String,
        /// 1 or 2.
        body: usize,
        /// Why.
        message: String,
    },
    /// An unknown built-in scenario.
    #[error(
        "unknown built-in scenario `{0}`; the built-in scenarios are {known}",
        known = BuiltinScenario::IDS.map(|id| format!("builtin:{id}")).join(", ")
    )]
    UnknownBuiltin(String),
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawScenario {
    motion: Option<Spanned<String>>,
    horizon: Option<Spanned<f64>>,
    tolerance: Option<Spanned<f64>>,
    dt: Option<Spanned<f64>>,
    restitution: Option<Spanned<f64>>,
    contact_duration: Option<Spanned<f64>>,
    #[serde(default)]
    body: Vec<Spanned<RawBody>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawBody {
    mesh: Spanned<String>,
    scale: Option<Spanned<f64>>,
    // Lists, not `[f64; 3]`: serde reads the first three of a longer array and drops
    // the rest without a word; the length is checked below, with the line.
    position: Option<Spanned<Vec<f64>>>,
    orientation_deg: Option<Spanned<Vec<f64>>>,
    velocity: Option<Spanned<Vec<f64>>>,
    angular_velocity: Option<Spanned<Vec<f64>>>,
    density: Option<Spanned<f64>>,
}

/// One body as the scenario describes it.
#[derive(Debug, Clone, PartialEq)]
pub struct BodySpec {
    /// `builtin:NAME` or a path (resolved against the scenario's folder).
    pub mesh: String,
    /// The body frame holds the file's vertices × scale.
    pub scale: f64,
    /// The body origin at t = 0.
    pub position: DVec3,
    /// X·Y·Z Euler angles in degrees.
    pub orientation_deg: DVec3,
    /// U.
    pub velocity: DVec3,
    /// Ω (rad/s).
    pub angular_velocity: DVec3,
    /// Mass per unit volume.
    pub density: f64,
}

impl BodySpec {
    fn new(mesh: &str) -> Self {
        Self {
            mesh: mesh.to_owned(),
            scale: 1.0,
            position: DVec3::ZERO,
            orientation_deg: DVec3::ZERO,
            velocity: DVec3::ZERO,
            angular_velocity: DVec3::ZERO,
            density: 1.0,
        }
    }
}

/// A scenario: two bodies and the search's settings (None: sized from the bodies).
#[derive(Debug, Clone, PartialEq)]
pub struct Scenario {
    /// Where it came from (a path or `builtin:NAME`).
    pub name: String,
    /// The motion model of both bodies.
    pub motion: MotionModel,
    /// Seconds searched.
    pub horizon: Option<f64>,
    /// Contact distance.
    pub tolerance: Option<f64>,
    /// The fixed step.
    pub dt: Option<f64>,
    /// Restitution e in [0, 1].
    pub restitution: f64,
    /// Contact duration Δt (s) for the force.
    pub contact_duration: f64,
    /// Body 1, then body 2.
    pub bodies: [BodySpec; 2],
    /// The lab's layout (`builtin:lab`): body 1 is centred on its centroid, scaled to
    /// 0.3 of body 2's bounding radius and placed on the −x axis so that the gap
    /// between the bounding spheres closes at t = 5 s without rotation.
    pub lab_layout: bool,
}

crate::id_enum! {
    /// The built-in scenarios (`builtin:NAME`).
    #[derive(Debug, Clone, Copy, PartialEq, Eq)]
    pub enum BuiltinScenario {
        /// The lab's motion (lab-euler): a small rotating body 1 flies at a rotating
        /// body 2.
        Lab = "lab",
        /// A fast small sphere and a thin plate: a fixed step steps through it.
        Tunnel = "tunnel",
        /// Two cubes whose first contact is edge against edge, which no vertex test
        /// sees.
        Edges = "edges",
        /// A free brick (three distinct moments) spun close to its middle axis flips
        /// over and back before a small sphere drifting towards it meets it.
        Flip = "flip",
    }
}

impl BuiltinScenario {
    /// What it shows, in a line.
    pub fn about(self) -> &'static str {
        match self {
            Self::Lab => {
                "the lab's motion (lab-euler): a small rotating body 1 flies at a rotating body 2"
            }
            Self::Tunnel => "a fast small sphere and a thin plate: a fixed step steps through it",
            Self::Edges => {
                "two cubes whose first contact is edge against edge, which no vertex test sees"
            }
            Self::Flip => {
                "a free brick spun close to its middle axis flips over and back before a small sphere drifting towards it meets it"
            }
        }
    }
}

/// The longest scenario file read (a scenario is a few dozen lines).
const MAX_SCENARIO_BYTES: u64 = 1 << 20;

/// Reads a scenario file as text: refuses a binary file (through
/// [`TextGuard`](crate::mesh::text::TextGuard)), one over 1 MiB, and invalid UTF-8.
fn read_scenario_text(path: &Path) -> std::io::Result<String> {
    use std::io::Read;
    let file = crate::open_file(path)?;
    if file.metadata()?.is_dir() {
        return Err(std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            "it is a folder, not a scenario file",
        ));
    }
    let mut text = String::new();
    crate::mesh::text::TextGuard::new(file)
        .take(MAX_SCENARIO_BYTES + 1)
        .read_to_string(&mut text)?;
    if text.len() as u64 > MAX_SCENARIO_BYTES {
        return Err(std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            "it is over 1 MiB: a scenario file is a few dozen lines of TOML",
        ));
    }
    Ok(text)
}

fn line_of(text: &str, offset: usize) -> usize {
    text[..offset.min(text.len())].matches('\n').count() + 1
}

impl Scenario {
    /// A built-in scenario (`lab`, `tunnel`, `edges`).
    pub fn builtin(name: &str) -> Result<Self, ScenarioError> {
        use std::f64::consts::PI;
        let base = |motion, bodies| Self {
            name: format!("{BUILTIN_PREFIX}{name}"),
            motion,
            horizon: None,
            tolerance: None,
            dt: None,
            restitution: 1.0,
            contact_duration: 1e-3,
            bodies,
            lab_layout: false,
        };
        let Some(which) = BuiltinScenario::from_id(name) else {
            return Err(ScenarioError::UnknownBuiltin(name.to_owned()));
        };
        match which {
            BuiltinScenario::Lab => {
                let mut one = BodySpec::new("builtin:skittle");
                one.velocity = DVec3::new(4.0 / 3.0, 0.0, 0.0);
                one.angular_velocity = DVec3::splat(PI / 8.0);
                let mut two = BodySpec::new("builtin:bumpy");
                two.velocity = DVec3::new(-4.0 / 3.0, 0.0, 0.0);
                two.angular_velocity = DVec3::new(0.0, PI / 8.0, 0.0);
                Ok(Self {
                    lab_layout: true,
                    ..base(MotionModel::LabEuler, [one, two])
                })
            }
            BuiltinScenario::Tunnel => {
                let mut one = BodySpec::new("builtin:icosphere:2");
                one.scale = 0.05;
                one.position = DVec3::new(0.0, 1.0, 0.0);
                one.velocity = DVec3::new(0.0, -40.0, 0.0);
                let two = BodySpec::new("builtin:plate");
                Ok(Self {
                    dt: Some(0.01),
                    horizon: Some(0.1),
                    ..base(MotionModel::Rigid, [one, two])
                })
            }
            BuiltinScenario::Edges => {
                let mut one = BodySpec::new("builtin:cube");
                one.position = DVec3::new(-3.0, 0.0, 0.0);
                one.orientation_deg = DVec3::new(0.0, 0.0, 45.0);
                one.velocity = DVec3::new(1.0, 0.0, 0.0);
                let mut two = BodySpec::new("builtin:cube");
                // Offset so that the edges cross between vertices (builtin:cube has a
                // vertex at each edge's midpoint).
                two.position = DVec3::new(3.0, 0.5, 0.5);
                two.orientation_deg = DVec3::new(0.0, 45.0, 0.0);
                two.velocity = DVec3::new(-1.0, 0.0, 0.0);
                Ok(Self {
                    horizon: Some(4.0),
                    ..base(MotionModel::Rigid, [one, two])
                })
            }
            BuiltinScenario::Flip => {
                // 4 rad/s about the middle axis (y), a tenth of that about the others:
                // the spin's axis leaves y and comes back, flipping the brick over
                // (about 2.6 s) and back (about 6.5 s) where it is, while the sphere
                // drifts towards it (the view stays on the brick).
                let mut one = BodySpec::new("builtin:brick");
                one.angular_velocity = DVec3::new(0.4, 4.0, 0.4);
                let mut two = BodySpec::new("builtin:icosphere:2");
                two.scale = 0.25;
                two.position = DVec3::new(4.5, 0.0, 0.0);
                two.velocity = DVec3::new(-0.35, 0.0, 0.0);
                Ok(Self {
                    horizon: Some(12.0),
                    ..base(MotionModel::Free, [one, two])
                })
            }
        }
    }

    /// Loads `spec`: `builtin:NAME` or a TOML file.
    pub fn load(spec: &str) -> Result<Self, ScenarioError> {
        if let Some(name) = spec.strip_prefix(BUILTIN_PREFIX) {
            return Self::builtin(name);
        }
        let path = Path::new(spec);
        let text = read_scenario_text(path).map_err(|source| ScenarioError::Read {
            path: path.to_owned(),
            source,
        })?;
        let folder = path.parent().map(Path::to_owned).unwrap_or_default();
        Self::parse(&text, spec, &folder)
    }

    /// Parses scenario `text` (`name` for messages; mesh paths are relative to
    /// `folder`).
    pub fn parse(text: &str, name: &str, folder: &Path) -> Result<Self, ScenarioError> {
        let invalid = |offset: usize, message: String| ScenarioError::Invalid {
            path: name.to_owned(),
            line: line_of(text, offset),
            message,
        };
        let raw: RawScenario = toml::from_str(text).map_err(|e| {
            let offset = e.span().map_or(0, |s| s.start);
            invalid(
                offset,
                format!(
                    "{} (allowed at the top: motion, horizon, tolerance, dt, restitution, contact_duration, [[body]]; in a [[body]]: mesh, scale, position, orientation_deg, velocity, angular_velocity, density)",
                    e.message().trim()
                ),
            )
        })?;
        let motion = match &raw.motion {
            None => MotionModel::Rigid,
            Some(m) => MotionModel::from_id(m.get_ref()).ok_or_else(|| {
                invalid(
                    m.span().start,
                    format!(
                        "motion = \"{}\" is not a motion model: use {}",
                        m.get_ref(),
                        MotionModel::IDS.map(|id| format!("\"{id}\"")).join(", ")
                    ),
                )
            })?,
        };
        let positive = |key: &str,
                        v: &Option<Spanned<f64>>|
         -> Result<Option<f64>, ScenarioError> {
            match v {
                None => Ok(None),
                Some(s) => {
                    let x = *s.get_ref();
                    if x.is_finite() && x > 0.0 && x <= MAX_MAGNITUDE {
                        Ok(Some(x))
                    } else {
                        Err(invalid(
                            s.span().start,
                            format!(
                                "{key} = {x}: must be a number above 0 and at most {MAX_MAGNITUDE:e}"
                            ),
                        ))
                    }
                }
            }
        };
        let horizon = positive("horizon", &raw.horizon)?;
        let tolerance = positive("tolerance", &raw.tolerance)?;
        let dt = positive("dt", &raw.dt)?;
        let contact_duration = positive("contact_duration", &raw.contact_duration)?.unwrap_or(1e-3);
        let restitution = match &raw.restitution {
            None => 1.0,
            Some(s) => {
                let e = *s.get_ref();
                if (0.0..=1.0).contains(&e) {
                    e
                } else {
                    return Err(invalid(
                        s.span().start,
                        format!("restitution = {e}: must be from 0 (plastic) to 1 (elastic)"),
                    ));
                }
            }
        };
        if raw.body.len() != 2 {
            let offset = raw.body.get(2).map_or(text.len(), |b| b.span().start);
            return Err(invalid(
                offset,
                format!(
                    "a scenario has exactly two [[body]] tables (body 1 first), not {}",
                    raw.body.len()
                ),
            ));
        }
        let mut bodies = Vec::with_capacity(2);
        for b in &raw.body {
            let b = b.get_ref();
            let vector = |key: &str,
                          v: &Option<Spanned<Vec<f64>>>|
             -> Result<DVec3, ScenarioError> {
                match v {
                    None => Ok(DVec3::ZERO),
                    Some(s) if s.get_ref().len() != 3 => Err(invalid(
                        s.span().start,
                        format!(
                            "{key} = {:?} has {} numbers: give exactly three, [x, y, z]",
                            s.get_ref(),
                            s.get_ref().len()
                        ),
                    )),
                    Some(s) => {
                        let v = s.get_ref();
                        let x = DVec3::new(v[0], v[1], v[2]);
                        if x.is_finite() && x.abs().max_element() <= MAX_MAGNITUDE {
                            Ok(x)
                        } else {
                            Err(invalid(
                                s.span().start,
                                format!(
                                    "{key} = {:?}: each component must be a finite number of at most {MAX_MAGNITUDE:e}",
                                    s.get_ref()
                                ),
                            ))
                        }
                    }
                }
            };
            let mesh_text = b.mesh.get_ref();
            if mesh_text.trim().is_empty() {
                return Err(invalid(
                    b.mesh.span().start,
                    "mesh = \"\": name a mesh file (relative to this file) or builtin:NAME".into(),
                ));
            }
            let mesh =
                if mesh_text.starts_with(BUILTIN_PREFIX) || Path::new(mesh_text).is_absolute() {
                    mesh_text.clone()
                } else {
                    folder.join(mesh_text).display().to_string()
                };
            bodies.push(BodySpec {
                mesh,
                scale: positive("scale", &b.scale)?.unwrap_or(1.0),
                position: vector("position", &b.position)?,
                orientation_deg: vector("orientation_deg", &b.orientation_deg)?,
                velocity: vector("velocity", &b.velocity)?,
                angular_velocity: vector("angular_velocity", &b.angular_velocity)?,
                density: positive("density", &b.density)?.unwrap_or(1.0),
            });
        }
        let [one, two]: [BodySpec; 2] = bodies
            .try_into()
            .map_err(|_| invalid(0, "a scenario has exactly two [[body]] tables".into()))?;
        Ok(Self {
            name: name.to_owned(),
            motion,
            horizon,
            tolerance,
            dt,
            restitution,
            contact_duration,
            bodies: [one, two],
            lab_layout: false,
        })
    }

    /// Builds both bodies (loading their meshes). `meshes` substitutes either body's
    /// mesh (`--mesh1`, `--mesh2`).
    pub fn build(&self, meshes: [Option<&str>; 2]) -> Result<[Body; 2], ScenarioError> {
        let mut loaded = Vec::with_capacity(2);
        for (k, spec) in self.bodies.iter().enumerate() {
            let name = meshes[k].map_or_else(|| spec.mesh.clone(), str::to_owned);
            let mesh = load_mesh(&name).map_err(|e| ScenarioError::Mesh {
                path: self.name.clone(),
                body: k + 1,
                message: e.to_string(),
            })?;
            loaded.push(Some((name, mesh)));
        }
        self.build_loaded([loaded[0].take(), loaded[1].take()])
    }

    /// Builds both bodies from meshes already loaded (name and mesh); a body given
    /// None loads the scenario's own mesh.
    pub fn build_loaded(
        &self,
        meshes: [Option<(String, TriMesh)>; 2],
    ) -> Result<[Body; 2], ScenarioError> {
        let mut loaded = Vec::with_capacity(2);
        for (k, given) in meshes.into_iter().enumerate() {
            let pair = match given {
                Some(pair) => pair,
                None => {
                    let name = self.bodies[k].mesh.clone();
                    let mesh = load_mesh(&name).map_err(|e| ScenarioError::Mesh {
                        path: self.name.clone(),
                        body: k + 1,
                        message: e.to_string(),
                    })?;
                    (name, mesh)
                }
            };
            loaded.push(pair);
        }
        let mut specs = self.bodies.clone();
        let mut shifts = [DVec3::ZERO; 2];
        if self.lab_layout {
            // R = the bounding radius about the centroid (of the unscaled mesh).
            let radius = |m: &TriMesh| {
                let c = vertex_mean(m.positions());
                (
                    c,
                    m.positions()
                        .iter()
                        .map(|p| p.distance(c))
                        .fold(0.0, f64::max),
                )
            };
            let (c1, r1) = radius(&loaded[0].1);
            let (c2, r2) = radius(&loaded[1].1);
            let scale = 0.3 * r2 / r1.max(1e-300);
            specs[0].scale = scale;
            specs[1].scale = 1.0;
            // Body 1 is centred on its centroid, so that it turns about it.
            shifts[0] = -c1 * scale;
            let gap = 5.0 * (specs[0].velocity - specs[1].velocity).length();
            specs[0].position = c2 - DVec3::X * (0.3 * r2 + r2 + gap);
            specs[1].position = DVec3::ZERO;
        }
        let mut bodies = Vec::with_capacity(2);
        for (k, ((name, mesh), spec)) in loaded.into_iter().zip(&specs).enumerate() {
            let positions = mesh
                .positions()
                .iter()
                .map(|p| *p * spec.scale + shifts[k])
                .collect::<Vec<_>>();
            // The scale may lift a mesh that loaded within the input limit beyond it.
            if let Some((vertex, p)) = positions
                .iter()
                .enumerate()
                .find(|(_, p)| p.abs().max_element() > crate::mesh::MAX_INPUT_COORDINATE)
            {
                return Err(ScenarioError::Mesh {
                    path: self.name.clone(),
                    body: k + 1,
                    message: format!(
                        "scaled by {}, vertex {} is at {:?}: coordinates must be within ±{:e} (geolab computes up to fifth powers of them); {}",
                        spec.scale,
                        vertex + 1,
                        p.to_array(),
                        crate::mesh::MAX_INPUT_COORDINATE,
                        if self.lab_layout {
                            "the lab's layout scales body 1 to 0.3 of body 2's size: the two meshes' sizes differ too much, scale one of them"
                        } else {
                            "use a smaller scale"
                        }
                    ),
                });
            }
            let scaled = mesh
                .with_positions(positions)
                .map_err(|e| ScenarioError::Mesh {
                    path: self.name.clone(),
                    body: k + 1,
                    message: format!("scaled by {}: {e}", spec.scale),
                })?;
            let motion = BodyMotion {
                model: self.motion,
                position: spec.position,
                orientation: euler_xyz(spec.orientation_deg * (std::f64::consts::PI / 180.0)),
                velocity: spec.velocity,
                angular_velocity: spec.angular_velocity,
                center_of_mass: DVec3::ZERO,
                start_time: 0.0,
                spin: None,
            };
            bodies.push(Body::new(Arc::new(scaled), name, spec.density, motion));
        }
        let [a, b]: [Body; 2] = bodies
            .try_into()
            .map_err(|_| ScenarioError::UnknownBuiltin("two bodies".into()))?;
        Ok([a, b])
    }
}
