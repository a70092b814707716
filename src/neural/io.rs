//! Saving and loading a SIREN as safetensors: the weights as f32 tensors `w0, b0, …`
//! and string metadata that makes the file self-describing.
//!
//! Metadata keys: `format` = `geolab.siren`, `format_version` (1), `geolab_version`, `hidden`, `layers`,
//! `omega0`, `center` (three numbers, mesh units), `scale`, `mesh_hash` (the mesh's
//! content hash, hex, or `none`), `mesh_name`, and `train.*` for the training
//! settings (objective, steps, batch, learning rate, seed, weights).

use std::collections::HashMap;
use std::path::Path;

use candle_core::{DType, Device, Tensor};
use safetensors::tensor::{SafeTensors, TensorView};

use crate::math::DVec3;

use super::NeuralError;
use super::model::{Architecture, Normalization, Siren};

/// The `format` metadata value of every geolab SIREN file.
pub const FORMAT: &str = "geolab.siren";

/// The layout version this geolab writes (`format_version`); a file with a higher one
/// was written by a newer geolab and is refused rather than misread.
pub const FORMAT_VERSION: u32 = 1;

/// The largest model file read (a 16 × 1024 SIREN is about 70 MB).
const MAX_FILE_BYTES: u64 = 256 << 20;

/// What a model file says about itself besides its weights.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ModelInfo {
    /// The content hash of the mesh it was trained on (`TriMesh::content_hash_hex`).
    pub mesh_hash: Option<String>,
    /// Where that mesh came from.
    pub mesh_name: String,
    /// The training settings, as `train.*` entries (key without the prefix, value).
    pub training: Vec<(String, String)>,
    /// The geolab version that wrote it.
    pub geolab_version: String,
}

/// Writes `model` and `info` to `path` (atomically: a failed write leaves no half file).
pub fn save(model: &Siren, info: &ModelInfo, path: &Path) -> Result<(), NeuralError> {
    let a = model.architecture;
    let n = model.normalization;
    let mut meta: HashMap<String, String> = HashMap::from([
        ("format".into(), FORMAT.into()),
        ("format_version".into(), FORMAT_VERSION.to_string()),
        ("geolab_version".into(), env!("CARGO_PKG_VERSION").into()),
        ("hidden".into(), a.hidden.to_string()),
        ("layers".into(), a.layers.to_string()),
        ("omega0".into(), format!("{:?}", a.omega0)),
        (
            "center".into(),
            format!("{:?} {:?} {:?}", n.center.x, n.center.y, n.center.z),
        ),
        ("scale".into(), format!("{:?}", n.scale)),
        (
            "mesh_hash".into(),
            info.mesh_hash.clone().unwrap_or_else(|| "none".into()),
        ),
        ("mesh_name".into(), info.mesh_name.clone()),
    ]);
    for (k, v) in &info.training {
        meta.insert(format!("train.{k}"), v.clone());
    }
    let mut buffers = Vec::new();
    for (name, var) in model.tensor_names().into_iter().zip(model.vars()) {
        let t = var.as_tensor().to_dtype(DType::F32)?;
        let values: Vec<f32> = t.flatten_all()?.to_vec1()?;
        let bytes: Vec<u8> = values.iter().flat_map(|v| v.to_le_bytes()).collect();
        buffers.push((name, t.dims().to_vec(), bytes));
    }
    let views = buffers
        .iter()
        .map(|(name, shape, bytes)| {
            TensorView::new(safetensors::Dtype::F32, shape.clone(), bytes)
                .map(|v| (name.clone(), v))
        })
        .collect::<Result<Vec<_>, _>>()
        .map_err(|e| NeuralError::Format(format!("cannot lay out the tensors: {e}")))?;
    let bytes = safetensors::serialize(views, Some(meta))
        .map_err(|e| NeuralError::Format(format!("cannot serialise the model: {e}")))?;
    crate::atomic::write_atomic(path, |w| w.write_all(&bytes))
        .map_err(|e| NeuralError::io(format!("cannot write {}", path.display()), e))
}

