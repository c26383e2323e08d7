//! `model.safetensors`: sniffing (never a pickle), parsing and the tensor checks.

use std::collections::HashMap;
use std::path::Path;

use safetensors::{Dtype, SafeTensors};

use crate::error::{LoadError, one_line};
use crate::header::ModelHeader;

/// Refuses what is obviously not safetensors, with a message saying what it is.
fn sniff(path: &Path, data: &[u8]) -> Result<(), LoadError> {
    let refuse =
        |reason: &str| Err(LoadError::NotSafetensors { path: path.into(), reason: reason.into() });
    if data.starts_with(b"PK\x03\x04") {
        return refuse(
            "is a zip archive (torch.save output?), not safetensors; refusing to unpickle",
        );
    }
    if data.len() > 1 && data[0] == 0x80 && (2..=5).contains(&data[1]) {
        return refuse("is a Python pickle, not safetensors; refusing to unpickle");
    }
    if data.len() < 10 {
        return refuse("not a safetensors file (too short)");
    }
    let n = u64::from_le_bytes(data[..8].try_into().expect("8 bytes"));
    if n < 2 || n > (data.len() - 8) as u64 || data[8] != b'{' {
        return refuse("not a safetensors file (bad header length or header)");
    }
    Ok(())
}

/// Reads `dir/model.safetensors` and returns every tensor `header` implies, as f32, checked
/// (names, dtype, shapes, finite) in the order of the Python loader.
pub(crate) fn read_weights(
    dir: &Path,
    header: &ModelHeader,
) -> Result<HashMap<String, Vec<f32>>, LoadError> {
    let path = dir.join(crate::header::WEIGHTS_FILE);
    let data = crate::error::read_file(&path)?;
    sniff(&path, &data)?;
    let file = SafeTensors::deserialize(&data).map_err(|e| LoadError::NotSafetensors {
        path: path.clone(),
        reason: format!("not a valid safetensors file ({})", one_line(e)),
    })?;
    let expected = header.tensor_shapes();
    if let Some((name, _)) = expected.iter().find(|(name, _)| file.tensor(name).is_err()) {
        return Err(LoadError::MissingTensor { path, name: name.clone() });
    }
    let mut unexpected: Vec<&str> =
        file.names().into_iter().filter(|n| !expected.iter().any(|(e, _)| e == n)).collect();
    unexpected.sort_unstable();
    if let Some(name) = unexpected.first() {
        return Err(LoadError::UnexpectedTensor { path, name: (*name).to_string() });
    }
    let mut out = HashMap::with_capacity(expected.len());
    for (name, shape) in expected {
        let view = file.tensor(&name).expect("checked above");
        if view.dtype() != Dtype::F32 {
            return Err(LoadError::Dtype { path, name, found: format!("{:?}", view.dtype()) });
        }
        if view.shape() != shape.as_slice() {
            return Err(LoadError::Shape {
                path,
                name,
                expected: shape,
                found: view.shape().to_vec(),
            });
        }
        let values: Vec<f32> = view
            .data()
            .chunks_exact(4)
            .map(|b| f32::from_le_bytes(b.try_into().expect("4 bytes")))
            .collect();
        if let Some(index) = values.iter().position(|v| !v.is_finite()) {
            return Err(LoadError::NonFinite { path, name, index });
        }
        out.insert(name, values);
    }
    Ok(out)
}