/// Reads a model written by [`save`]. A file that is not safetensors, not a geolab
/// SIREN, or whose tensors do not have the shapes its metadata gives is an error that
/// says which.
pub fn load(path: &Path) -> Result<(Siren, ModelInfo), NeuralError> {
    let shown = path.display();
    let size = crate::file_metadata(path)
        .map_err(|e| NeuralError::io(format!("cannot read the model {shown}"), e))?
        .len();
    if size > MAX_FILE_BYTES {
        return Err(NeuralError::Format(format!(
            "{shown} is {size} bytes, more than any geolab SIREN ({MAX_FILE_BYTES} bytes at most): is it the right file?"
        )));
    }
    // At most the limit + 1 byte: a device or a pipe has no size to check above.
    let bytes = crate::read_capped(path, MAX_FILE_BYTES).map_err(|e| {
        if e.kind() == std::io::ErrorKind::FileTooLarge {
            NeuralError::Format(format!(
                "{shown} holds more than any geolab SIREN ({MAX_FILE_BYTES} bytes at most): is it the right file?"
            ))
        } else {
            NeuralError::io(format!("cannot read the model {shown}"), e)
        }
    })?;
    let not_ours = |why: String| {
        NeuralError::Format(format!(
            "{shown} is not a geolab SIREN model: {why} (make one with `geolab siren train MESH --out FILE.safetensors`)"
        ))
    };
    let file = SafeTensors::deserialize(&bytes)
        .map_err(|e| not_ours(format!("not a safetensors file ({e})")))?;
    let (_, header) =
        SafeTensors::read_metadata(&bytes).map_err(|e| not_ours(format!("bad header ({e})")))?;
    let meta = header.metadata().clone().unwrap_or_default();
    let get = |key: &str| {
        meta.get(key)
            .ok_or_else(|| not_ours(format!("its metadata has no `{key}`")))
    };
    if get("format")? != FORMAT {
        return Err(not_ours(format!(
            "its format is `{}`, not `{FORMAT}`",
            get("format")?
        )));
    }
    if let Some(v) = meta.get("format_version")
        && !v.parse::<u32>().is_ok_and(|v| v <= FORMAT_VERSION)
    {
        return Err(NeuralError::Format(format!(
            "{shown} is a geolab SIREN of layout version {v}, newer than this geolab reads ({FORMAT_VERSION}): update geolab"
        )));
    }
    let number = |key: &str| -> Result<f64, NeuralError> {
        get(key)?
            .parse::<f64>()
            .map_err(|_| not_ours(format!("`{key}` = `{}` is not a number", meta[key])))
    };
    let count = |key: &str| -> Result<usize, NeuralError> {
        get(key)?
            .parse::<usize>()
            .map_err(|_| not_ours(format!("`{key}` = `{}` is not a whole number", meta[key])))
    };
    let architecture = Architecture {
        hidden: count("hidden")?,
        layers: count("layers")?,
        omega0: number("omega0")?,
    };
    architecture
        .validate()
        .map_err(|e| not_ours(e.to_string()))?;
    let center: Vec<f64> = get("center")?
        .split_whitespace()
        .map(str::parse)
        .collect::<Result<_, _>>()
        .map_err(|_| not_ours("`center` is not three numbers".into()))?;
    let scale = number("scale")?;
    if center.len() != 3
        || !center.iter().all(|c| c.is_finite())
        || !(scale.is_finite() && scale > 0.0)
    {
        return Err(not_ours(
            "its normalisation (`center`, `scale`) is not three numbers and a positive scale"
                .into(),
        ));
    }
    let normalization = Normalization {
        center: DVec3::new(center[0], center[1], center[2]),
        scale,
    };
    let mut tensors = Vec::new();
    for (i, (fan_in, out)) in architecture.layer_sizes().into_iter().enumerate() {
        for (name, shape) in [
            (format!("w{i}"), vec![fan_in, out]),
            (format!("b{i}"), vec![out]),
        ] {
            let view = file.tensor(&name).map_err(|_| {
                not_ours(format!(
                    "it has no tensor `{name}`, which a {}×{} SIREN needs",
                    architecture.layers, architecture.hidden
                ))
            })?;
            if view.dtype() != safetensors::Dtype::F32 || view.shape() != shape.as_slice() {
                return Err(not_ours(format!(
                    "tensor `{name}` is {:?} {:?}, not F32 {shape:?} as hidden = {} and layers = {} require",
                    view.dtype(),
                    view.shape(),
                    architecture.hidden,
                    architecture.layers
                )));
            }
            let values: Vec<f32> = view
                .data()
                .chunks_exact(4)
                .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
                .collect();
            if !values.iter().all(|v| v.is_finite()) {
                return Err(not_ours(format!(
                    "tensor `{name}` holds numbers that are not finite"
                )));
            }
            tensors.push(Tensor::from_vec(values, shape, &Device::Cpu)?);
        }
    }
    let expected = 2 * architecture.layer_sizes().len();
    if file.len() != expected {
        return Err(not_ours(format!(
            "it has {} tensors; a {}-layer SIREN has {expected}",
            file.len(),
            architecture.layers
        )));
    }
    let info = ModelInfo {
        mesh_hash: meta.get("mesh_hash").filter(|h| *h != "none").cloned(),
        mesh_name: meta.get("mesh_name").cloned().unwrap_or_default(),
        training: {
            let mut t: Vec<(String, String)> = meta
                .iter()
                .filter_map(|(k, v)| k.strip_prefix("train.").map(|k| (k.to_owned(), v.clone())))
                .collect();
            t.sort();
            t
        },
        geolab_version: meta.get("geolab_version").cloned().unwrap_or_default(),
    };
    Ok((
        Siren::from_tensors(architecture, normalization, tensors)?,
        info,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn save_then_load_gives_the_same_outputs_bit_for_bit() -> Result<(), NeuralError> {
        let mesh = crate::mesh::procedural::cube();
        let arch = Architecture {
            hidden: 16,
            layers: 2,
            omega0: 30.0,
        };
        let model = Siren::new(arch, Normalization::of_mesh(&mesh), 4, DType::F32)?;
        let dir = tempfile::tempdir().map_err(|e| NeuralError::io("test setup", e))?;
        let path = dir.path().join("m.safetensors");
        let info = ModelInfo {
            mesh_hash: Some(mesh.content_hash_hex()),
            mesh_name: "builtin:cube".into(),
            training: vec![("objective".into(), "siren".into())],
            geolab_version: String::new(),
        };
        save(&model, &info, &path)?;
        let (loaded, read) = load(&path)?;
        let points = [DVec3::new(0.3, -2.0, 0.1), DVec3::new(1.5, 0.2, 0.7)];
        assert_eq!(
            model.try_distances(&points)?,
            loaded.try_distances(&points)?
        );
        assert_eq!(
            (loaded.architecture, loaded.normalization),
            (arch, model.normalization)
        );
        assert_eq!(
            (read.mesh_hash, read.training),
            (info.mesh_hash, info.training)
        );
        assert_eq!(read.geolab_version, env!("CARGO_PKG_VERSION"));
        Ok(())
    }

    #[test]
    fn a_wrong_file_gets_a_clear_error() -> Result<(), NeuralError> {
        let dir = tempfile::tempdir().map_err(|e| NeuralError::io("test setup", e))?;
        let text = dir.path().join("notes.safetensors");
        std::fs::write(&text, "hello").map_err(|e| NeuralError::io("test setup", e))?;
        let e = load(&text).expect_err("text is not a model").to_string();
        assert!(
            e.contains("not a geolab SIREN model") && e.contains("not a safetensors file"),
            "{e}"
        );
        // A safetensors file of someone else's.
        let other = dir.path().join("other.safetensors");
        let bytes = safetensors::serialize(
            [(
                "w0",
                TensorView::new(safetensors::Dtype::F32, vec![1], &[0u8; 4]).expect("a view"),
            )],
            None,
        )
        .expect("bytes");
        std::fs::write(&other, bytes).map_err(|e| NeuralError::io("test setup", e))?;
        let e = load(&other).expect_err("no metadata").to_string();
        assert!(e.contains("no `format`"), "{e}");
        // Ours, with its shapes edited to disagree with its metadata.
        let arch = Architecture {
            hidden: 4,
            layers: 1,
            omega0: 30.0,
        };
        let model = Siren::new(arch, Normalization::IDENTITY, 1, DType::F32)?;
        let path = dir.path().join("m.safetensors");
        save(&model, &ModelInfo::default(), &path)?;
        let mut bytes = std::fs::read(&path).map_err(|e| NeuralError::io("test setup", e))?;
        let header = String::from_utf8_lossy(&bytes[8..]).into_owned();
        let at = header.find("\"hidden\":\"4\"").expect("the hidden entry") + 8;
        bytes[at + 10] = b'5';
        std::fs::write(&path, bytes).map_err(|e| NeuralError::io("test setup", e))?;
        let e = load(&path).expect_err("wrong shapes").to_string();
        assert!(e.contains("tensor `w0`") && e.contains("hidden = 5"), "{e}");
        // A layout from a newer geolab is refused, not misread.
        save(&model, &ModelInfo::default(), &path)?;
        let mut bytes = std::fs::read(&path).map_err(|e| NeuralError::io("test setup", e))?;
        let header = String::from_utf8_lossy(&bytes[8..]).into_owned();
        let at = header
            .find("\"format_version\":\"1\"")
            .expect("the version entry")
            + 8;
        bytes[at + 18] = b'9';
        std::fs::write(&path, bytes).map_err(|e| NeuralError::io("test setup", e))?;
        let e = load(&path).expect_err("newer").to_string();
        assert!(
            e.contains("layout version 9") && e.contains("update geolab"),
            "{e}"
        );
        assert!(
            load(&dir.path().join("absent"))
                .expect_err("no file")
                .to_string()
                .contains("cannot read")
        );
        Ok(())
    }
}
